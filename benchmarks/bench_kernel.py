"""The time-stepping kernel alone, µs a step, this tree against another commit, interleaved.

    python benchmarks/bench_kernel.py                  # this tree only
    python benchmarks/bench_kernel.py --against 9637ffe --rounds 5

Each measurement runs in a fresh process with the tree's ``src`` first on ``sys.path``: it
prepares the run (set-up excluded), then times the kernel over the whole run from its
equilibrium, best of three. With ``--against`` the other commit is checked out into a
temporary git worktree and the two trees are measured in turn, round after round (ABAB…),
so that a quiet or busy spell of a shared machine falls on both. Printed: each case's
median over the rounds for each tree and their ratio. Cases: one A-type car at 80 km/h, the
6-car A-type train, and 8 Velaro E coaches on the ballasted track at 300 km/h.
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
from pathlib import Path

import _trees

ROOT = Path(__file__).resolve().parent.parent

CASES = {
    "one car": {},
    "6 cars": {"vehicle": "a-type-6car"},
    "Velaro 8 cars, 300 km/h": {"vehicle": "velaro-e-8car", "track": "zhai-ballasted-main-line",
                                "speed": "300 km/h"},
}

CHILD = r"""
import json, sys, time
from railseat.simulation import RunConfig, prepare_run
cfg = RunConfig(**json.loads(sys.argv[1]))
best = float("inf")
for _ in range(3):
    run = prepare_run(cfg)
    out = run.output_arrays()
    t0 = time.perf_counter()
    run.system.run(run.n_steps, cfg.output_every, out, 0)
    best = min(best, time.perf_counter() - t0)
print(json.dumps({"us_per_step": 1e6 * best / run.n_steps, "steps": run.n_steps}))
"""


def measure(tree: Path, overrides: dict) -> float:
    env = {"PYTHONPATH": str(tree / "src"), "PATH": "/usr/bin:/bin",
           "OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1"}
    out = subprocess.run([sys.executable, "-c", CHILD, json.dumps(overrides)], env=env,
                         capture_output=True, text=True, check=True)
    return json.loads(out.stdout.strip().splitlines()[-1])["us_per_step"]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--against", help="a commit to measure beside this tree")
    ap.add_argument("--rounds", type=int, default=3)
    args = ap.parse_args()
    with _trees.trees(args.against) as trees:
        for tree in trees.values():  # each tree's compiled kernel built before timing
            measure(tree, {"n_measured": 1, "irregularity": []})
        times = {(c, t): [] for c in CASES for t in trees}
        for r in range(args.rounds):
            for case, over in CASES.items():
                for name, tree in trees.items():
                    times[case, name].append(measure(tree, over))
            print(f"round {r + 1}/{args.rounds} done", file=sys.stderr)
        print(f"{'case':28s}" + "".join(f"{t:>16s}" for t in trees)
              + ("   ratio" if len(trees) == 2 else ""))
        for case in CASES:
            med = [statistics.median(times[case, t]) for t in trees]
            line = f"{case:28s}" + "".join(f"{m:13.2f} µs" for m in med)
            if len(med) == 2:
                line += f"   {med[0] / med[1]:.3f}"
            print(line)


if __name__ == "__main__":
    main()
