"""A run's speed against the vehicle's maximum operating speed and the track's critical
speed: refused unless ``allow_overspeed`` (the commonest slip, a bare ``speed = 80`` in a
run file, is 80 m/s = 288 km/h for a metro car)."""

from __future__ import annotations

import numpy as np
import pytest
from typer.testing import CliRunner

from railseat.cli import app
from railseat.params import ParameterError, load_track, load_vehicle, validate
from railseat.simulation import RunConfig
from railseat.support import critical_speed, critical_speed_estimate

runner = CliRunner()


def test_a_bare_speed_in_a_run_file_above_the_cars_maximum_is_refused(tmp_path):
    run = tmp_path / "run.toml"
    run.write_text("speed = 80\nn_measured = 2\n")  # 80 m/s: 288 km/h
    r = runner.invoke(app, ["simulate", str(run), "-o", str(tmp_path / "r.nc")])
    assert r.exit_code == 2, r.output
    assert "speed = 288 km/h (80 m/s) is above the maximum operating speed of " \
           "'a-type-metro', 100 km/h (GB 50157-2013 §1.0.2" in r.stderr
    assert 'if 80 was meant in km/h, write speed = "80 km/h"' in r.stderr
    assert "allow_overspeed = true" in r.stderr
    assert "Traceback" not in r.output and not (tmp_path / "r.nc").exists()


def test_the_limit_is_the_vehicles_own_and_inclusive():
    vmax = load_vehicle("a-type-metro").max_operating_speed
    assert vmax == pytest.approx(100 / 3.6)  # GB 50157-2013 §1.0.2
    assert RunConfig(speed=vmax).speed == vmax  # at the maximum: accepted
    with pytest.raises(ParameterError, match="above the maximum operating speed"):
        validate(RunConfig, {"speed": vmax * 1.001}, "run")
    # no slip hint where the number could not have been meant in km/h
    with pytest.raises(ParameterError) as e:
        validate(RunConfig, {"speed": "120 km/h"}, "run")
    assert "meant in km/h" not in str(e.value)
    # the high-speed coach is allowed what the metro car is not
    assert RunConfig(vehicle="velaro-e-coach", speed="300 km/h").speed == \
        pytest.approx(300 / 3.6)
    # a lowered maximum (a vehicle override) is the one checked
    with pytest.raises(ParameterError, match="of 'a-type-metro', 60 km/h"):
        validate(RunConfig, {"vehicle_overrides": {"max_operating_speed": "60 km/h"}},
                 "run")


def test_overspeed_runs_when_allowed(tmp_path):
    """Allowed, the run goes on and its summary says it is above the car's maximum (GB
    50157: the A-type car's 100 km/h); at the maximum itself, no such word."""
    import json

    run = tmp_path / "run.toml"
    run.write_text('speed = "110 km/h"\nallow_overspeed = true\nn_measured = 2\n')
    r = runner.invoke(app, ["simulate", str(run), "-o", str(tmp_path / "r.nc"), "--json"])
    assert r.exit_code == 0, r.output
    warned = json.loads(r.stdout[r.stdout.index("{"):])["warnings"]
    assert warned == ["110 km/h is above the maximum operating speed of 'a-type-metro', "
                      "100 km/h (run with allow_overspeed = true): a speed the car is not "
                      "built for"]
    run.write_text('speed = "100 km/h"\nn_measured = 2\nirregularity = []\n')
    r = runner.invoke(app, ["simulate", str(run), "-o", str(tmp_path / "s.nc"), "--json"])
    assert r.exit_code == 0 and json.loads(r.stdout[r.stdout.index("{"):])["warnings"] == []


def test_design_load_refuses_overspeed_before_any_run(tmp_path):
    r = runner.invoke(app, ["design-load", "--speed", "120 km/h", "--runs",
                            str(tmp_path / "runs")])
    assert r.exit_code == 2, r.output
    assert "100 km/h" in r.stderr and "--allow-overspeed" in r.stderr
    assert not (tmp_path / "runs" / "manifest.json").exists()


