"""The command line, end to end."""

import json

from typer.testing import CliRunner

from railseat.cli import app

runner = CliRunner()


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


def test_lsr_command(tmp_path):
    out = tmp_path / "r.nc"
    r = runner.invoke(app, ["simulate", "-o", str(out)])
    assert r.exit_code == 0, r.output
    csv, png = tmp_path / "curve.csv", tmp_path / "curve.png"
    r = runner.invoke(app, ["lsr", str(out), "--json", "-o", str(csv), "--plot", str(png)])
    assert r.exit_code == 0, r.output
    s = json.loads(r.stdout)
    assert s["fastenings_over_1_percent"] == 5 and 0.3 < s["peak_lsr_mean_curve"] < 0.45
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
    assert 0.3 < out["peak_lsr"] < 0.45 and out["max_rail_seat_load_N"] > 20e3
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
    out = tmp_path / "rsl.csv"
    r = runner.invoke(app, ["rsl", "liu2021", "--consist", "a-type-1car", "--speed", "80 km/h",
                            "-o", str(out), "--n-fastenings", "2", "--json"])
    assert r.exit_code == 0, r.output
    s = json.loads(r.stdout)
    assert s["wheels"] == 4 and out.read_text().startswith("time_s,fastening_0_N")


def test_design_command_small_study(tmp_path):
    study = tmp_path / "study.toml"
    study.write_text('method = "bogie-half"\n[base]\nn_measured = 1\nmargin = 4.0\n'
                     'irregularity = []\ndt = 5e-4\n', encoding="utf-8")
    r = runner.invoke(app, ["design", str(study), "-o", str(tmp_path / "d"), "--workers", "2",
                            "--json"])
    assert r.exit_code == 0, r.output
    out = json.loads(r.stdout)
    assert len(out["table"]) == 10 and (tmp_path / "d" / "prediction_model.json").exists()


def test_public_api_reexports():
    import railseat

    for name in railseat.__all__:
        assert getattr(railseat, name) is not None, name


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
