import numpy as np
import pytest


@pytest.fixture
def rng() -> np.random.Generator:
    """A seeded generator: every test that draws random numbers is reproducible."""
    return np.random.default_rng(20211215)


@pytest.fixture
def pools(monkeypatch) -> list:
    """The executors the study runner starts during the test (their arguments), counted:
    railseat.study.runner.executor wrapped for the test's duration."""
    import railseat.study.runner as study_runner

    started: list = []
    made = study_runner.executor

    def counted(*args, **kwargs):
        started.append(args)
        return made(*args, **kwargs)

    monkeypatch.setattr(study_runner, "executor", counted)
    return started


@pytest.fixture(params=["compiled", pytest.param("jit", marks=pytest.mark.slow)])
def kernel_mode(request, monkeypatch) -> str:
    """The time-stepping kernel a test runs, "compiled" and "jit" in turn
    (RAILSEAT_KERNEL, read when the kernel is first loaded in the process and kept per
    mode): a check against an independent reference runs against both. The JIT variant is
    marked slow (it compiles the kernel through numba on first use); "compiled" fails
    where the module cannot be built, rather than compare JIT with JIT. A test asserts
    ``railseat.kernel.entry_points().kind == kernel_mode`` after its run."""
    monkeypatch.setenv("RAILSEAT_KERNEL", request.param)
    return request.param
