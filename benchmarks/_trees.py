"""The trees a benchmark measures side by side: this one and, with ``--against REV``,
another commit checked out into a temporary git worktree (removed after)."""

from __future__ import annotations

import contextlib
import subprocess
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent

#: what the ``railseat`` console script runs: railseat.console from 0.16, else railseat.cli
CLI = ("try:\n    import railseat.console as c\nexcept ImportError:\n"
       "    import railseat.cli as c\n(getattr(c, 'entry_point', None) or c.main)()")


@contextlib.contextmanager
def trees(against: str | None):
    """{name: tree root}: this tree, and ``against`` checked out beside it."""
    found = {"this tree": ROOT}
    tmp = None
    if against:
        tmp = tempfile.mkdtemp(prefix="railseat-bench-")
        subprocess.run(["git", "-C", str(ROOT), "worktree", "add", "-q", "--detach", tmp,
                        against], check=True)
        found[against] = Path(tmp)
    try:
        yield found
    finally:
        if tmp:
            subprocess.run(["git", "-C", str(ROOT), "worktree", "remove", "--force", tmp],
                           check=False)
