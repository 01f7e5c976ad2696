"""What each of railseat's process-wide memos saves a run's set-up (the runs of a study
share a track, a seed, parameter sets): ``python benchmarks/bench_memos.py``.

Each is keyed by the content of what it is built from (a parameter set's JSON text,
:attr:`railseat.params.StrictModel.content_key`, or the arguments' values), never by an
object's identity; the kernel's track layouts are kept by the track model that they are
built from (:meth:`railseat.track.TrackModel.derived`). Printed: the set-up of a one-car run
(:func:`railseat.simulation.prepare_run`, best of 9) with every memo warm, and with one memo
emptied before each call — the difference is what that memo saves a run; beside it the
kernel's time for the same run, for scale.
"""

from __future__ import annotations

import time

from railseat import params, simulation, track
from railseat.simulation import RunConfig, prepare_run


def best_ms(fn, n: int = 9) -> float:
    best = float("inf")
    for _ in range(n):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return 1e3 * best


MEMOS = {
    "track models (and the layouts each keeps)": lambda: simulation._TRACK_MODELS.clear(),
    "static reach of a track": lambda: track._reach_of.cache_clear(),
    "drawn irregularity profiles": lambda: simulation._drawn_profile.cache_clear(),
    "validated parameter sets": lambda: params._VALIDATED.clear(),
}


def main() -> None:
    cfg = RunConfig()
    run = prepare_run(cfg)  # warm: the kernel loaded, every memo filled
    out = run.output_arrays()
    t0 = time.perf_counter()
    run.system.run(run.n_steps, 1, out, 0)
    kernel_ms = 1e3 * (time.perf_counter() - t0)
    warm = best_ms(lambda: prepare_run(cfg))
    print(f"one-car run: set-up {warm:.2f} ms with every memo warm; kernel {kernel_ms:.0f} ms")
    for name, clear in MEMOS.items():
        cold = best_ms(lambda clear=clear: (clear(), prepare_run(cfg)))
        print(f"  {name:45s} emptied: {cold:7.2f} ms  (saves {cold - warm:6.2f} ms a run)")


if __name__ == "__main__":
    main()
