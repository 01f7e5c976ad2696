"""The design rail seat load: dynamic factors by hand, the simulation route against
simulate + lsr run separately, the model route's domain, through the real command."""

import json

import numpy as np
import pytest
from typer.testing import CliRunner

from railseat.cli import app
from railseat.lsr.dynamic_factors import arema_talbot, eisenmann, german_schramm
from railseat.lsr.extract import extract_lsr
from railseat.simulation import RunConfig, simulate

runner = CliRunner()


def test_eisenmann_by_hand():
    # φ = 1 + t·n·η: 100 km/h, good track (n = 0.2), t = 3: η = 1 + 40/140
    assert eisenmann(100 / 3.6, "good", 3).value == pytest.approx(1 + 3 * 0.2 * (1 + 40 / 140))
    assert eisenmann(50 / 3.6, "very good", 2).value == pytest.approx(1.2)  # η = 1 below 60
    assert eisenmann(200 / 3.6, "poor", 1).value == pytest.approx(1 + 0.3 * 2.0)
    with pytest.raises(ValueError, match="up to 200 km/h"):
        eisenmann(250 / 3.6)
    with pytest.raises(ValueError, match="track condition"):
        eisenmann(20.0, "excellent")


def test_german_schramm_by_hand():
    # 80 km/h: 1 + 6400/30000; 120 km/h: 1 + 4.5·14400/1e5 − 1.5·1728000/1e7
    assert german_schramm(80 / 3.6).value == pytest.approx(1 + 6400 / 30000)
    assert german_schramm(120 / 3.6).value == pytest.approx(1 + 0.648 - 0.2592)
    with pytest.raises(ValueError, match="up to 200 km/h"):
        german_schramm(250 / 3.6)


def test_arema_talbot_by_hand():
    # 100 km/h = 62.137 mph, 840 mm = 33.071 in: θ = 33·62.137/(100·33.071) = 0.62004
    assert arema_talbot(100 / 3.6, 0.84).value == pytest.approx(1.62004, abs=1e-5)


@pytest.fixture(scope="module")
def table():
    r = runner.invoke(app, ["design-load", "--fastening-stiffness", "25 MN/m",
                            "--fastening-spacing", "0.65 m", "--axle-load", "16 t",
                            "--speed", "100 km/h", "--n-measured", "4", "--dynamic-factor",
                            "1.5", "--json"])
    assert r.exit_code == 0, r.output
    return json.loads(r.stdout)


def test_simulation_route_equals_simulate_and_lsr_run_separately(table):
    # the same run by hand: 16 t on a car of 14.8 t per axle is a mass factor 16/14.8
    cfg = RunConfig(track_overrides={"fastening": {"stiffness": "25 MN/m",
                                                   "spacing": "0.65 m"}},
                    speed="100 km/h", n_measured=4, mass_factor=16e3 / 14798.0)
    ds = simulate(cfg)
    peaks = ds.fastening_force.where(ds.in_zone, drop=True).max("time").values
    rows = {r["route"]: r for r in table["routes"]}
    assert rows["simulation: peak over the measured fastenings"]["rail_seat_load_N"] == \
        pytest.approx(peaks.max(), rel=1e-6)
    stat = peaks.mean() + 2 * peaks.std(ddof=1)
    assert rows["simulation: mean + 2σ of the per-fastening peaks"]["rail_seat_load_N"] == \
        pytest.approx(stat, rel=1e-6)
    fit = extract_lsr(ds, method="bogie-half").fit
    P0 = float(ds.static_wheel_load.max())
    assert P0 == pytest.approx(16e3 * 9.81 / 2, rel=1e-9)  # half the weight of a 16 t axle
    assert rows["simulation: fitted LSR curve, γ(0)·P₀"]["rail_seat_load_N"] == \
        pytest.approx(np.exp(fit.A) / 100 * P0, rel=1e-6)
    phi = float(ds.wheel_rail_force.max()) / P0
    assert rows["simulation: dynamic wheel–rail force"]["factor"] == pytest.approx(phi)
    assert table["recommended_rail_seat_load_N"] == pytest.approx(max(peaks.max(), stat),
                                                                   rel=1e-6)
    assert "larger of the simulated peak" in table["rule"]


def test_comparator_routes_and_factors(table):
    rows = {r["route"]: r for r in table["routes"]}
    P0 = table["case"]["static_wheel_load_N"]
    st = rows["static loading method (FE) × Eisenmann"]
    assert st["rail_seat_load_N"] == pytest.approx(st["lsr"] * P0 * st["factor"])
    assert st["factor"] == pytest.approx(1 + 3 * 0.2 * (1 + 40 / 140))
    assert rows["classical: three adjacent sleepers × user-given"]["rail_seat_load_N"] == \
        pytest.approx(0.5 * P0 * 1.5)
    assert rows["static loading method (FE) × German (Schramm)"]["factor"] == \
        pytest.approx(1 + 1 / 3)  # 100 km/h, the lower branch: 100²/30000
    assert "ORE / Birmann" in " ".join(table["not_implemented"])


def test_model_route_is_refused_outside_its_domain():
    r = runner.invoke(app, ["design-load", "--fastening-stiffness", "60 MN/m",
                            "--n-measured", "2", "--json"])
    assert r.exit_code == 0, r.output
    rows = {x["route"]: x for x in json.loads(r.stdout)["routes"]}
    assert rows["prediction model"]["rail_seat_load_N"] is None
    assert "not used" in rows["prediction model"]["assumptions"]
    assert "60 MN/m (domain 20…50)" in rows["prediction model"]["assumptions"]
