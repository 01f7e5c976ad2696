"""Speed and memory benchmark of the coupled simulation (``railseat bench``).

Each case runs in a fresh spawned process (so its peak resident memory is its own and the
kernel's loading or first compile is excluded by a warm-up run inside that process). The
real-time factor is that of the process's first run; ``real_time_factor_later_run`` that of
the same run once more in the process (as a study's runs sharing a seed);
``kernel_us_per_step`` the time stepping alone (best of three, set-up and result
excluded). Run on demand; targets live here and in the README, never in unit tests.
"""

from __future__ import annotations

import multiprocessing as mp
import resource
import time

__all__ = ["CASES", "run_case", "run_benchmarks"]

#: name -> RunConfig overrides
CASES = {
    "one A-type car, 80 km/h, irregularities": {},
    "6-car A-type train, 80 km/h, irregularities": {"vehicle": "a-type-6car"},
    "one A-type car on the ballasted track, 80 km/h": {"track": "zhai-ballasted-main-line"},
    "one B-type car on the floating slab, 80 km/h": {"track": "metro-floating-slab",
                                                     "vehicle": "b-type-metro"},
}


def _kernel_time(cfg) -> float:
    """Seconds the kernel takes for the whole run of ``cfg`` alone (its set-up and the
    result excluded): one call for all the steps, from the run's equilibrium."""
    from railseat.simulation import prepare_run

    run = prepare_run(cfg)
    out = run.output_arrays()
    t0 = time.perf_counter()
    run.system.run(run.n_steps, cfg.output_every, out, 0)
    return time.perf_counter() - t0


def _child(overrides: dict, queue) -> None:
    from railseat.simulation import RunConfig, simulate, warm_up

    warm_up()  # compile / warm caches
    cfg = RunConfig(**overrides)
    t0 = time.perf_counter()
    ds = simulate(cfg)
    wall = time.perf_counter() - t0
    # the same run again in this process: what each run of a study with common random
    # numbers costs (the irregularity's draw and the window's reach are kept per process)
    t0 = time.perf_counter()
    simulate(cfg)
    wall_later = time.perf_counter() - t0
    sim_t = float(ds.time[-1])
    kernel = min(_kernel_time(cfg) for _ in range(3))
    queue.put({
        "wall_time_s": wall, "simulated_time_s": sim_t, "real_time_factor": sim_t / wall,
        "real_time_factor_later_run": sim_t / wall_later,
        "steps": int(ds.attrs["n_steps"]), "steps_per_s": ds.attrs["n_steps"] / wall,
        "kernel_us_per_step": 1e6 * kernel / int(ds.attrs["n_steps"]),
        "dt_s": cfg.time_step, "track_dofs": int(ds.attrs["n_dof_track"]),
        "vehicle_dofs": int(ds.attrs["n_dof_vehicle"]), "wheels": int(ds.sizes["wheel"]),
        "peak_memory_MiB": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,
    })


#: Longest a benchmark case may take [s] before it is stopped.
CASE_TIMEOUT_S = 600.0


def run_case(overrides: dict, timeout: float = CASE_TIMEOUT_S) -> dict:
    """Run one benchmark case in a spawned process and return its figures.

    Never hangs: a child that dies (killed, out of memory, an error) or runs past
    ``timeout`` seconds gives a :class:`~railseat.errors.RuntimeFailure` naming its exit
    code."""
    import queue as _queue

    from railseat.errors import RuntimeFailure

    ctx = mp.get_context("spawn")
    q = ctx.Queue()
    p = ctx.Process(target=_child, args=(overrides, q))
    p.start()
    t_end = time.monotonic() + timeout
    try:
        while True:
            try:
                res = q.get(timeout=0.5)
                break
            except _queue.Empty:
                if not p.is_alive():
                    raise RuntimeFailure(f"benchmark case {overrides or 'one car'} failed: its "
                                         f"process ended with exit code {p.exitcode}") from None
                if time.monotonic() > t_end:
                    raise RuntimeFailure(f"benchmark case {overrides or 'one car'} ran past "
                                         f"{timeout:g} s; stopped") from None
    finally:
        if p.is_alive() and time.monotonic() > t_end:
            p.terminate()
        p.join(timeout=10)
        if p.is_alive():
            p.kill()
    return res


def run_benchmarks(cases: dict | None = None) -> dict[str, dict]:
    """Run every benchmark case (each in its own process); name → figures."""
    return {name: run_case(ov) for name, ov in (cases or CASES).items()}
