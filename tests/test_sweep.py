"""Sweeps from a prediction model and from simulations, through the real command."""

import json

import numpy as np
import pandas as pd
import pytest
from typer.testing import CliRunner

from railseat.cli import app
from railseat.prediction import PredictionModel
from railseat.simulation import RunConfig, simulate
from railseat.study import parameters as P
from railseat.sweep import parse_range

runner = CliRunner()


def test_parse_range_units_and_errors():
    r = parse_range("fastening_stiffness=20 MN/m..60 MN/m", 5)
    assert np.allclose(r.values, [20e6, 30e6, 40e6, 50e6, 60e6])
    assert np.allclose(r.display(), [20, 30, 40, 50, 60]) and r.display_unit == "MN/m"
    assert parse_range("speed=60 km/h..100 km/h", 3).values[1] == pytest.approx(80 / 3.6)
    for bad, msg in (("fastening_stiffness=20..60", "outside the plausible range"),
                     ("stiffness=20 MN/m..60 MN/m", "unknown parameter"),
                     ("fastening_stiffness=60 MN/m..20 MN/m", "FROM < TO"),
                     ("fastening_stiffness:20 MN/m", "NAME=FROM..TO")):
        with pytest.raises(ValueError, match=msg):
            parse_range(bad, 3)


def test_model_sweep_matches_the_model_and_flags_the_domain(tmp_path):
    args = ["sweep", "--factor", "fastening_stiffness=20 MN/m..60 MN/m", "--points", "5",
            "--model", "liu2021", "-o", str(tmp_path), "--axle-load", "16 t", "--json"]
    r = runner.invoke(app, args)  # 60 MN/m is outside: refused unless asked for
    assert r.exit_code == 2 and "outside the prediction model's domain" in r.stderr
    assert not (tmp_path / "sweep.csv").exists()
    r = runner.invoke(app, [*args[:7], "-o", str(tmp_path / "new"), *args[9:]])
    assert r.exit_code == 2 and "outside the prediction model" in r.stderr
    assert not (tmp_path / "new").exists()  # no folder made either
    r = runner.invoke(app, [*args, "--extrapolate"])
    assert r.exit_code == 0, r.output
    assert "outside the prediction model's domain" in r.stderr
    df = pd.read_csv(tmp_path / "sweep.csv")
    m = PredictionModel.load("liu2021")
    for _, row in df.iterrows():
        # the other factor from the track set (0.60 m), as predict does
        p = m.predict(fastening_stiffness=row["fastening_stiffness_SI"],
                      fastening_spacing=0.6, axle_load="16 t", check_domain=False)
        assert row["A"] == pytest.approx(float(p.A)) and row["B"] == pytest.approx(float(p.B))
        assert row["max_rail_seat_load_N"] == pytest.approx(float(p.max_rail_seat_load))
    assert df["in_domain"].tolist() == [True, True, True, True, False]  # domain 20–50 MN/m
    assert (tmp_path / "sweep.png").stat().st_size > 0
    assert len(json.loads(r.stdout)["table"]) == 5


def test_two_factor_model_grid(tmp_path):
    r = runner.invoke(app, ["sweep", "--factor", "fastening_stiffness=20 MN/m..50 MN/m",
                            "--factor", "fastening_spacing=0.5 m..0.65 m", "--points", "3",
                            "--model", "liu2021", "-o", str(tmp_path)])
    assert r.exit_code == 0, r.output
    assert len(pd.read_csv(tmp_path / "sweep.csv")) == 9


def test_simulated_sweep_equals_separate_simulations(tmp_path):
    run = tmp_path / "base.toml"
    run.write_text("n_measured = 2\nmargin = 4.0\nirregularity = []\n", encoding="utf-8")
    r = runner.invoke(app, ["sweep", "--factor", "fastening_stiffness=25 MN/m..45 MN/m",
                            "--points", "2", "--run-file", str(run), "-o", str(tmp_path / "s"),
                            "--workers", "1"])
    assert r.exit_code == 0, r.output
    df = pd.read_csv(tmp_path / "s" / "sweep.csv")
    base = RunConfig(n_measured=2, margin=4.0, irregularity=())
    for _, row in df.iterrows():
        ds = simulate(P.apply(base, "fastening_stiffness", row["fastening_stiffness_SI"]))
        peak = float(ds.fastening_force.where(ds.in_zone).max())
        assert row["max_rail_seat_load_N"] == pytest.approx(peak, rel=1e-9)
    assert df["max_rail_seat_load_N"].iloc[1] > df["max_rail_seat_load_N"].iloc[0]


def test_sweep_refuses_mixed_routes(tmp_path):
    r = runner.invoke(app, ["sweep", "--factor", "speed=60 km/h..100 km/h", "--model",
                            "liu2021", "-o", str(tmp_path)])
    assert r.exit_code == 2 and "cannot sweep 'speed'" in r.stderr
    r = runner.invoke(app, ["sweep", "--factor", "speed=60 km/h..100 km/h", "--axle-load",
                            "16 t", "-o", str(tmp_path)])
    assert r.exit_code == 2 and "belong to the --model route" in r.stderr


def test_failed_sweep_points_are_written_then_reported(tmp_path):
    run = tmp_path / "base.toml"
    run.write_text('n_measured = 2\n[[irregularity]]\nspectrum = "csv"\nfile = "gone.csv"\n'
                   'sign = "dip"\n', encoding="utf-8")
    r = runner.invoke(app, ["sweep", "--factor", "speed=60 km/h..80 km/h", "--points", "2",
                            "--run-file", str(run), "-o", str(tmp_path / "s"),
                            "--workers", "1"])
    assert r.exit_code == 1, r.output
    assert "sweep (the table marks the missing points): 2 run(s) failed" in r.stderr
    assert "gone.csv: no such file" in r.stderr
    df = pd.read_csv(tmp_path / "s" / "sweep.csv")
    assert df["status"].tolist() == ["failed", "failed"]
