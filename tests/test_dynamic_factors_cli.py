"""`railseat dynamic-factors`: the simulation-implied factors beside the codes', per track
condition × speed, through the real command (the codes' columns by hand; the implied
factor and the implied n tied by Eisenmann's own statement)."""

import json

import pandas as pd
import pytest
from typer.testing import CliRunner

from railseat.cli import app
from railseat.design_load import eisenmann_t

runner = CliRunner()


def test_dynamic_factors_table_and_files(tmp_path):
    r = runner.invoke(app, ["dynamic-factors", "--conditions", "good,poor", "--speeds",
                            "50,100 km/h", "--replicates", "2", "--n-measured", "3",
                            "-o", str(tmp_path), "--json"])
    assert r.exit_code == 0, r.output
    rows = json.loads(r.stdout)["rows"]
    assert [(x["condition"], round(x["speed_km_per_h"])) for x in rows] == \
        [("good", 50), ("good", 100), ("poor", 50), ("poor", 100)]
    t = eisenmann_t(0.997)
    for x in rows:
        v = x["speed_km_per_h"]
        eta = 1.0 if v <= 60 else 1 + (v - 60) / 140
        n = {"good": 0.2, "poor": 0.3}[x["condition"]]
        assert x["Eisenmann"] == pytest.approx(1 + t * n * eta)
        assert x["German (Schramm)"] == pytest.approx(1 + v**2 / 30000)
        assert x["Chinese quasi-static (1 + α + β)"] == pytest.approx(1 + 0.6 * v / 100)
        # Talbot: V in mph over the wheel diameter in inches (840 mm, the A-type car's)
        assert x["AREMA (Talbot)"] == pytest.approx(1 + 33 * (v / 1.609344) / (100 * 840 / 25.4))
        # σ_Q = n·η·Q: the implied factor and the implied n are one statement
        assert x["implied_wheel_factor"] == pytest.approx(1 + t * x["implied_eisenmann_n"] * eta)
        assert 1.0 < x["implied_wheel_factor"] < 2.0
        lo, hi = x["implied_rail_seat_factor_ci"]  # the rail seat factor with its interval
        assert lo <= x["implied_rail_seat_factor"] <= hi
        assert x["refused"] is None
    for name in ("factors.csv", "factors.json", "factors.png"):
        assert (tmp_path / name).stat().st_size > 0
    assert len(pd.read_csv(tmp_path / "factors.csv")) == 4


def test_dynamic_factors_bad_condition(tmp_path):
    r = runner.invoke(app, ["dynamic-factors", "--conditions", "splendid", "-o",
                            str(tmp_path)])
    assert r.exit_code == 2
    assert "track condition must be one of" in r.stderr
