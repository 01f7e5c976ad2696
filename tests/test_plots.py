"""Figures written by a process pool (plots.saved_by): the same files as written here."""

import multiprocessing as mp
import time
from concurrent.futures import ProcessPoolExecutor

import numpy as np
import pytest

from railseat import plots
from railseat.errors import InputError


def _figure(k: int):
    x = np.linspace(-3, 3, 121)
    return plots.lsr_curve(x, np.exp(3.5 - (0.9 + 0.1 * k) * x**2) / 100, label=f"run {k}")


@pytest.fixture(scope="module")
def pool():
    with ProcessPoolExecutor(1, mp_context=mp.get_context("spawn")) as ex:
        ex.submit(int, 0).result()  # started
        yield ex


def test_a_pool_writes_the_figures_this_process_writes(tmp_path, pool):
    for k in range(2):
        plots.save(_figure(k), tmp_path / f"here{k}.png")
    with plots.saved_by(pool):
        paths = [plots.save(_figure(k), tmp_path / f"pool{k}.png") for k in range(2)]
    assert paths == [tmp_path / "pool0.png", tmp_path / "pool1.png"]
    for k in range(2):
        assert (tmp_path / f"pool{k}.png").read_bytes() == \
            (tmp_path / f"here{k}.png").read_bytes()
    assert (tmp_path / "pool0.png").read_bytes() != (tmp_path / "pool1.png").read_bytes()


def test_figures_no_worker_has_started_are_drawn_here(tmp_path, pool):
    pool.submit(time.sleep, 2.0)  # the only worker is busy while the figures are queued
    with plots.saved_by(pool) as saving:
        for k in range(4):
            plots.save(_figure(k), tmp_path / f"pool{k}.png")
    assert saving.queued == [tmp_path / f"pool{k}.png" for k in range(4)]
    # the pool holds at most one task beyond the running one: the others are drawn here
    assert len(saving.drawn_here) >= 2, saving.drawn_here
    for k in range(4):
        plots.save(_figure(k), tmp_path / f"here{k}.png")
        assert (tmp_path / f"pool{k}.png").read_bytes() == \
            (tmp_path / f"here{k}.png").read_bytes()


def test_a_figure_a_worker_cannot_write_is_an_error_on_leaving(tmp_path, pool):
    (tmp_path / "fig.png").mkdir()  # a folder where the figure should go: refused
    with pytest.raises(InputError, match=r"fig.png: is a folder"), \
            plots.saved_by(pool) as saving:
        plots.save(_figure(0), tmp_path / "fig.png")
        time.sleep(1.0)  # the worker takes it
    assert saving.drawn_here == []  # the worker's error, not this process's
    assert (tmp_path / "fig.png").is_dir()


def test_a_figure_that_cannot_be_pickled_is_written_here(tmp_path, pool):
    import matplotlib.ticker as mticker

    fig = _figure(0)
    fig.axes[0].xaxis.set_major_formatter(mticker.FuncFormatter(lambda v, _: f"{v:.1f} a"))
    with plots.saved_by(pool) as saving:
        path = plots.save(fig, tmp_path / "lambda.png")
    assert saving.queued == [] and path.stat().st_size > 0
