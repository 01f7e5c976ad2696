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
