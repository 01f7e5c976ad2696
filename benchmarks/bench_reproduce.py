"""Benchmark of `railseat reproduce liu2021`: full and --quick wall time, 1 vs 2 workers.

Run: ``python benchmarks/bench_reproduce.py``. Each measurement starts from an empty output
directory (nothing cached). Targets (issue): full under 5 minutes, --quick under 60 s on
the project's 2-core machine.
"""

import json
import shutil
import tempfile
import time
from pathlib import Path

from railseat.cases.liu2021 import reproduce
from railseat.cases.liu2021_report import write_report


def timed(quick: bool, workers: int) -> float:
    d = Path(tempfile.mkdtemp(prefix="railseat-bench-"))
    try:
        t0 = time.perf_counter()
        write_report(reproduce(d, quick=quick, workers=workers))
        return time.perf_counter() - t0
    finally:
        shutil.rmtree(d, ignore_errors=True)


if __name__ == "__main__":
    out = {}
    for quick in (True, False):
        for w in (1, 2):
            out[f"{'quick' if quick else 'full'}, {w} worker(s)"] = timed(quick, w)
    for q in ("quick", "full"):
        out[f"{q} speed-up 1→2 workers"] = out[f"{q}, 1 worker(s)"] / out[f"{q}, 2 worker(s)"]
    print(json.dumps(out, indent=2))
