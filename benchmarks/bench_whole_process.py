"""Whole-process benchmark: what a user waits for, beside an earlier release in the same run.

    python benchmarks/bench_whole_process.py                      # this tree only
    python benchmarks/bench_whole_process.py --baseline-src /tmp/railseat-0.2.0/src

``--baseline-src`` is the ``src`` folder of another checkout (e.g. ``git worktree add
/tmp/railseat-0.2.0 <commit>``), put first on ``PYTHONPATH`` for the same interpreter, so
both are measured side by side on the same machine in the same minutes: the *ratio* is the
result, not the absolute times (this machine is shared and noisy). Figures:

- ``import railseat`` (process start to exit);
- ``railseat simulate`` of the reference case, whole process, with a warm cache (after one
  unmeasured run) and with a cold one (empty ``NUMBA_CACHE_DIR`` and ``RAILSEAT_CACHE_DIR``:
  numba's JIT cache and, from 0.5, the compiled kernel are built in that run);
- in-process figures of ``railseat bench --json`` (one car, 6-car train, …: the real-time
  factor of a process's first run, and from 0.9 of a later run of the same case, as a
  study's runs on one track; from 0.10 the kernel's time a step alone);
- ``railseat reproduce liu2021`` on 1 and 2 workers, each from an empty folder.

Each figure is the best over ``--repeats`` interleaved passes (this tree, the baseline, this
tree, …): the least time, the largest real-time factor.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

#: what the ``railseat`` console script runs: ``console.entry_point`` (from 0.16: a plain
#: ``simulate`` without the command line's machinery), else ``cli.entry_point`` (from 0.12:
#: the command, then the process ends without the interpreter's teardown), else ``cli.main``
from _trees import CLI  # noqa: E402


def _env(src: str | None, cache: str | None = None) -> dict:
    # as a user's Python runs: it keeps the modules' bytecode (an environment that says
    # PYTHONDONTWRITEBYTECODE would have every run compile railseat's modules again)
    env = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}
    if src:
        env["PYTHONPATH"] = src + os.pathsep + env.get("PYTHONPATH", "")
    if cache:  # cold: numba's cache and railseat's compiled kernel (≥ 0.5) start empty
        env["NUMBA_CACHE_DIR"] = cache
        env["RAILSEAT_CACHE_DIR"] = cache
    return env


def _timed(args: list[str], env: dict, cwd: str) -> float:
    t0 = time.perf_counter()
    r = subprocess.run([sys.executable, *args], env=env, cwd=cwd, capture_output=True,
                       text=True)
    dt = time.perf_counter() - t0
    if r.returncode != 0:
        raise RuntimeError(f"{' '.join(args[:3])} failed ({r.returncode}): {r.stderr[-500:]}")
    return dt


def _is_time(key: str) -> bool:
    """A figure in seconds (the least is the best), not a real-time factor."""
    return key.endswith("_s") or key.startswith("kernel step")


def measure(src: str | None, repeats: int) -> dict:
    out: dict = {}
    with tempfile.TemporaryDirectory(prefix="railseat-bench-") as tmp:
        env = _env(src)
        out["import_railseat_s"] = min(_timed(["-c", "import railseat"], env, tmp)
                                       for _ in range(repeats))
        sim = ["-c", CLI, "simulate", "-o", "run.nc"]
        _timed(sim, env, tmp)  # warm the numba cache
        out["simulate_warm_cache_s"] = min(_timed(sim, env, tmp) for _ in range(repeats))
        cold = []
        for k in range(repeats):
            cache = Path(tmp) / f"cache{k}"
            cache.mkdir()
            cold.append(_timed(sim, _env(src, str(cache)), tmp))
        out["simulate_cold_cache_s"] = min(cold)
        r = subprocess.run([sys.executable, "-c", CLI, "bench", "--json"], env=env, cwd=tmp,
                           capture_output=True, text=True, check=True)
        bench = json.loads(r.stdout[r.stdout.index("{"):])
        for name, fig in bench.items():
            out[f"in-process real-time factor: {name}"] = fig["real_time_factor"]
            later = fig.get("real_time_factor_later_run")  # railseat ≥ 0.9
            if later is not None:
                out[f"in-process real-time factor, a later run: {name}"] = later
            step = fig.get("kernel_us_per_step")  # railseat ≥ 0.10
            if step is not None:
                out[f"kernel step [s]: {name}"] = 1e-6 * step
        for w in (1, 2):
            times = []
            for k in range(repeats):
                d = Path(tmp) / f"rep{w}-{k}"
                times.append(_timed(["-c", CLI, "reproduce", "liu2021", "-o", str(d),
                                     "--workers", str(w)], env, tmp))
            out[f"reproduce_liu2021_{w}_worker_s"] = min(times)
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--baseline-src", help="src folder of an earlier release")
    ap.add_argument("--repeats", type=int, default=3)
    args = ap.parse_args()
    here = str(Path(__file__).resolve().parents[1] / "src")
    trees = {"this tree": here}
    if args.baseline_src:
        trees["baseline"] = args.baseline_src
    # interleaved: one pass of every figure for each tree in turn, repeated, the minimum
    # kept (a busy spell of the shared machine then hits both trees alike)
    res: dict = {name: {} for name in trees}
    for _ in range(args.repeats):
        for name, src in trees.items():
            for k, v in measure(src, 1).items():
                best = res[name].get(k)
                res[name][k] = v if best is None else (min(best, v) if _is_time(k)
                                                       else max(best, v))
    if args.baseline_src:
        res["ratio baseline / this tree (> 1: faster now)"] = {
            k: (res["baseline"][k] / v if _is_time(k) else v / res["baseline"][k])
            for k, v in res["this tree"].items() if k in res["baseline"]}
    print(json.dumps(res, indent=2))


if __name__ == "__main__":
    main()
