"""The command line, end to end."""

import json

import numpy as np
import pytest
from typer.testing import CliRunner

from railseat.cli import app
from railseat.reference import discrete_support_reactions

runner = CliRunner()


def paper_eq7(kf_mn: float, a: float) -> tuple[float, float, float, float]:
    """A, B of Liu et al. 2021 eq. (7a), (7b) (coded factors z₁ = (k_f − 35)/Δ₁,
    z₂ = (a − 0.575)/Δ₂, Table 4: Δ = 15/γ MN/m and 0.075/γ m, γ = 1.078 the star arm),
    and the bound of their difference from any regression that rounds to the printed
    coefficients: each is printed to 3 decimals (±0.0005), so |ΔA| ≤ 0.0005·Σ|term|."""
    gamma = 1.0781  # the paper's 1.078 (printed to 3 decimals)
    z1, z2 = (kf_mn - 35.0) / (15.0 / gamma), (a - 0.575) / (0.075 / gamma)
    terms = np.array([1.0, z1, z2, z1 * z2, z1 * z1, z2 * z2])
    A = terms @ [3.544, 0.072, 0.124, -0.074, 0.023, 0.018]
    B = terms @ [0.339, 0.038, 0.061, -0.044, 0.036, 0.049]
    bound = 0.0005 * np.abs(terms).sum()
    return float(A), float(B), float(bound), float(bound)


def test_reproduce_from_table_json(tmp_path):
    r = runner.invoke(app, ["reproduce", "liu2021", "--from-table", "-o", str(tmp_path), "--json"])
    assert r.exit_code == 0, r.output
    out = json.loads(r.stdout)
    assert abs(out["gamma"] - 1.078) < 5e-4
    assert abs(out["regressions"]["A"]["coefficients"]["1"]["coef"] - 3.544) < 1e-3
    for name in ["response_surfaces.png", "regression_vs_table.png", "table4_coding.csv"]:
        assert (tmp_path / name).stat().st_size > 0


def test_reproduce_from_table_text(tmp_path):
    r = runner.invoke(app, ["reproduce", "liu2021", "--from-table", "-o", str(tmp_path)])
    assert r.exit_code == 0, r.output
    assert "eq. 7a" in r.output and "eq. 8b" in r.output


def test_static_json_and_plot(tmp_path):
    p = tmp_path / "static.png"
    r = runner.invoke(app, ["static", "--json", "--plot", str(p), "--position", "0.1"])
    assert r.exit_code == 0, r.output
    out = json.loads(r.stdout)
    above, mid = out["cases"][0], out["cases"][1]
    assert above["fastenings_over_1_percent"] == 5 and mid["fastenings_over_1_percent"] == 6
    assert abs(above["sum"] - 1) < 1e-9
    assert len(out["cases"]) == 3 and p.stat().st_size > 0


def test_classical_json():
    r = runner.invoke(app, ["classical", "bian2014-model-test", "--json"])
    assert r.exit_code == 0, r.output
    methods = {m["method"]: m["max_lsr"] for m in json.loads(r.stdout)["methods"]}
    assert methods["three adjacent sleepers"] == 0.5
    assert methods["AS 1085.14"] is None


def test_bad_track_file_is_a_clear_error(tmp_path):
    p = tmp_path / "bad.toml"
    p.write_text('name = "bad"\n[fastening]\nstiffness = "-4 MN/m"\ndamping = 0\n'
                 'spacing = 0.6\n', encoding="utf-8")
    r = runner.invoke(app, ["static", str(p)])
    assert r.exit_code == 2
    assert "fastening.stiffness" in r.output


def test_simulate_json(tmp_path):
    run = tmp_path / "run.toml"
    run.write_text("n_measured = 2\nmargin = 4.0\n", encoding="utf-8")
    out = tmp_path / "r.nc"
    r = runner.invoke(app, ["simulate", str(run), "-o", str(out), "--json"])
    assert r.exit_code == 0, r.output
    summary = json.loads(r.stdout)
    assert out.exists() and summary["speed_km_per_h"] == 80.0
    assert 0.3 < summary["peak_fastening_force_N"] / summary["static_wheel_load_N"] < 0.6


