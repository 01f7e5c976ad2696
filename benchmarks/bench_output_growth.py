"""How a one-car ``railseat simulate`` grows with the fastenings it stores: whole-process
wall time, peak memory and file size for 10, 100 and 1 000 stored fastenings.

    python benchmarks/bench_output_growth.py
    python benchmarks/bench_output_growth.py --against 9637ffe --rounds 3

Each measurement is a fresh process (what the ``railseat`` console script runs,
``simulate`` of a run file ``n_measured = N``, the tree's ``src`` first on ``sys.path``)
timed from outside, its peak resident memory from the operating system (``ru_maxrss`` of
the child). With ``--against`` the other commit is checked out into a temporary git
worktree and measured in turn with this tree, round by round (ABAB…). Printed: the median
of the rounds.
Targets (the issue "Studies at the speed of the hardware"): at 1 000 stored fastenings,
≤ 1.5 s, ≤ 200 MB, ≤ 100 MB of file, the same numbers as before.
"""

from __future__ import annotations

import argparse
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import _trees

ROOT = Path(__file__).resolve().parent.parent
SIZES = (10, 100, 1000)
CLI = _trees.CLI


def measure(tree: Path, n: int, out: Path) -> tuple[float, float, float]:
    """(wall s, peak MB, file MB) of one simulate process."""
    env = dict(os.environ, PYTHONPATH=str(tree / "src"))
    before = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss
    t0 = time.perf_counter()
    run = out.with_suffix(".toml")  # a run file: older releases have no --set
    run.write_text(f"n_measured = {n}\n", encoding="utf-8")
    subprocess.run([sys.executable, "-c", CLI, "simulate", str(run), "-o", str(out),
                    "--json"], env=env, check=True, capture_output=True)
    wall = time.perf_counter() - t0
    peak = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss  # kB, the largest child
    size = out.stat().st_size / 1e6
    out.unlink()
    # ru_maxrss of the children is the largest so far: measure the largest size last
    return wall, (peak if peak > before else float("nan")) / 1024, size


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--against", help="a commit to measure beside this tree")
    ap.add_argument("--rounds", type=int, default=3)
    args = ap.parse_args()
    work = Path(tempfile.mkdtemp(prefix="railseat-growth-"))
    with _trees.trees(args.against) as trees:
        for tree in trees.values():  # each tree's compiled kernel built before timing
            measure(tree, 1, work / "warm.nc")
        rows = {}
        for _ in range(args.rounds):
            for n in SIZES:
                for name, tree in trees.items():
                    # memory: each in its own grandchild, so ru_maxrss is its own
                    code = (f"import sys; sys.path.insert(0, {str(Path(__file__).parent)!r});"
                            f"from bench_output_growth import measure; from pathlib import "
                            f"Path; print(*measure(Path({str(tree)!r}), {n}, "
                            f"Path({str(work / 'r.nc')!r})))")
                    out = subprocess.run([sys.executable, "-c", code], check=True,
                                         capture_output=True, text=True).stdout.split()
                    rows.setdefault((n, name), []).append(tuple(map(float, out)))
        print(f"{'stored fastenings':>18s} {'tree':>12s} {'wall s':>8s} {'peak MB':>8s} "
              f"{'file MB':>8s}")
        for n in SIZES:
            for name in trees:
                r = rows[n, name]
                print(f"{n:18d} {name:>12s} "
                      + " ".join(f"{statistics.median(x[i] for x in r):8.2f}"
                                 for i in range(3)))


if __name__ == "__main__":
    main()