def test_a_speed_at_the_tracks_critical_speed_is_refused(tmp_path):
    # floating slab on 1 MN/m isolators: critical speed ≈ 498 km/h (the smeared model)
    over = {"isolator": {"stiffness": "1 MN/m"}}
    vcr = critical_speed_estimate(load_track("metro-floating-slab", **over))
    assert 400 / 3.6 < vcr < 540 / 3.6
    run = tmp_path / "run.toml"
    run.write_text(f'vehicle = "moving-loads"\ntrack = "metro-floating-slab"\n'
                   f'speed = {vcr * 1.01}\nn_measured = 2\n'
                   '[track_overrides.isolator]\nstiffness = "1 MN/m"\n')
    r = runner.invoke(app, ["simulate", str(run), "-o", str(tmp_path / "r.nc")])
    assert r.exit_code == 2, r.output
    assert "at or above this track's critical speed" in r.stderr
    assert f"{vcr * 3.6:.4g} km/h" in r.stderr
    # below it, accepted (validation only: the run itself is not the point here)
    assert validate(RunConfig, {"vehicle": "moving-loads", "track": "metro-floating-slab",
                                "track_overrides": over, "speed": vcr * 0.99}, "run")
    assert validate(RunConfig, {"vehicle": "moving-loads", "track": "metro-floating-slab",
                                "track_overrides": over, "speed": vcr * 1.01,
                                "allow_overspeed": True}, "run")


@pytest.mark.parametrize("track", ["shijiazhuang-line1-monolithic", "zhai-ballasted-main-line",
                                   "metro-floating-slab", "bian2014-model-test"])
def test_the_grid_estimate_of_the_critical_speed_is_the_refined_one(track):
    t = load_track(track)
    est, ref = critical_speed_estimate(t), critical_speed(t).speed
    assert est >= ref * (1 - 1e-12)  # the grid minimum lies above the refined minimum
    assert est == pytest.approx(ref, rel=1e-4)


def test_the_critical_speed_estimate_on_a_rigid_base_is_the_closed_form():
    # rail on smeared pads, rigid base: v_cr = (4 k EI / m²)^¼ (Frýba 1999 §8), k = k_f/a
    t = load_track("shijiazhuang-line1-monolithic").rigid()
    k = t.fastening.stiffness / t.fastening.spacing
    EI, m = t.rail.bending_stiffness, t.rail.density * t.rail.area
    assert critical_speed_estimate(t) == pytest.approx((4 * k * EI / m**2) ** 0.25, rel=1e-4)
    assert np.isfinite(critical_speed_estimate(t))


def test_second_round_of_a_new_users_tries(tmp_path):
    # inputs a new user tried that were ignored or unflagged (exit 0)
    # moving loads have no contact: an irregularity, seed or wheel profile is unused
    for key, value in (("seed", 5), ("contact_profile", "worn"),
                       ("irregularity", [{"spectrum": "fra", "track_class": 1}])):
        with pytest.raises(ParameterError, match=f"{key}: the 'moving-loads' vehicle is "
                                                 "massless"):
            validate(RunConfig, {"vehicle": "moving-loads", key: value}, "run")
    # a stored history coarser than 10 samples per fastening spacing
    with pytest.raises(ParameterError, match="output_every = 50: 1.1 stored samples per "
                                             "fastening spacing"):
        validate(RunConfig, {"output_every": 50}, "run")
    assert RunConfig(output_every=5).output_every == 5  # 10.9 samples a spacing
    # a bare speed in a sweep range (the command line: m/s or km/h?)
    r = runner.invoke(app, ["sweep", "--factor", "speed=60..80", "--points", "2", "-o",
                            str(tmp_path / "sw")])
    assert r.exit_code == 2 and "give the speed with its unit — '60 km/h'" in r.stderr, \
        r.output
    # the simulated-wheel-load route of rsl: a one-line message, not pydantic's four
    r = runner.invoke(app, ["rsl", "liu2021", "--speed", "150 km/h", "-o",
                            str(tmp_path / "r.nc")])
    assert r.exit_code == 2 and "above the maximum operating speed" in r.stderr
    assert "pydantic" not in r.stderr and len(r.stderr.strip().splitlines()) == 1
    # and the static route refuses it alike
    r = runner.invoke(app, ["rsl", "liu2021", "--static-wheel-loads", "--speed", "150 km/h",
                            "-o", str(tmp_path / "r.nc")])
    assert r.exit_code == 2 and "above the maximum operating speed" in r.stderr, r.output
    # a value computed from units gets no 'bare number' hint
    with pytest.raises(ParameterError) as e:
        validate(RunConfig, {"speed": 120 / 3.6}, "run")
    assert "meant in km/h" not in str(e.value)
    # design-load's output inside its runs folder (one a first run left)
    (tmp_path / "dl").mkdir()
    r = runner.invoke(app, ["design-load", "--runs", str(tmp_path / "dl"), "-o",
                            str(tmp_path / "dl" / "manifest.json")])
    assert r.exit_code == 2 and "is inside --runs" in r.stderr, r.output