def test_simulate_bad_run_file(tmp_path):
    run = tmp_path / "run.toml"
    run.write_text("dt = -1\n", encoding="utf-8")
    r = runner.invoke(app, ["simulate", str(run), "-o", str(tmp_path / "x.nc")])
    assert r.exit_code == 2 and "dt = -1" in r.output


def test_a_long_zone_runs_on_the_window_but_too_many_stored_steps_are_refused(tmp_path):
    # 3 000 measured fastenings (1.8 km) on the whole track stored every step would be
    # ≈ 7.5 GiB: refused before any work, naming what to change
    run = tmp_path / "run.toml"
    run.write_text("n_measured = 3000\nirregularity = []\nmoving_window = false\n",
                   encoding="utf-8")
    r = runner.invoke(app, ["simulate", str(run), "-o", str(tmp_path / "x.nc")])
    assert r.exit_code == 2, r.output
    assert "GiB" in r.output and "output_every ≥" in r.output and "n_measured" in r.output
    assert not (tmp_path / "x.nc").exists()
    # on the moving window the same zone is the same window of track, and its stored
    # histories are the band of fastenings the window holds: ≈ 0.3 GiB, not 7.5
    from railseat.simulation import RunConfig, prepare_run

    small = prepare_run(RunConfig(n_measured=10, irregularity=()))
    long = prepare_run(RunConfig(n_measured=3000, irregularity=()))
    assert long.model.n_dof == small.model.n_dof
    band = long.system.band_width
    assert band < 200 and band == long.model.fastening_x.size
    n_rows = long.n_steps
    assert 8 * n_rows * (2 * band + 3 * 4 + 10) < 0.5 * 2**30


RIGID_TRACK = """name = "chn60-on-rigid-base"
description = "the Shijiazhuang rail and fastenings on a rigid base"
rail = "chn60"
base = "rigid"
[fastening]
stiffness = "40.73 MN/m"
damping = "9.9 kN*s/m"
spacing = "0.6 m"
"""


def test_lsr_command(tmp_path):
    """`lsr` on a quasi-static run (10 km/h, smooth rail, Euler–Bernoulli rail on rigid
    supports) gives the static bogie-half curve: its peak is the reaction of the fastening
    under the leading wheel with the trailing wheel 2.5 m behind, 0.36201 of one wheel's
    load, by the flexibility method of railseat.reference (a Green's function, no code shared
    with railseat.track). Quasi-static: dynamic terms ∝ v² are ≈ 1e-4 of it at 10 km/h
    (measured 3e-5), so 5e-4 absolute."""
    from railseat.params import load_track

    track = tmp_path / "rigid.toml"
    track.write_text(RIGID_TRACK, encoding="utf-8")
    run = tmp_path / "run.toml"
    run.write_text(f'track = "{track.as_posix()}"\nspeed = "10 km/h"\nirregularity = []\n'
                   'rail_model = "euler"\nn_measured = 4\nmargin = 4.0\n', encoding="utf-8")
    out = tmp_path / "r.nc"
    r = runner.invoke(app, ["simulate", str(run), "-o", str(out)])
    assert r.exit_code == 0, r.output
    csv, png = tmp_path / "curve.csv", tmp_path / "curve.png"
    r = runner.invoke(app, ["lsr", str(out), "--json", "-o", str(csv), "--plot", str(png)])
    assert r.exit_code == 0, r.output
    s = json.loads(r.stdout)
    tr = load_track(track)
    xi, R = discrete_support_reactions(tr.rail.bending_stiffness, tr.fastening.stiffness,
                                       0.6, [0.0, -2.5], [1.0, 1.0])
    assert R[xi == 0][0] == pytest.approx(0.36201, abs=1e-5)
    assert s["peak_lsr_mean_curve"] == pytest.approx(R[xi == 0][0], abs=5e-4)
    assert s["fastenings_over_1_percent"] == 5
    assert s["fit_r_squared"] > 0.9
    assert csv.stat().st_size > 0 and png.stat().st_size > 0
    r = runner.invoke(app, ["lsr", str(tmp_path / "none.nc")])
    assert r.exit_code == 2


