"""The checks and computations the command line calls, called directly (issue #30: the
shell parses, calls one library function, renders)."""

import json

import numpy as np
import pandas as pd
import pytest
import xarray as xr

from railseat.errors import InputError
from railseat.prediction import (
    builtin_model,
    check_model_use,
    default_axle_load,
    option_factor_values,
)
from railseat.rsl import (
    STATIC_WHEEL_LOADS,
    RailSeatLoads,
    check_consist_speed,
    check_run_matches,
    check_same_wheels,
    consist_history,
    from_model,
    rsl_history,
    wheel_load_route,
)


# ----------------------------------------------------------------------------- rsl
@pytest.mark.parametrize("args, route", [
    ((False, None, None, None), "simulated"), ((False, None, None, 3), "simulated"),
    ((True, None, "1 ms", None), "static"), ((False, "run.nc", None, None), "file")])
def test_wheel_load_route(args, route):
    assert wheel_load_route(*args) == route


@pytest.mark.parametrize("args, match", [
    ((True, "run.nc", None, None), "give --static-wheel-loads or --wheel-loads FILE, not both"),
    ((False, None, "1 ms", None), "add --static-wheel-loads or leave --dt out"),
    ((False, "run.nc", "1 ms", None), "keep that run's step: leave --dt out"),
    ((True, None, None, 1), "--static-wheel-loads uses none: leave --seed out"),
    ((False, "run.nc", None, 1), "--wheel-loads uses none: leave --seed out")])
def test_wheel_load_route_refuses_contradictions(args, match):
    with pytest.raises(InputError, match=match):
        wheel_load_route(*args)


def _run(speed=20.0, spacing=0.6, stiffness=40e6, offsets=(0.0, -2.5)):
    return xr.Dataset(coords={"wheel_offset": ("wheel", np.asarray(offsets))},
                      attrs={"speed": speed, "fastening_spacing": spacing, "vehicle": "v",
                             "track_parameters": json.dumps(
                                 {"fastening": {"stiffness": stiffness}})})


def test_check_run_matches():
    check_run_matches(_run(), 20.0, 0.6)  # its own values, stiffness left out
    check_run_matches(_run(), 20.0 * (1 + 1e-7), 0.6, 40e6)  # within the tolerance
    with pytest.raises(InputError, match=r"--speed 25 m/s differs from the speed of the "
                       r"--wheel-loads run, 20 m/s"):
        check_run_matches(_run(), 25.0, 0.6)
    with pytest.raises(InputError, match=r"fastening spacing 0.65 m differs from the "
                       r"spacing of the --wheel-loads run, 0.6 m"):
        check_run_matches(_run(), 20.0, 0.65)
    with pytest.raises(InputError, match=r"fastening stiffness 30 MN/m differs from the "
                       r"track of the --wheel-loads run, 40 MN/m"):
        check_run_matches(_run(), 20.0, 0.6, 30e6)


def test_check_same_wheels():
    check_same_wheels(_run(), [0.0, -2.5], "c")
    with pytest.raises(InputError, match=r"--consist c is not the vehicle of the "
                       r"--wheel-loads run \(v\)"):
        check_same_wheels(_run(), [0.0, -2.4], "c")
    with pytest.raises(InputError, match="its wheels are elsewhere"):
        check_same_wheels(_run(), [0.0], "c")


def test_check_consist_speed():
    from railseat.params import load_consist

    cars = load_consist("a-type-6car")
    limit = cars.speed_limit()
    assert limit is not None
    check_consist_speed(cars, limit[0])
    check_consist_speed(cars, 2 * limit[0], allow_overspeed=True)
    with pytest.raises(InputError, match="is above the maximum operating speed of .*; "
                       "--allow-overspeed to compute it anyway"):
        check_consist_speed(cars, 1.01 * limit[0])


def test_consist_history_is_rsl_history_of_its_static_loads():
    from railseat.params import load_consist
    from railseat.vehicle import build_vehicle

    train = build_vehicle(load_consist("a-type-1car"))
    ds = consist_history(3.5, 0.6, 0.6, "a-type-1car", 22.0)
    ref = rsl_history(3.5, 0.6, 0.6, train.wheel_offsets, 22.0, train.static_wheel_loads(),
                      dt=1e-3)
    np.testing.assert_array_equal(ds.rail_seat_load.values, ref.rail_seat_load.values)
    fast = consist_history(3.5, 0.6, 0.6, "a-type-1car", 100.0)  # 10 steps a spacing
    assert float(fast.time[1]) == pytest.approx(0.6 / (10 * 100.0))