def test_mm_and_kn_slips_of_a_new_user_are_refused():
    # a damping of 50 meant in kN·s/m: not 50 N·s/m (0, none at all, stays allowed)
    with pytest.raises(ParameterError, match="did you mean 50 kN\\*s/m"):
        validate(RunConfig, {"track_overrides": {"fastening": {"damping": 50}}}, "run")
    assert RunConfig(track_overrides={"fastening": {"damping": 0}}).track_set() \
        .fastening.damping == 0
    # moving loads in kN written bare (70 N), offsets in mm written as m (2.5 km)
    ml = {"vehicle": "moving-loads", "irregularity": []}
    with pytest.raises(ParameterError, match="did you mean 70 kN"):
        validate(RunConfig, {**ml, "moving_loads": [70, 70],
                             "moving_load_offsets": [0.0, -2.5]}, "run")
    with pytest.raises(ParameterError, match="-2500 m behind the first load is more than"):
        validate(RunConfig, {**ml, "moving_loads": [70e3, 70e3],
                             "moving_load_offsets": [0.0, -2500]}, "run")
    # a wavelength band in mm written as m, far beyond the spectrum's band; units taken
    with pytest.raises(ParameterError, match="band 100–1000 m reaches more than 10× beyond "
                                             "the 'sato' spectrum's published band 0.1–1 m"):
        validate(RunConfig, {"irregularity": [{"spectrum": "sato", "A": 4.15e-8,
                                               "wavelength_min": 100,
                                               "wavelength_max": 1000}]}, "run")
    cfg = validate(RunConfig, {"irregularity": [{"spectrum": "sato", "A": 4.15e-8,
                                                 "wavelength_min": "40 mm",
                                                 "wavelength_max": "1 m"}]}, "run")
    assert cfg.irregularity[0].band() == pytest.approx((0.04, 1.0))


def test_a_speed_above_the_floating_slabs_lower_critical_estimate_is_warned(tmp_path):
    # the soft slab: refused at its upper bound 498 km/h; warned above 197 km/h, the lower
    # estimate with the slab's bending neglected (the jointed slab lies between)
    run = tmp_path / "run.toml"
    base = ('vehicle = "moving-loads"\ntrack = "metro-floating-slab"\nn_measured = 2\n'
            'irregularity = []\n')
    over = '[track_overrides.isolator]\nstiffness = "1 MN/m"\n'
    run.write_text(base + 'speed = "200 km/h"\n' + over)
    r = runner.invoke(app, ["simulate", str(run), "-o", str(tmp_path / "a.nc")])
    assert r.exit_code == 0, r.output
    assert "above the lower estimate of this track's critical speed, 197 km/h" in r.stderr
    run.write_text(base + 'speed = "150 km/h"\n' + over)
    r = runner.invoke(app, ["simulate", str(run), "-o", str(tmp_path / "b.nc")])
    assert r.exit_code == 0 and "critical speed" not in r.stderr


def test_the_lower_critical_estimate_is_the_one_critical_speed_reports():
    # the floating slab's lower estimate (slab bending neglected) from the grid alone,
    # against the Brent-refined value that critical_speed() states in its note
    import re

    from railseat.support import critical_speed_lower_estimate

    for over in ({}, {"isolator": {"stiffness": "1 MN/m"}}):
        t = load_track("metro-floating-slab", **over)
        note = critical_speed(t).note
        low = float(re.search(r"with the slab's bending neglected ([\d.]+) m/s", note).group(1))
        assert critical_speed_lower_estimate(t) == pytest.approx(low, rel=1e-3)
        assert critical_speed_lower_estimate(t) < critical_speed_estimate(t)
    t = load_track("shijiazhuang-line1-monolithic")  # no slab: the critical speed itself
    assert critical_speed_lower_estimate(t) == critical_speed_estimate(t)