def test_predict_json_units_and_warning():
    r = runner.invoke(app, ["predict", "liu2021", "--fastening-stiffness", "40e6",
                            "--fastening-spacing", "0.6", "--axle-load", "14.8 t", "--json"])
    assert r.exit_code == 0, r.output
    out = json.loads(r.stdout)
    assert out["factors"]["fastening_stiffness"]["value"] == 40.0  # 40e6 N/m → 40 MN/m
    assert out["warnings"] == []
    # the model is the paper's regression (refitted on its Table 5): its peak γ(0) = e^A %
    # is the printed eq. (7a)'s to the rounding of the printed coefficients
    A, _, dA, _ = paper_eq7(40.0, 0.6)
    assert np.log(100 * out["peak_lsr"]) == pytest.approx(A, abs=dA)
    assert out["max_rail_seat_load_N"] == pytest.approx(out["peak_lsr"] * 14.8e3 * 9.81 / 2,
                                                        rel=1e-12)
    # outside the model's domain: refused, unless asked for
    r = runner.invoke(app, ["predict", "liu2021", "--fastening-stiffness", "80 MN/m", "--json"])
    assert r.exit_code == 2
    assert "outside the prediction model's domain: fastening_stiffness = 80 MN/m " \
        "(domain 20…50 MN/m)" in r.stderr and "--extrapolate" in r.stderr
    r = runner.invoke(app, ["predict", "liu2021", "--fastening-stiffness", "80 MN/m",
                            "--extrapolate", "--json"])
    assert r.exit_code == 0, r.output
    assert "fastening_stiffness" in json.loads(r.stdout)["warnings"][0]
    # even then, a model that gives no load sharing is refused (400 MN/m: LSR in millions)
    r = runner.invoke(app, ["predict", "liu2021", "--fastening-stiffness", "400 MN/m",
                            "--extrapolate", "--json"])
    assert r.exit_code == 2 and "not a load sharing" in r.stderr


def test_rsl_csv(tmp_path):
    """The CSV history is RSL_i(t) = Σ_j P_j(t)·γ((x_j(t) − x_i)/a), γ = e^{A − Bx²} %
    (Liu et al. 2021 eq. 1), with the wheel–rail forces of the car simulated at 80 km/h
    (seed 0, its statement) on the model's track: recomputed here from a run of the same
    case by `simulate` (its measured fastenings are the history's), the CSV is a stretch
    of that series to rounding; A, B are the paper's eq. (7) at 40.73 MN/m, 0.6 m."""
    import pandas as pd

    from railseat.simulation import RunConfig, simulate

    out = tmp_path / "rsl.csv"
    r = runner.invoke(app, ["rsl", "liu2021", "--consist", "a-type-1car", "--speed", "80 km/h",
                            "-o", str(out), "--n-fastenings", "2", "--json"])
    assert r.exit_code == 0, r.output
    s = json.loads(r.stdout)
    assert s["wheels"] == 4 and out.read_text().startswith("time_s,fastening_0_N")
    A, B, dA, dB = paper_eq7(40.73, 0.6)
    assert s["A"] == pytest.approx(A, abs=dA) and s["B"] == pytest.approx(B, abs=dB)
    df = pd.read_csv(out)
    assert (df["wheel_loads"] == s["wheel_loads"]).all() and "seed 0" in s["wheel_loads"]
    sim = simulate(RunConfig(vehicle="a-type-1car", speed="80 km/h", seed=0, n_measured=2))
    a = float(sim.attrs["fastening_spacing"])
    xf = sim.fastening_x.values[sim.in_zone.values]
    P, xw = sim.wheel_rail_force.values, sim.wheel_position.values
    n = len(df)
    np.testing.assert_allclose(np.diff(df["time_s"]), float(sim.attrs["dt"]), rtol=1e-9)
    k0 = None  # where the history starts in the run: found on fastening 0
    for i in (0, 1):
        full = (P * np.exp(s["A"] - s["B"] * ((xw - xf[i]) / a) ** 2) / 100).sum(axis=1)
        col = df[f"fastening_{i}_N"].to_numpy()
        err = [np.max(np.abs(full[k:k + n] - col)) for k in range(full.size - n + 1)]
        k0 = int(np.argmin(err)) if k0 is None else k0
        assert err[k0] < 1e-9 * col.max(), (i, k0, min(err))
    # the stretch is the passage: the front wheel 3a before fastening 0 at its start
    assert xw[k0, 0] == pytest.approx(xf[0] - 3 * a, abs=22.2 * float(sim.attrs["dt"]))