def test_from_model_static_route_and_its_result(tmp_path):
    m = builtin_model("liu2021")
    vals = option_factor_values(m)
    p = m.predict(**vals)
    res = from_model(m, p.A, p.B, vals, model_name="liu2021", route="static",
                     consist="a-type-1car", n_fastenings=2)
    assert isinstance(res, RailSeatLoads)
    assert res.speed == pytest.approx(80 / 3.6) and res.spacing == vals["fastening_spacing"]
    with pytest.raises(AttributeError):
        res.A = 0.0  # frozen
    s = res.summary("x.csv")
    assert s["output"] == "x.csv" and s["wheels"] == 4 and s["wheel_loads"] == \
        STATIC_WHEEL_LOADS
    assert s["max_rail_seat_load_N"] == float(res.history.rail_seat_load.max())
    df = res.to_frame()
    assert list(df.columns) == ["fastening_0_N", "fastening_1_N"] and df.index.name == "time_s"
    csv = res.save(tmp_path / "h.csv")
    back = pd.read_csv(csv, index_col="time_s")
    np.testing.assert_allclose(back["fastening_1_N"], df["fastening_1_N"])
    assert (back["wheel_loads"] == STATIC_WHEEL_LOADS).all()
    nc = res.save(tmp_path / "h.nc")
    from railseat.io import RSL_TITLE, open_result

    np.testing.assert_allclose(open_result(nc, kinds=(RSL_TITLE,)).rail_seat_load.values,
                               res.history.rail_seat_load.values)
    with pytest.raises(InputError, match="above the maximum operating speed"):
        from_model(m, p.A, p.B, vals, route="static", speed=200.0)
    with pytest.raises(InputError, match="route 'x'"):
        from_model(m, p.A, p.B, vals, route="x")


def test_from_model_simulated_route_needs_a_track():
    m = builtin_model("liu2021")
    m = type(m).from_dict({**m.to_dict(), "provenance": {}})
    vals = option_factor_values(m, "40 MN/m", "0.6 m")
    with pytest.raises(InputError, match="does not say which track it was built on"):
        from_model(m, 3.5, 0.6, vals, model_name="mine", route="simulated",
                   simulate=lambda cfg, label: pytest.fail("not simulated"))


# ----------------------------------------------------------------------------- prediction
def test_option_factor_values():
    m = builtin_model("liu2021")
    v = option_factor_values(m, "40 MN/m", None, ["fastening_spacing = 600 mm"])
    assert v == {"fastening_stiffness": pytest.approx(40e6),
                 "fastening_spacing": pytest.approx(0.6)}
    with pytest.raises(InputError, match="fastening_stiffness is given twice, by "
                       "--fastening-stiffness and by --factor"):
        option_factor_values(m, "40 MN/m", None, ["fastening_stiffness=30 MN/m"])
    with pytest.raises(InputError, match="--factor wants NAME=VALUE, got 'k'"):
        option_factor_values(m, extra=["k"])


def test_default_axle_load():
    m = builtin_model("liu2021")
    assert default_axle_load(m, "liu2021", 15e3) == (15e3, "--axle-load")
    load, note = default_axle_load(m, "liu2021")
    assert load == pytest.approx(14798, rel=1e-3)
    assert note.startswith(f"axle load {load / 1e3:.2f} t: the model's vehicle a-type-1car")
    bare = type(m).from_dict({**m.to_dict(), "provenance": {}})
    assert default_axle_load(bare, "mine") == (None, None)
    with pytest.raises(InputError, match="--dynamic-factor 1.5 multiplies a wheel load: "
                       "model 'mine' does not name its vehicle"):
        default_axle_load(bare, "mine", dynamic_factor=1.5)


def test_check_model_use():
    m = builtin_model("liu2021")
    check_model_use(m, "liu2021", "shijiazhuang-line1-monolithic", "a-type-6car")
    with pytest.raises(InputError, match="prediction model 'liu2021' does not answer for "
                       "this case: built for a .*build one for it: railseat build-model"):
        check_model_use(m, "liu2021", "zhai-ballasted-main-line")


# ----------------------------------------------------------------------------- design load
def test_track_overrides():
    from railseat.design_load import track_overrides

    assert track_overrides() == {}
    assert track_overrides("25 MN/m", "0.65 m") == {"fastening": {"stiffness": "25 MN/m",
                                                                  "spacing": "0.65 m"}}
    over = track_overrides(None, None, ['fastening.damping="60 kN*s/m"'])
    assert over["fastening"]["damping"] == "60 kN*s/m"
    with pytest.raises(InputError, match="design-load's --set changes the track"):
        track_overrides(None, None, ['speed="80 km/h"'])


def test_fra_irregularity():
    from railseat.design_load import fra_irregularity, track_conditions

    assert fra_irregularity(None) is None
    fra, sato = fra_irregularity(4)
    assert (fra.spectrum, fra.track_class) == ("fra", 4)
    assert sato == track_conditions()["very good"].irregularity[1]


def test_jsonable():
    from pathlib import Path

    from railseat.io import jsonable

    out = jsonable({1: (np.float64(2.5), np.array([1.0, np.nan]), float("inf"), Path("a"),
                        np.int64(3))})
    assert out == {"1": [2.5, [1.0, None], None, "a", 3]}
    assert type(out["1"][4]) is int


