"""Benchmark of the LSR atlas rebuild (`railseat atlas`: every entry's model build, about
150 study runs), beside an earlier release in the same run.

    python benchmarks/bench_atlas.py                               # this tree only
    python benchmarks/bench_atlas.py --baseline-src /tmp/railseat-0.9.0/src --repeats 2

Each pass rebuilds the whole atlas from an empty folder in a fresh process (``--workers``
local workers, default 2), the trees interleaved (this tree, the baseline, this tree, …);
the figure is the least wall time of each tree and the CPU time (user + system, the
process and its workers) of that pass. The machine is shared and noisy: the ratio is the
result, not the absolute times.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

CODE = ("from railseat.atlas import build_atlas\n"
        "if __name__ == '__main__':\n"
        "    import sys\n"
        "    build_atlas(sys.argv[1], workers=int(sys.argv[2]))\n")


def timed(src: str, workers: int) -> tuple[float, float]:
    """Wall and CPU seconds of one rebuild with ``src`` first on the path."""
    env = dict(os.environ, PYTHONPATH=src + os.pathsep + os.environ.get("PYTHONPATH", ""))
    with tempfile.TemporaryDirectory(prefix="railseat-atlas-") as tmp:
        script = Path(tmp) / "build.py"
        script.write_text(CODE)
        before = resource.getrusage(resource.RUSAGE_CHILDREN)
        t0 = time.perf_counter()
        r = subprocess.run([sys.executable, str(script), str(Path(tmp) / "atlas"), str(workers)],
                           env=env, capture_output=True, text=True)
        wall = time.perf_counter() - t0
        after = resource.getrusage(resource.RUSAGE_CHILDREN)
    if r.returncode != 0:
        raise RuntimeError(f"atlas rebuild with {src} failed ({r.returncode}): "
                           f"{r.stderr[-500:]}")
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return wall, cpu


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--baseline-src", help="src folder of an earlier release")
    ap.add_argument("--repeats", type=int, default=2)
    ap.add_argument("--workers", type=int, default=2)
    args = ap.parse_args()
    trees = {"this tree": str(Path(__file__).resolve().parents[1] / "src")}
    if args.baseline_src:
        trees["baseline"] = args.baseline_src
    best: dict[str, tuple[float, float]] = {}
    for _ in range(args.repeats):
        for name, src in trees.items():
            wall, cpu = timed(src, args.workers)
            if name not in best or wall < best[name][0]:
                best[name] = (wall, cpu)
    out = {name: {"wall_s": w, "cpu_s": c} for name, (w, c) in best.items()}
    if args.baseline_src:
        out["ratio baseline / this tree (> 1: faster now)"] = {
            k: out["baseline"][k] / out["this tree"][k] for k in ("wall_s", "cpu_s")}
    print(json.dumps(out, indent=2))


if __name__ == "__main__":
    main()