def test_design_command_small_study(tmp_path):
    """`design` on a smooth track: the ten runs are the paper's quadratic orthogonal design
    (Table 4: four corners, four star points, two centre runs; star arm
    γ = √((√((m_c + 2p + m₀)·m_c) − m_c)/2) = 1.0781 for p = 2 factors, m_c = 4 corners,
    m₀ = 2 centre runs, the paper's 1.078; levels k_f = 35 + 15·z₁/γ MN/m,
    a = 0.575 + 0.075·z₂/γ m); the centre run's A, B those of the same run simulated and
    extracted on its own; the regressions the least-squares fits of eq. (5)'s terms to the
    table (numpy's lstsq here)."""
    from railseat.lsr.extract import extract_lsr
    from railseat.simulation import RunConfig, simulate

    study = tmp_path / "study.toml"
    study.write_text('method = "bogie-half"\n[base]\nn_measured = 1\nmargin = 4.0\n'
                     'irregularity = []\ndt = 5e-4\n', encoding="utf-8")
    r = runner.invoke(app, ["design", str(study), "-o", str(tmp_path / "d"), "--workers", "2",
                            "--json"])
    assert r.exit_code == 0, r.output
    out = json.loads(r.stdout)
    assert len(out["table"]) == 10 and (tmp_path / "d" / "prediction_model.json").exists()
    g = np.sqrt((np.sqrt((4 + 2 * 2 + 2) * 4) - 4) / 2)
    assert g == pytest.approx(1.078, abs=5e-4)
    rows = out["table"]
    z = np.array([[x["z1"], x["z2"]] for x in rows])
    expect = {(1, 1), (1, -1), (-1, 1), (-1, -1), (g, 0), (-g, 0), (0, g), (0, -g), (0, 0)}
    assert {tuple(np.round(p, 9)) for p in z} == {tuple(np.round(p, 9)) for p in expect}
    assert np.count_nonzero(np.all(z == 0, axis=1)) == 2
    kf = np.array([x["fastening_stiffness [MN/m]"] for x in rows])
    a = np.array([x["fastening_spacing [m]"] for x in rows])
    np.testing.assert_allclose(kf, 35 + 15 * z[:, 0] / g, rtol=1e-9)
    np.testing.assert_allclose(a, 0.575 + 0.075 * z[:, 1] / g, rtol=1e-9)
    centre = next(x for x in rows if x["z1"] == 0 and x["z2"] == 0)
    ds = simulate(RunConfig(n_measured=1, margin=4.0, irregularity=(), dt=5e-4,
                            track_overrides={"fastening": {"stiffness": "35 MN/m",
                                                           "spacing": "0.575 m"}}))
    fit = extract_lsr(ds, method="bogie-half").fit
    assert centre["A"] == pytest.approx(fit.A, abs=1e-9)
    assert centre["B"] == pytest.approx(fit.B, abs=1e-9)
    X = np.column_stack([np.ones(10), z[:, 0], z[:, 1], z[:, 0] * z[:, 1], z[:, 0] ** 2,
                         z[:, 1] ** 2])
    for resp in ("A", "B"):
        beta = np.linalg.lstsq(X, [x[resp] for x in rows], rcond=None)[0]
        coef = out["regressions"][resp]["coefficients"]
        got = [coef[t]["coef"] for t in ("1", "z1", "z2", "z1*z2", "z1^2", "z2^2")]
        np.testing.assert_allclose(got, beta, rtol=1e-8, atol=1e-10)