def test_predict_case_and_its_result():
    from railseat.prediction import CasePrediction, predict_case

    m = builtin_model("liu2021")
    vals = option_factor_values(m)
    res = predict_case(m, "liu2021", vals, dynamic_factor=1.5)
    assert isinstance(res, CasePrediction) and res.history is None
    ref = m.predict(**vals, axle_load=res.prediction.wheel_load * 2 / 9.81,
                    dynamic_factor=1.5)
    assert float(res.prediction.A) == float(ref.A)
    out = res.summary(["w"])
    assert out["warnings"] == ["w"] and out["axle_load_source"] == res.load_note
    assert res.load_note.startswith("axle load 14.80 t: the model's vehicle a-type-1car")
    text = res.report()
    assert f"A = {float(res.prediction.A):.4f}" in text and "× dynamic factor 1.5" in text
    assert text.splitlines()[0] == "  ".join(
        f"{f.symbol} = {vals[f.name] / f.si_per_unit:g} {f.unit}" for f in m.factors)
    given = predict_case(m, "liu2021", vals, axle_load="16 t")
    assert given.axle_load_source == "--axle-load" and given.load_note is None
    # with a consist: the history of its static wheel loads
    train = predict_case(m, "liu2021", vals, consist="a-type-1car", speed=20.0)
    ds = consist_history(float(train.prediction.A), float(train.prediction.B),
                         vals["fastening_spacing"], "a-type-1car", 20.0)
    np.testing.assert_array_equal(train.history.rail_seat_load.values,
                                  ds.rail_seat_load.values)
    assert train.summary()["max_rail_seat_load_history_N"] == float(ds.rail_seat_load.max())
    import matplotlib.pyplot as plt

    plt.close(train.figure())


def test_export_result(tmp_path):
    from railseat.errors import InputError as IE
    from railseat.export import Export, export_result, history_table, open_checked

    m = builtin_model("liu2021")
    vals = option_factor_values(m)
    p = m.predict(**vals)
    path = from_model(m, p.A, p.B, vals, route="static", consist="a-type-1car",
                      n_fastenings=2).save(tmp_path / "h.nc")
    ds = open_checked(path)
    assert ds.attrs["wheel_loads"] == STATIC_WHEEL_LOADS
    res = export_result(path)
    assert isinstance(res, Export) and res.psd is None
    pd.testing.assert_frame_equal(res.to_frame(), history_table(res.history))
    s = res.summary()
    assert (s["quantity"], s["channels"], s["files"]) == ("rail_seat_load", 2, [])
    with pytest.raises(IE, match="made without its spectra"):
        res.save(psd=tmp_path / "p.csv")
    full = export_result(path, with_spectra=True)
    files = full.save(tmp_path / "x.csv", tmp_path / "p.csv", tmp_path / "b.nc")
    assert [f.name for f in files] == ["x.csv", "p.csv", "b.nc"]
    assert full.summary(files)["psd_resolution_Hz"] > 0
    back = pd.read_csv(tmp_path / "p.csv", index_col=0)
    np.testing.assert_allclose(back.iloc[:, 0], full.psd.iloc[:, 0])
    text = tmp_path / "t.nc"
    text.write_text("not netCDF")
    with pytest.raises(IE, match="not a netCDF-4 file"):
        open_checked(text)


def test_model_sweep_result(tmp_path):
    from railseat.sweep import SWEEP_FILES, Sweep, model_sweep, parse_range, sweep_model

    m = builtin_model("liu2021")
    r = [parse_range("fastening_stiffness=20 MN/m..50 MN/m", 3)]
    res = model_sweep(m, "liu2021", r, dynamic_factor=1.2)
    assert isinstance(res, Sweep) and res.failures == {}
    assert res.title == "prediction model liu2021, axle load 14.8 t, dynamic factor 1.2"
    ref = sweep_model(m, r, "14.8 t", 1.2, m.factor_values({}))
    pd.testing.assert_frame_equal(res.to_frame(), ref)
    files = res.save(tmp_path)
    assert [f.name for f in files] == list(SWEEP_FILES)
    back = pd.read_csv(tmp_path / "sweep.csv")
    np.testing.assert_allclose(back["A"], ref["A"])
    assert json.loads((tmp_path / "sweep.json").read_text())[0]["A"] == \
        pytest.approx(ref["A"].iloc[0])


def test_lsr_of_result(tmp_path):
    from railseat.lsr.extract import extract_lsr, lsr_of_result
    from railseat.simulation import RunConfig, simulate, write_netcdf

    ds = simulate(RunConfig(n_measured=2, irregularity=(), margin=4.0))
    path = write_netcdf(ds, tmp_path / "run.nc")
    curve = lsr_of_result(path, method="single", x_max=2.0)
    ref = extract_lsr(ds, method="single", x_max=2.0)
    assert curve.summary() == pytest.approx(ref.summary(), nan_ok=True)
    out = curve.save(tmp_path / "lsr.csv")
    pd.testing.assert_frame_equal(pd.read_csv(out), curve.to_frame(), check_dtype=False)
    with pytest.raises(InputError, match="--x-max 30 must be in 0.5…20 fastening spacings"):
        lsr_of_result(path, x_max=30)
