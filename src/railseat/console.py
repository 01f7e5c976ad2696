"""The ``railseat`` console script: a lean path for ``railseat simulate``, else the full
command line (:mod:`railseat.cli`).

A one-car ``railseat simulate`` spends most of its process on start-up, not on the run:
the command line's machinery (typer, click, rich and the option adapters ≈ 0.15–0.25 s
here) and pydantic's scan of the installed packages for plugins (``importlib.metadata``,
≈ 0.04–0.15 s) are not needed to read a run file, run it and write its netCDF result. So
a ``simulate`` whose arguments are plain — an optional run file, ``-o``/``--output``,
``--set KEY=VALUE`` (repeatable), ``--json`` — is parsed here and run by
:func:`railseat.simulation.simulate_file`, with the same messages, warnings, exit
statuses, summary and file as the full command (tests/test_console.py runs both); anything
else (``--help``, another command, an option this parser does not know) goes to
:mod:`railseat.cli`. pydantic's plugins are switched off for this process
(``PYDANTIC_DISABLE_PLUGINS``, unless already set): railseat uses none.
"""

from __future__ import annotations

import contextlib
import json
import os
import sys

__all__ = ["entry_point", "finish", "parse_simulate", "render_simulate", "simulation_progress"]

#: The message of an interrupted command (Ctrl-C), as the full command line prints it.
INTERRUPTED = ("interrupted: finished work is kept, nothing half-written is left; run the "
               "same command again to resume")


def parse_simulate(argv: list[str]) -> dict | None:
    """The arguments of a plain ``simulate`` (see the module docstring) as a dict
    (run_file, output, settings, as_json), or None where the full command line must parse
    them (help, an unknown option, a missing value, two run files)."""
    if not argv or argv[0] != "simulate":
        return None
    out = {"run_file": None, "output": "run.nc", "settings": [], "as_json": False}
    rest = list(argv[1:])
    while rest:
        arg = rest.pop(0)
        if arg == "--json":
            out["as_json"] = True
        elif arg in ("-o", "--output", "--set"):
            if not rest or rest[0].startswith("-"):
                return None
            value = rest.pop(0)
            if arg == "--set":
                out["settings"].append(value)
            else:
                out["output"] = value
        elif arg.startswith("--output=") or arg.startswith("--set="):
            key, value = arg.split("=", 1)
            if key == "--set":
                out["settings"].append(value)
            else:
                out["output"] = value
        elif arg.startswith("-") or out["run_file"] is not None:
            return None
        else:
            out["run_file"] = arg
    return out


@contextlib.contextmanager
def simulation_progress(label: str):
    """A progress bar for one simulation, a context giving the callback (fraction done):
    rich's bar on a terminal; off one (a log), a plain line every 10 %."""
    if not sys.stderr.isatty():
        state = {"next": 0.0}

        def line(f):
            if f >= state["next"]:
                print(f"{label}: {100 * f:.0f} %", file=sys.stderr)
                state["next"] = f + 0.1

        yield line
        return
    from rich.progress import BarColumn, Progress, TextColumn, TimeRemainingColumn

    with Progress(TextColumn("{task.description}"), BarColumn(),
                  TextColumn("{task.percentage:>5.1f} %"), TimeRemainingColumn(),
                  console=_console(stderr=True), transient=True) as bar:
        task = bar.add_task(label, total=1.0)
        yield lambda f: bar.update(task, completed=f)


def _console(stderr: bool = False):
    """A rich console as the command line prints with: markup off (file names with brackets
    print as they are), not cut to 80 columns off a terminal."""
    from rich.console import Console

    stream = sys.stderr if stderr else sys.stdout
    return Console(stderr=stderr, markup=False, highlight=False,
                   width=None if stream.isatty() else 250)


def render_simulate(summary: dict, output, as_json: bool) -> None:
    """Print ``railseat simulate``'s summary: its warnings on stderr, then JSON or a table."""
    for w in summary["warnings"]:
        print(f"warning: {w}", file=sys.stderr)
    if as_json:
        from railseat.io import jsonable

        print(json.dumps(jsonable(summary), indent=2))
        return
    from rich.table import Table

    t = Table(title=f"railseat simulate → {output}")
    t.add_column("quantity")
    t.add_column("value", justify="right")
    for k, v in summary.items():
        if k == "warnings":
            continue
        t.add_row(k, f"{v:.6g}" if isinstance(v, float) else str(v))
    _console().print(t)


def _lean_simulate(args: dict) -> int:
    """Run a parsed plain ``simulate``; its exit status."""
    from pathlib import Path

    from railseat.errors import failure
    from railseat.threads import limit_blas_threads

    limit_blas_threads()
    try:
        from railseat.simulation import simulate_file

        run_file = None if args["run_file"] is None else Path(args["run_file"])
        with simulation_progress("simulating") as progress:
            summary = simulate_file(run_file, Path(args["output"]), args["settings"],
                                    progress=progress)
        render_simulate(summary, args["output"], args["as_json"])
        return 0
    except KeyboardInterrupt:
        print(f"error: {INTERRUPTED}", file=sys.stderr)
        return 130
    except Exception as exc:
        if os.environ.get("RAILSEAT_DEBUG"):
            raise
        code, msg = failure(exc)
        print(f"error: {msg}", file=sys.stderr)
        return code


def finish(code) -> None:
    """End the command with exit status ``code`` (an int, None or a message, as
    :class:`SystemExit` carries), skipping the interpreter's teardown where nothing is left
    to wait for (see :func:`railseat.cli.entry_point`)."""
    import atexit
    import threading

    status = _exit_status(code)
    # a study's background threads record what is left after Ctrl-C (their manifests):
    # killed by the exit mid-write, they would leave a temporary file behind
    runner = sys.modules.get("railseat.study.runner")
    if runner is not None:
        runner.wait_for_background_studies(10.0)
    main_thread = threading.main_thread()
    if any(t.is_alive() and not t.daemon for t in threading.enumerate() if t is not main_thread):
        sys.exit(status)
    from railseat._exit import end_process

    atexit._run_exitfuncs()
    end_process(status)


def _exit_status(code) -> int:
    """The process status of a SystemExit's code (None 0, an int itself, a message 1 after
    printing it, as Python's own exit does)."""
    if code is None:
        return 0
    if isinstance(code, int):
        return code
    print(code, file=sys.stderr)
    return 1


def entry_point() -> None:  # the console script `railseat`
    """The ``railseat`` command: a plain ``simulate`` on the lean path, anything else by
    :func:`railseat.cli.entry_point`; the process ends with the command's exit status."""
    os.environ.setdefault("PYDANTIC_DISABLE_PLUGINS", "__all__")
    args = parse_simulate(sys.argv[1:])
    if args is None:
        from railseat import cli

        cli.entry_point()
        return
    if sys.stderr.isatty():  # say why the first run on a machine pauses (the kernel's build)
        import logging

        handler = logging.StreamHandler(sys.stderr)
        handler.setFormatter(logging.Formatter("%(message)s"))
        logging.getLogger("railseat.kernel").addHandler(handler)
        logging.getLogger("railseat.kernel").setLevel(logging.INFO)
    finish(_lean_simulate(args))
