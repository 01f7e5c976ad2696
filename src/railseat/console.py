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

import os
import sys

from railseat._shell import (
    INTERRUPTED,
    finish,
    render_simulate,
    say_kernel_builds,
    simulation_progress,
)

__all__ = ["entry_point", "parse_simulate"]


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


def entry_point() -> None:  # the console script `railseat`
    """The ``railseat`` command: a plain ``simulate`` on the lean path, anything else by
    :func:`railseat.cli.entry_point`; the process ends with the command's exit status."""
    os.environ.setdefault("PYDANTIC_DISABLE_PLUGINS", "__all__")
    args = parse_simulate(sys.argv[1:])
    if args is None:
        from railseat import cli

        cli.entry_point()
        return
    say_kernel_builds()
    finish(_lean_simulate(args))
