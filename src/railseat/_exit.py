"""Ending a finished process without the interpreter's teardown: the ``railseat`` command
(:func:`railseat.console.entry_point`, :func:`railseat.cli.entry_point`) and a study
pool's workers (:func:`railseat.study.runner._worker_init`). The teardown frees every
module's objects (numpy's, h5py's, pydantic's, matplotlib's …), which a process whose work
is written and whose exit handlers have run does not need: ≈ 0.1 s of a one-car
``railseat simulate``, ≈ 0.4 s of a 2-worker pool's shutdown here."""

import os
import sys
from typing import NoReturn


def end_process(status: int) -> NoReturn:
    """Flush the standard streams (as Python's own exit does), then :func:`os._exit`
    (``status``). The caller has run, or is, the exit handlers that must run."""
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except (OSError, ValueError):  # closed, or a broken pipe: nothing left to flush
            pass
    os._exit(status)
