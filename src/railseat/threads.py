"""One BLAS / OpenMP thread per railseat process.

railseat's dense linear algebra is small (a vehicle's 10–60 DOF matrices, least-squares
fits of a few parameters, regressions of ten points), where a threaded BLAS only costs:
OpenBLAS's threads spin-wait after each call for work that never comes. With a study's
workers on every core, measured on a 2-core machine, ``reproduce liu2021`` on 2 workers
used 20 s of CPU with numpy's default (one BLAS thread per core in every process) and
14 s with one (benchmarks/bench_whole_process.py).

:func:`limit_blas_threads` is called by the command line (``railseat …``) and by the
workers of railseat's process pools; a library user's own process is left as it is. A
user who sets any of the thread variables keeps their choice.
"""

from __future__ import annotations

import os
import sys

#: The variables that BLAS and OpenMP libraries read when they are loaded.
THREAD_VARIABLES = ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS")


def limit_blas_threads() -> bool:
    """One thread for the BLAS and OpenMP libraries of this process and of the processes
    it starts; False (and nothing changed) where the environment sets any of
    :data:`THREAD_VARIABLES`."""
    if any(v in os.environ for v in THREAD_VARIABLES):
        return False
    for v in THREAD_VARIABLES:  # for the libraries loaded from now on, and child processes
        os.environ[v] = "1"
    if "numpy" in sys.modules:  # its BLAS read the variables when it was loaded
        from threadpoolctl import threadpool_limits

        threadpool_limits(1)
    return True
