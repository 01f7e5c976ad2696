"""What the command line prints and how the ``railseat`` command ends, without typer: used
by the full command line (:mod:`railseat.cli`) and by the console script's lean path
(:mod:`railseat.console`) alike, so that both print the same."""

from __future__ import annotations

import contextlib
import json
import sys

__all__ = ["INTERRUPTED", "finish", "render_simulate", "say_kernel_builds", "simulation_progress"]

#: The message of an interrupted command (Ctrl-C).
INTERRUPTED = ("interrupted: finished work is kept, nothing half-written is left; run the "
               "same command again to resume")


def say_kernel_builds() -> None:
    """On a terminal, say why the first run on a machine pauses (the kernel's compilation,
    logged by :mod:`railseat.kernel`); off one (a log, a pipe), nothing."""
    if not sys.stderr.isatty():
        return
    import logging

    log = logging.getLogger("railseat.kernel")
    if not log.handlers:
        handler = logging.StreamHandler(sys.stderr)
        handler.setFormatter(logging.Formatter("%(message)s"))
        log.addHandler(handler)
        log.setLevel(logging.INFO)


@contextlib.contextmanager
def simulation_progress(label: str):
    """A progress bar for one simulation, a context giving the callback (fraction done):
    rich's bar on a terminal; off one (a log), a plain line at most every 10 % (the
    callback comes between chunks of steps) and one at 100 %."""
    if not sys.stderr.isatty():
        state = {"next": 0.0}

        def line(f):
            end = f >= 1.0 and state["next"] <= 1.1  # the last line once, 100 %
            if f >= state["next"] or end:
                print(f"{label}: {100 * f:.0f} %", file=sys.stderr)
                state["next"] = 1.2 if f >= 1.0 else f + 0.1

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


