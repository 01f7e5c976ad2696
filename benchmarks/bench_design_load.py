"""Benchmark of `railseat design-load --replicates 20` for one car (the README case: 25 MN/m,
0.65 m, 16 t, 100 km/h) on 1 and 2 local workers, and on a dask LocalCluster of 2.

Run: ``python benchmarks/bench_design_load.py [--repeats N]``. Each measurement runs the
console command in a fresh process with an empty ``--runs`` folder (every replicate is
computed); the kernel's compiled cache is warmed first (a first run on a machine compiles
it, ≈ 20 s, not counted). Prints the best of N wall times a configuration, the replicates
per second and the time left to the statistics. Target (issue): under 20 s on 2 cores,
warm.
"""

import argparse
import json
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

CASE = ["--fastening-stiffness", "25 MN/m", "--fastening-spacing", "0.65 m",
        "--axle-load", "16 t", "--speed", "100 km/h", "--replicates", "20"]
RAILSEAT = str(Path(sys.executable).with_name("railseat"))


def timed(executor: list[str]) -> float:
    d = Path(tempfile.mkdtemp(prefix="railseat-bench-"))
    try:
        t0 = time.perf_counter()
        subprocess.run([RAILSEAT, "design-load", *CASE, "--runs", str(d / "runs"),
                        "-o", str(d / "dl.json"), *executor], check=True,
                       stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        wall = time.perf_counter() - t0
        # the same command again: every run is read back, so this is the rest (start-up,
        # statistics, static and classical routes)
        t0 = time.perf_counter()
        subprocess.run([RAILSEAT, "design-load", *CASE, "--runs", str(d / "runs"),
                        *executor], check=True, stdout=subprocess.DEVNULL,
                       stderr=subprocess.DEVNULL)
        return wall, time.perf_counter() - t0
    finally:
        shutil.rmtree(d, ignore_errors=True)


if __name__ == "__main__":
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeats", type=int, default=2)
    args = ap.parse_args()
    subprocess.run([RAILSEAT, "simulate", "-o", str(Path(tempfile.mkdtemp()) / "w.nc")],
                   check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    out = {}
    for name, ex in (("1 worker", ["--workers", "1"]), ("2 workers", ["--workers", "2"]),
                     ("dask LocalCluster, 2 workers", ["--dask-local", "2"])):
        best = min((timed(ex) for _ in range(args.repeats)), key=lambda r: r[0])
        out[name] = {"wall_s": round(best[0], 2), "replicates_per_s": round(20 / best[0], 2),
                     "rerun_without_simulation_s": round(best[1], 2)}
    out["speed-up 1→2 workers"] = round(out["1 worker"]["wall_s"] / out["2 workers"]["wall_s"],
                                        2)
    out["target"] = "under 20 s on 2 cores, warm"
    print(json.dumps(out, indent=2))
