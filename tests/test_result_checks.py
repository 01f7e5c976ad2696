"""A simulation result is checked against its physics before any command uses it
(railseat.result_checks): edited results — forces in kN, a doubled static wheel load,
another spacing, all zeros, NaN samples — are refused by `lsr`, `export` and
`rsl --wheel-loads` through the real command; the passage impulse ∫F dt = (a/v)·ΣQ holds
on real runs; two outputs of one command cannot be one file."""

import numpy as np
import pytest
from typer.testing import CliRunner

from railseat.cli import app
from railseat.io import open_result
from railseat.result_checks import (
    ResultCheckFailed,
    check_simulation_result,
    passage_impulse_ratio,
)
from railseat.simulation import RunConfig, simulate, simulate_arrays, write_netcdf

runner = CliRunner()


@pytest.fixture(scope="module")
def result(tmp_path_factory):
    d = tmp_path_factory.mktemp("checks")
    run = d / "run.toml"
    run.write_text('n_measured = 3\n')
    r = runner.invoke(app, ["simulate", str(run), "-o", str(d / "r.nc")])
    assert r.exit_code == 0, r.output
    return d / "r.nc"


EDITS = {
    "forces in kN": (lambda ds: ds.assign(fastening_force=ds.fastening_force / 1e3),
                     "integrated over the passage carry 0.001"),
    "forces 15 % high": (lambda ds: ds.assign(fastening_force=1.15 * ds.fastening_force),
                         "integrated over the passage carry 1.1"),
    "wheel–rail forces in kN": (
        lambda ds: ds.assign(wheel_rail_force=ds.wheel_rail_force / 1e3),
        "wheel–rail forces average 0.001"),
    "doubled static wheel load": (
        lambda ds: ds.assign(static_wheel_load=2 * ds.static_wheel_load),
        "are not those of the vehicle"),
    "edited spacing": (lambda ds: ds.assign_attrs(fastening_spacing=0.65),
                       "0.6 m apart, its fastening_spacing says 0.65 m"),
    "all zeros": (lambda ds: ds.assign(fastening_force=0 * ds.fastening_force),
                  "every fastening force is zero"),
    "NaN samples": (lambda ds: ds.assign(fastening_force=ds.fastening_force.where(
        ds.time > 0.05)), "are not finite"),
}


@pytest.mark.parametrize("edit", list(EDITS))
def test_edited_results_are_refused_by_every_reader(result, tmp_path, edit):
    fn, message = EDITS[edit]
    bad = tmp_path / "edited.nc"
    write_netcdf(fn(open_result(result)), bad)
    for args in (["lsr", str(bad)], ["export", str(bad), "-o", str(tmp_path / "h.csv")],
                 ["rsl", "liu2021", "--consist", "a-type-1car", "--wheel-loads", str(bad),
                  "-o", str(tmp_path / "rsl.nc")]):
        r = runner.invoke(app, args)
        assert r.exit_code == 2, (args, r.output)
        assert message in r.stderr and "it is not used" in r.stderr, (args, r.stderr)
    assert not (tmp_path / "h.csv").exists() and not (tmp_path / "rsl.nc").exists()


def test_the_unedited_result_passes(result, tmp_path):
    r = runner.invoke(app, ["lsr", str(result), "--json"])
    assert r.exit_code == 0, r.output
    check_simulation_result(open_result(result))


@pytest.mark.parametrize("kw", [{}, {"vehicle": "moving-loads"},
                                {"track": "zhai-ballasted-main-line"},
                                {"track": "metro-floating-slab", "vehicle": "b-type-6car"},
                                {"measure_all": True}])
def test_passage_impulse_equals_the_static_wheel_loads(kw):
    # ∫F_i dt · v/a = ΣQ_j: the shares of one wheel sum to 1 over the fastenings
    r = passage_impulse_ratio(simulate_arrays(RunConfig(n_measured=2, **kw)))
    assert r is not None and r.size >= 1
    assert np.all(np.abs(r - 1) < 0.04), r
    # fastenings that the whole train did not pass are not held to it
    if kw.get("measure_all"):
        assert r.size < simulate_arrays(RunConfig(n_measured=2, **kw)).values(
            "fastening_force").shape[1]


def test_the_check_works_on_arrays_and_datasets_alike():
    cfg = RunConfig(n_measured=2)
    arr, ds = simulate_arrays(cfg), simulate(cfg)
    assert passage_impulse_ratio(arr) == pytest.approx(passage_impulse_ratio(ds))
    with pytest.raises(ResultCheckFailed, match="every fastening force is zero"):
        check_simulation_result(ds.assign(fastening_force=0 * ds.fastening_force))


def test_outputs_of_one_command_cannot_be_one_file(result, tmp_path):
    same = tmp_path / "same.csv"
    r = runner.invoke(app, ["export", str(result), "-o", str(same), "--psd", str(same)])
    assert r.exit_code == 2 and "--psd" in r.stderr and "same file as --output" in r.stderr
    assert not same.exists()  # refused before any work
    r = runner.invoke(app, ["export", str(result), "-o", str(tmp_path / "h.csv"), "--psd",
                            str(result)])
    assert r.exit_code == 2 and "same file as the input RESULT" in r.stderr
    r = runner.invoke(app, ["rsl", "liu2021", "--consist", "a-type-1car", "--wheel-loads",
                            str(result), "-o", str(result)])
    assert r.exit_code == 2 and "same file as the input --wheel-loads" in r.stderr
    assert open_result(result).attrs["title"]  # the input is untouched


def test_an_rsl_history_with_nan_samples_is_not_exported(tmp_path):
    nc = tmp_path / "rsl.nc"
    r = runner.invoke(app, ["rsl", "liu2021", "--static-wheel-loads", "-o", str(nc)])
    assert r.exit_code == 0, r.output
    from railseat.io import RSL_TITLE

    ds = open_result(nc, kinds=(RSL_TITLE,))
    write_netcdf(ds.assign(rail_seat_load=ds.rail_seat_load.where(ds.time > 0.1)),
                 tmp_path / "bad.nc")
    r = runner.invoke(app, ["export", str(tmp_path / "bad.nc"), "--psd",
                            str(tmp_path / "psd.csv")])
    assert r.exit_code == 2 and "not finite" in r.stderr
    assert not (tmp_path / "psd.csv").exists()