def test_public_api_reexports():
    """Every name of railseat.__all__ is the object of the module that defines it (the lazy
    table cannot point at a namesake elsewhere), and __all__ holds exactly the lazy names
    and the two defined in railseat itself; an unknown name is an AttributeError."""
    import importlib

    import railseat

    lazy = railseat._LAZY
    assert sorted(railseat.__all__) == sorted({*lazy, "__version__", "show_versions"})
    assert len(railseat.__all__) == len(set(railseat.__all__))
    for name, module in lazy.items():
        obj = getattr(railseat, name)
        assert obj is getattr(importlib.import_module(module), name), name
        assert obj.__module__ == module, (name, obj.__module__)
        assert obj.__doc__, name
    with pytest.raises(AttributeError, match="no attribute 'simulat'"):
        railseat.simulat  # noqa: B018


def test_version_info_and_dir():
    import railseat

    r = runner.invoke(app, ["--version"])
    assert r.exit_code == 0 and r.output.strip() == f"railseat {railseat.__version__}"
    r = runner.invoke(app, ["info", "--json"])
    assert r.exit_code == 0
    info = json.loads(r.stdout)
    assert info["railseat"] == railseat.__version__ and info["numpy"]
    assert {"simulate", "PredictionModel", "RunConfig"} <= set(dir(railseat))


def test_one_version_everywhere():
    """The version is written once (railseat/_version.py): the installed metadata
    (pyproject.toml reads it from there) and CITATION.cff say the same."""
    import re
    from importlib.metadata import version
    from pathlib import Path

    import railseat

    assert version("railseat") == railseat.__version__
    cff = (Path(__file__).parents[1] / "CITATION.cff").read_text(encoding="utf-8")
    assert re.search(r"^version: (.+)$", cff, re.M).group(1) == railseat.__version__


def test_predict_plot(tmp_path):
    png = tmp_path / "gamma.png"
    r = runner.invoke(app, ["predict", "liu2021", "--fastening-stiffness", "30 MN/m",
                            "--plot", str(png), "--json"])
    assert r.exit_code == 0, r.output
    assert json.loads(r.stdout)["plot"] == str(png) and png.stat().st_size > 0
    r = runner.invoke(app, ["predict", "liu2021", "--plot", str(tmp_path / "g.txt")])
    assert r.exit_code == 2 and "unknown format" in r.stderr


def test_predict_plot_with_a_train(tmp_path):
    png = tmp_path / "gamma_rsl.png"
    r = runner.invoke(app, ["predict", "liu2021", "--plot", str(png), "--consist",
                            "a-type-1car", "--axle-load", "14.8 t", "--json"])
    assert r.exit_code == 0, r.output
    out = json.loads(r.stdout)
    # the history's peak is at most the single-wheel peak LSR × wheel load plus the
    # neighbouring wheel's share (2.5 m away), and at least the single-wheel peak
    assert out["max_rail_seat_load_N"] <= out["max_rail_seat_load_history_N"] * 1.0001
    assert png.stat().st_size > 0
    r = runner.invoke(app, ["predict", "liu2021", "--consist", "a-type-1car"])
    assert r.exit_code == 2 and "give --plot too" in r.stderr
