"""Coupled vehicle–track simulation: limits, convergence, kernel vs reference, results."""

import json
import re

import numpy as np
import pytest
import xarray as xr

from railseat.irregularity import IrregularityComponent
from railseat.lsr.extract import extract_lsr
from railseat.lsr.static import static_reactions
from railseat.simulation import (
    RunConfig,
    load_run,
    prepare_run,
    result_summary,
    simulate,
    write_netcdf,
)
from railseat.solver import SimulationDiverged, integrate_reference


def _static_forces(ds, track_model_like_run):
    """Static loading method at every stored time: reactions of the stored fastenings."""
    run = track_model_like_run
    model = run.model
    centre = model.fastening_x[model.n_bays // 2]
    out = []
    for xw in ds.wheel_position.values:
        R = static_reactions(model, xw - centre, run.p0)
        out.append(R[ds.fastening.values])
    return np.array(out)


@pytest.fixture(scope="module")
def quasi_static():
    # 1 km/h, smooth track, every fastening stored; dt = 1 ms is ample at this speed
    cfg = RunConfig(speed="1 km/h", irregularity=(), dt=1e-3, n_measured=2, margin=4.0,
                    measure_all=True, output_every=50, ramp_length=0.0)
    return cfg, simulate(cfg), prepare_run(cfg)


def test_quasi_static_equals_static_method(quasi_static):
    cfg, ds, run = quasi_static
    F = ds.fastening_force.values
    Fs = _static_forces(ds, run)
    P = run.p0[0]
    # every fastening force within 0.5 % of the static wheel load of the static answer
    assert np.max(np.abs(F - Fs)) < 5e-3 * P
    zone = ds.in_zone.values
    peak = F[:, zone].max()
    assert peak == pytest.approx(Fs[:, zone].max(), rel=5e-3)


def test_quasi_static_sum_equals_wheel_loads(quasi_static):
    cfg, ds, run = quasi_static
    total = ds.fastening_force.sum("fastening").values
    assert np.allclose(total, run.p0.sum(), rtol=5e-3)
    # and the wheel–rail forces stay at the static wheel loads
    assert np.allclose(ds.wheel_rail_force.values, run.p0, rtol=5e-3)


def test_moving_load_slow_equals_static():
    cfg = RunConfig(vehicle="moving-loads", moving_loads=(50e3, 50e3),
                    moving_load_offsets=(0.0, -2.5), speed="2 km/h", irregularity=(),
                    dt=1e-3, n_measured=3, output_every=10)
    ds = simulate(cfg)
    run = prepare_run(cfg)
    Fs = _static_forces(ds, run)
    assert np.max(np.abs(ds.fastening_force.values - Fs)) < 5e-3 * 50e3


def test_time_step_halving_at_80_kmh_with_irregularities():
    base = RunConfig(n_measured=6)
    coarse = simulate(base)
    fine = simulate(base.model_copy(update={"dt": base.time_step / 2}))
    pc = coarse.fastening_force.max("time").values
    pf = fine.fastening_force.max("time").values
    assert np.max(np.abs(pc - pf) / pf) < 0.01
    assert abs(coarse.fastening_force.max() - fine.fastening_force.max()) \
        < 0.01 * fine.fastening_force.max()


def _zone_peaks_and_fit(cfg):
    ds = simulate(cfg)
    F = ds.fastening_force.where(ds.in_zone, drop=True)
    return F.max("time").values, extract_lsr(ds, method="bogie-half").fit


def test_rail_mesh_convergence_of_the_dynamic_response():
    # the moving wheel loads the rail between nodes and excites it up to the pinned-pinned
    # frequency: the default mesh (a/4) against a refined one (a/16), with irregularities
    base = RunConfig(n_measured=4, seed=3)
    peak4, fit4 = _zone_peaks_and_fit(base.replace(elements_per_bay=4))
    peak16, fit16 = _zone_peaks_and_fit(base.replace(elements_per_bay=16))
    # each fastening's peak (which carries the short-wave contact dynamics) within 1 %, the
    # LSR coefficients to 1e-3 (measured: 0.63 % and < 3e-5)
    assert np.allclose(peak4, peak16, rtol=0.01)
    assert abs(fit4.A - fit16.A) < 1e-3 and abs(fit4.B - fit16.B) < 1e-3


@pytest.mark.slow  # a/32: 1–2 s a run alone, ≈ 6–9 s on busy cores
@pytest.mark.parametrize("A", [4.15e-8, 1e-7, 5e-7, 2e-6])
def test_rail_mesh_convergence_over_the_sato_roughness_range(A):
    """The default rail mesh against a/32 (whose peaks a/16 reproduces to 0.5 %) over the
    short-wave roughness a Sato component may have (Zhai's published 4.15e-8 … 5e-7,
    REFERENCES.md §4.5, and up to 4× its top): each fastening's peak within 1 %, the LSR
    coefficients to 1e-3. Rougher rail excites more of the high frequencies a coarse mesh
    misses: a/4 is converged only near the default roughness (it was 1.27 % off at 5e-7
    here, up to 2.33 % at 2e-6 over seeds 0–3), so the default mesh is a/8 above
    COARSE_MESH_MAX_SATO_A (railseat.simulation; the study behind it is stated there)."""
    from railseat.simulation import COARSE_MESH_MAX_SATO_A

    irr = (IrregularityComponent(spectrum="fra", track_class=6),
           IrregularityComponent(spectrum="sato", A=A, wavelength_min=0.1, wavelength_max=1.0))
    base = RunConfig(n_measured=8, seed=3, irregularity=irr)
    assert base.rail_elements_per_bay == (4 if A <= COARSE_MESH_MAX_SATO_A else 8)
    peak, fit = _zone_peaks_and_fit(base)
    peak32, fit32 = _zone_peaks_and_fit(base.replace(elements_per_bay=32))
    assert abs(fit.A - fit32.A) < 1e-3 and abs(fit.B - fit32.B) < 1e-3
    assert np.max(np.abs(peak / peak32 - 1)) < 0.01


def test_the_default_rail_mesh_follows_the_roughness():
    """a/4 at the default roughness and on a smooth rail, a/8 above COARSE_MESH_MAX_SATO_A
    (Sato components summed), a given elements_per_bay as given; the model built with it."""
    from railseat.simulation import COARSE_MESH_MAX_SATO_A

    def sato(A):
        return IrregularityComponent(spectrum="sato", A=A, wavelength_min=0.1,
                                     wavelength_max=1.0)

    assert RunConfig().rail_elements_per_bay == 4
    assert RunConfig(irregularity=()).rail_elements_per_bay == 4
    just = COARSE_MESH_MAX_SATO_A
    assert RunConfig(irregularity=(sato(just),)).rail_elements_per_bay == 4
    assert RunConfig(irregularity=(sato(just / 2), sato(just))).rail_elements_per_bay == 8
    rough = RunConfig(irregularity=(sato(3e-7),), n_measured=1)
    assert rough.rail_elements_per_bay == 8
    assert prepare_run(rough).model.elements_per_bay == 8
    assert rough.replace(elements_per_bay=16).track_model.rail_elements_per_bay == 16


@pytest.mark.parametrize("components, message", [
    ('{spectrum = "sato", A = 5e-6}', "Sato A × scale = 5e-06 m²·(rad/m)² is beyond 2e-06"),
    ('{spectrum = "sato", A = 4e-8, scale = 100}', "Sato A × scale = 4e-06"),
    ('{spectrum = "sato", A = 1.5e-6}, {spectrum = "sato", A = 1.5e-6}',
     "the Sato components' A × scale add up to 3e-06"),
])
def test_a_sato_roughness_beyond_the_verified_mesh_is_refused(tmp_path, components, message):
    """A Sato roughness (A × scale, summed over the components) beyond 2e-6, where the rail
    mesh is not verified, is refused through the command with its value, unit and why."""
    from typer.testing import CliRunner

    from railseat.cli import app

    run = tmp_path / "run.toml"
    run.write_text(f"irregularity = [{components}]\n", encoding="utf-8")
    r = CliRunner().invoke(app, ["simulate", str(run), "-o", str(tmp_path / "x.nc")])
    assert r.exit_code == 2 and message in r.output, r.output
    assert "rail mesh is not verified" in r.output and not (tmp_path / "x.nc").exists()


def test_the_mesh_rule_reads_the_roughness_a_component_puts_on_the_rail():
    """A scaled Sato component is the roughness A × scale (its PSD × scale): 4e-8 × 10
    takes the fine mesh as 4e-7 does; the mesh used is in the result's attributes."""
    from railseat.simulation import simulate_arrays

    def run(**sato):
        return RunConfig(n_measured=1, irregularity=(IrregularityComponent(
            spectrum="sato", wavelength_min=0.1, wavelength_max=1.0, **sato),))

    assert run(A=4e-8, scale=10).rail_elements_per_bay == run(A=4e-7).rail_elements_per_bay \
        == 8
    assert run(A=4e-8).rail_elements_per_bay == 4
    assert simulate_arrays(run(A=4e-8, scale=10)).attrs["rail_elements_per_bay"] == 8


def test_kernel_agrees_with_reference_integration(kernel_mode):
    # the compiled kernel (and the JIT one) and a plain numpy/scipy implementation of the
    # same scheme (monolithic fsolve per step) agree to 1e-7 of the static wheel load; on
    # the whole length run over (the moving window is tested against it in
    # test_moving_window.py)
    from railseat import kernel

    cfg = RunConfig(n_measured=2, margin=4.0, measure_all=True, ramp_length=0.5,
                    moving_window=False,
                    irregularity=(IrregularityComponent(spectrum="sato", A=5e-7),))
    run = prepare_run(cfg)
    n = 240
    out = {"F": np.zeros((n, run.stored.size)), "P": np.zeros((n, 4)),
           "wr": np.zeros((n, run.stored.size)), "zv": np.zeros((n, 10)),
           "eta": np.zeros((n, 4))}
    run.system.run(n, 1, out, 0)
    assert kernel.entry_points().kind == kernel_mode
    u0, v0, a0, uv0, vv0, av0, p0, _, _ = run.state0
    t, F, P = integrate_reference(run.model, run.vehicle, dt=cfg.time_step, speed=cfg.speed,
                                  x_wheel0=run.x_wheel0, n_steps=n, alpha=cfg.alpha,
                                  state0=(u0, v0, a0, uv0, vv0, av0, p0),
                                  profile=run.profile, ramp=cfg.ramp_length)
    scale = run.p0.max()
    assert np.max(np.abs(out["P"] - P)) < 1e-7 * scale
    assert np.max(np.abs(out["F"] - F[:, run.stored])) < 1e-7 * scale
    assert np.ptp(P) > 1e-3 * scale  # the irregularity really excited the contact


def test_loss_of_contact_over_a_deep_dip(tmp_path):
    # a 3 mm deep, 0.4 m long dip with 5 cm cosine flanks: the wheel cannot follow it
    # (free fall over the dip's 18 ms at 80 km/h is ~1.6 mm) and leaves the rail
    x = np.arange(0, 80, 0.01)
    ramp = np.clip(np.minimum(x - 40.0, 40.4 - x) / 0.05, 0, 1)
    z = 3e-3 * 0.5 * (1 - np.cos(np.pi * ramp))
    p = tmp_path / "dip.csv"
    np.savetxt(p, np.column_stack([x, z]), delimiter=",", header="x,z", comments="")
    cfg = RunConfig(irregularity=(IrregularityComponent(spectrum="csv", file=str(p),
                                                        sign="dip"),),
                    n_measured=4)
    ds = simulate(cfg)
    P = ds.wheel_rail_force.values
    lost = (P == 0).sum(axis=0)
    assert np.all(lost > 0)  # every wheel flew over the dip for a while
    assert np.all(np.isfinite(P)) and np.all(P >= 0)
    assert P.max() > 1.3 * ds.static_wheel_load.max()  # and landed with an impact
    # the loss of contact is recorded in the result and warned about in its summary
    assert ds.attrs["lost_contact_wheel_steps"] == lost.sum()  # every step is stored
    assert 39.9 < ds.attrs["lost_contact_first_x_m"] < 40.4
    summary = result_summary(ds)
    assert "loss of wheel–rail contact" in summary["warnings"][0]


@pytest.mark.parametrize("depth", [0.2])
def test_a_wheel_in_a_hole_stops_the_run(tmp_path, depth):
    # a hole 0.5 m long: the wheel drops in and hits the far edge with a force far beyond
    # what Hertz contact on a linear track models (> 10 × the static wheel load)
    x = np.arange(0, 80, 0.01)
    z = np.where((x > 40.0) & (x < 40.5), depth, 0.0)
    p = tmp_path / "hole.csv"
    np.savetxt(p, np.column_stack([x, z]), delimiter=",", header="x,z", comments="")
    cfg = RunConfig(irregularity=(IrregularityComponent(spectrum="csv", file=str(p),
                                                        sign="dip"),), n_measured=2)
    with pytest.raises(SimulationDiverged, match="runaway"):
        simulate(cfg)


def test_contact_newton_failure_is_named():
    # one Newton iteration a step cannot converge the contact forces: the run must say so
    # (step, time, wheel) instead of going on with unconverged forces
    from railseat.simulation import prepare_run
    from railseat.solver import ContactNotConverged

    cfg = RunConfig(n_measured=1, chunk_steps=50)
    run = prepare_run(cfg)
    run.system.scheme = run.system.scheme._replace(newton_max_iter=1)
    out = {"F": np.zeros((50, run.stored.size)), "P": np.zeros((50, 4)),
           "wr": np.zeros((50, run.stored.size)), "zv": np.zeros((50, 10)),
           "eta": np.zeros((50, 4))}
    run.system.run(50, 1, out, 0)
    assert run.system.stats[1] > 0
    from railseat.simulation import _check_contact_newton

    with pytest.raises(ContactNotConverged, match=r"did not converge in 1 Newton iterations "
                                                  r"at step \d+ \(t = .* s\), wheel \d"):
        _check_contact_newton(run.system, run.x_wheel0, cfg)


def test_runaway_gives_clear_error(tmp_path):
    # a 0.3 m deep, 0.5 m long hole: the wheel drops in and hits the far edge
    x = np.arange(0, 80, 0.01)
    z = np.where((x > 40.0) & (x < 40.5), 0.3, 0.0)
    p = tmp_path / "hole.csv"
    np.savetxt(p, np.column_stack([x, z]), delimiter=",", header="x,z", comments="")
    cfg = RunConfig(irregularity=(IrregularityComponent(spectrum="csv", file=str(p),
                                                        sign="dip"),),
                    n_measured=2, chunk_steps=200)
    with pytest.raises(SimulationDiverged, match=r"dt = 0\.000495 s.*highest natural frequency"):
        simulate(cfg)
    # the step and time of the event, not of the check: the front wheel at the hole's far
    # edge (40.5 m), whatever the chunk after which the runaway is seen
    messages = []
    for chunk in (200, 2000):
        with pytest.raises(SimulationDiverged) as e:
            simulate(cfg.replace(chunk_steps=chunk))
        messages.append(str(e.value))
        x = float(re.search(r"front wheel at x = ([\d.]+) m", str(e.value)).group(1))
        assert 40.4 < x < 41.0, str(e.value)
        step, t = re.search(r"at step (\d+) \(t = ([\d.]+) s", str(e.value)).groups()
        assert float(t) == pytest.approx(int(step) * cfg.time_step, rel=1e-3)
    assert messages[0] == messages[1]


def test_result_dataset_and_netcdf_roundtrip(tmp_path):
    cfg = RunConfig(n_measured=3, seed=11)
    ds = simulate(cfg)
    for v in ("fastening_force", "wheel_rail_force", "wheel_position", "rail_displacement",
              "vehicle_dof", "irregularity"):
        assert v in ds
    assert ds.fastening_force.attrs["units"] == "N"
    assert json.loads(ds.attrs["config"])["seed"] == 11
    assert ds.attrs["railseat_version"]
    path = write_netcdf(ds, tmp_path / "run.nc")
    back = xr.open_dataset(path, engine="h5netcdf")
    assert np.array_equal(back.fastening_force.values, ds.fastening_force.values)
    assert RunConfig.model_validate_json(back.attrs["config"]) == cfg
    back.close()
    assert not list(tmp_path.glob(".*tmp"))


def test_run_file_defaults_and_errors(tmp_path):
    p = tmp_path / "run.toml"
    p.write_text('speed = "88 km/h"\n[[irregularity]]\nspectrum = "fra"\ntrack_class = 5\n',
                 encoding="utf-8")
    cfg = load_run(p)
    assert cfg.speed == pytest.approx(88 / 3.6)
    assert cfg.irregularity[0].track_class == 5
    assert cfg.vehicle == "a-type-1car" and cfg.dt is None
    assert cfg.time_step == pytest.approx(0.011 / (88 / 3.6))
    p.write_text("sped = 80\n", encoding="utf-8")
    with pytest.raises(ValueError, match="sped: unknown key"):
        load_run(p)
    p.write_text('speed = "80 MPa"\n', encoding="utf-8")
    with pytest.raises(ValueError, match="is a pressure"):
        load_run(p)


def test_irregularity_under_the_wheels_is_the_profile_ramped_in():
    # η under each wheel = profile(x_wheel) × ½(1 − cos(π s/L_ramp)) over the first L_ramp of
    # travel s, then the profile itself (the ramp keeps the start in static equilibrium)
    from railseat.simulation import run_profile

    cfg = RunConfig(n_measured=1, seed=4, ramp_length=5.0)
    ds = simulate(cfg)
    prof = run_profile(cfg.irregularity, 100.0, cfg.seed)
    t = ds.time.values
    s = cfg.speed * t
    ramp = np.where(s < 5.0, 0.5 * (1 - np.cos(np.pi * s / 5.0)), 1.0)
    for j in range(ds.sizes["wheel"]):
        expected = prof(ds.wheel_position.values[:, j]) * ramp
        assert np.allclose(ds.irregularity.values[:, j], expected, atol=1e-12)
    assert np.abs(ds.irregularity.values[s > 5.0]).max() > 1e-4  # a real profile


def test_axle_load_is_a_first_class_run_input(tmp_path):
    # a mass or its weight; the static wheel load is half the axle's weight
    from railseat.simulation import prepare_run

    for given, kg in (("16 t", 16e3), ("157 kN", 157e3 / 9.81)):
        run = prepare_run(RunConfig(axle_load=given, n_measured=1, irregularity=()))
        assert run.p0 == pytest.approx(np.full(4, kg * 9.81 / 2), rel=1e-9)
    p = tmp_path / "run.toml"
    p.write_text('axle_load = "16 t"\nmass_factor = 1.1\n', encoding="utf-8")
    with pytest.raises(ValueError, match="axle_load or mass_factor, not both"):
        load_run(p)
    p.write_text('axle_load = "16"\n', encoding="utf-8")
    with pytest.raises(ValueError, match="did you mean 16 t"):
        load_run(p)


def test_run_parts_partition_the_run_file_and_round_trip():
    """Scenario, track model, solver options and outputs: every run-file key in exactly
    one part; a run rebuilt from its parts is the same run (and runs the same)."""
    from railseat.simulation import RUN_PARTS

    keys = [k for part in RUN_PARTS.values() for k in part]
    assert sorted(keys) == sorted(RunConfig.model_fields) and len(keys) == len(set(keys))
    cfg = RunConfig(track="zhai-ballasted-main-line", speed="100 km/h", n_measured=3,
                    irregularity=(), dt=4e-4)
    again = RunConfig.from_parts(cfg.scenario, cfg.track_model, cfg.solver, cfg.outputs)
    assert again == cfg
    assert cfg.solver.time_step == 4e-4 and cfg.scenario.speed == pytest.approx(100 / 3.6)
    # a part alone changes only its keys
    faster = RunConfig.from_parts(cfg.scenario, cfg.track_model,
                                  cfg.solver.__class__(dt=2e-4, alpha=cfg.alpha,
                                                       chunk_steps=cfg.chunk_steps,
                                                       time_step=2e-4), cfg.outputs)
    assert faster.dt == 2e-4 and faster.track == cfg.track and faster.n_measured == 3


@pytest.mark.parametrize("track", ["shijiazhuang-line1-monolithic", "zhai-ballasted-main-line",
                                   "metro-floating-slab"])
def test_influence_windows_from_periodicity_equal_exact_solves(track):
    """The set-up solves one period of S⁻¹ columns and translates them along the periodic
    track (exact solves near the ends): the same windows as one solve per rail DOF, for
    every track type (a floating slab's period is its segment)."""
    from railseat import solver as S
    from railseat.simulation import prepare_run

    pr = prepare_run(RunConfig(track=track, vehicle="a-type-6car", irregularity=()))
    sysm = pr.system
    lay = sysm.layouts
    env = (*S.envelope_arrays(sysm.ab), *lay.blocks)
    n, rail = sysm.ab.shape[1], lay.perm_inv[:lay.n_rail]
    every, per = {}, {}
    exact, row0, W0 = S._influence_windows(env, rail, n, period=None, stats=every)
    q = 2 * pr.model.elements_per_bay * pr.model.period_bays
    table, row, W1 = S._influence_windows(env, rail, n, period=q, stats=per)
    assert W0 == W1 and np.array_equal(row0, np.arange(rail.size))
    exact, periodic = exact[row0], table[row]
    assert table.shape[0] < rail.size / 2  # translates share their row
    np.testing.assert_allclose(periodic, exact, rtol=0, atol=1e-12 * np.abs(exact).max())
    # and the shortcut was taken: far fewer solves than one per rail DOF
    assert every == {"solved_columns": rail.size, "translated": False}
    assert per["translated"] and per["solved_columns"] < rail.size / 2


@pytest.mark.parametrize("track, vehicle", [("shijiazhuang-line1-monolithic", "a-type-1car"),
                                            ("metro-floating-slab", "a-type-6car")])
def test_a_moving_window_solves_only_the_columns_its_wheels_read(track, vehicle):
    """In a moving window the wheels stay ``extent`` from the model's ends, so the influence
    columns there are not solved: those the wheels can reach equal one exact solve per rail
    DOF; of the others, those near the ends are NaN (a wheel that read one would make the
    run diverge, never give a wrong answer), the rest translates like every interior one —
    and every element a wheel is on, step by step through a whole run, has its DOFs among
    those reached."""
    from railseat import solver as S
    from railseat.simulation import prepare_run

    cfg = RunConfig(track=track, vehicle=vehicle, irregularity=())
    pr = prepare_run(cfg)
    sysm = pr.system
    assert sysm.window is not None
    lay = sysm.layouts
    env = (*S.envelope_arrays(sysm.ab), *lay.blocks)
    n, rail = sysm.ab.shape[1], lay.perm_inv[:lay.n_rail]
    exact, row0, W0 = S._influence_windows(env, rail, n, period=None)
    assert W0 == lay.W
    needed = S._reachable_rail_dofs(pr.model, sysm.x_wheel0, sysm.window)
    assert 0.2 * rail.size < needed.sum() < 0.8 * rail.size
    got, ref = lay.Xw[lay.Xrow], exact[row0]
    np.testing.assert_allclose(got[needed], ref[needed], rtol=0, atol=1e-12 * np.abs(ref).max())
    unread = np.isnan(got).all(axis=1)
    assert not np.isnan(got[~unread]).any() and not unread[needed].any()
    assert unread.sum() > 0.1 * rail.size  # the ends' columns, not solved
    rest = ~needed & ~unread
    np.testing.assert_allclose(got[rest], ref[rest], rtol=0, atol=1e-12 * np.abs(ref).max())
    # the wheels' elements through the run, one step at a time (the window's left end read
    # after each step)
    nw, m = sysm.x_wheel0.size, pr.stored.size
    out = {"F": np.zeros((1, m)), "P": np.zeros((1, nw)), "wr": np.zeros((1, m)),
           "zv": np.zeros((1, sysm.u_v.size)), "eta": np.zeros((1, nw))}
    lo, hi = np.inf, -np.inf
    for step in range(1, pr.n_steps + 1):
        sysm.run(1, 1, out, 0)
        x = sysm.x_wheel0 + sysm.speed * step * sysm.dt - sysm.window_offset
        lo, hi = min(lo, x.min()), max(hi, x.max())
    assert sysm.window_shifts > 2
    e = np.floor((np.array([lo, hi]) - sysm.track.rail_x0) / sysm.track.L).astype(int)
    assert needed[2 * e[0]] and needed[2 * e[1] + 3]


def test_a_wheel_reading_an_unsolved_column_makes_the_run_diverge(monkeypatch):
    """The columns a moving window does not solve share a row of NaN: were a wheel ever to
    read one (every wheel pointed at it here), its contact forces are NaN from that step on
    and the run stops with SimulationDiverged — it does not go on, or end, with wrong
    forces."""
    from railseat import solver as S
    from railseat.simulation import prepare_run, simulate_arrays

    real = S._influence_windows

    def unsolved(*args, **kw):
        Xw, row, W = real(*args, **kw)
        return S._unread_row(Xw, row, np.ones(row.size, bool)), row, W

    monkeypatch.setattr(S, "_influence_windows", unsolved)
    from railseat import simulation

    # a model of its own: not the one (and its layouts) an earlier test prepared
    monkeypatch.setattr(simulation, "_TRACK_MODELS", {})
    cfg = RunConfig(n_measured=2, irregularity=())
    pr = prepare_run(cfg)
    m, nw = pr.stored.size, pr.offsets.size
    out = {"F": np.zeros((1, m)), "P": np.zeros((1, nw)), "wr": np.zeros((1, m)),
           "zv": np.zeros((1, pr.system.u_v.size)), "eta": np.zeros((1, nw))}
    pr.system.run(1, 1, out, 0)
    assert np.isnan(out["P"]).all()
    with pytest.raises(S.SimulationDiverged):
        simulate_arrays(cfg)


def test_runs_that_share_a_seed_share_their_drawn_profile():
    """run_profile draws a spectral profile once per (spectra, period, grid, seed) in a
    process (a study's runs share their seed): the profile is the one generate_profile
    draws, shared read-only, with each run's own record; another seed draws anew."""
    import numpy as np

    from railseat.irregularity import generate_profile, sample_period
    from railseat.simulation import DEFAULT_IRREGULARITY, run_profile

    a = run_profile(DEFAULT_IRREGULARITY, 60.0, seed=3)
    b = run_profile(DEFAULT_IRREGULARITY, 30.0, seed=3)  # a shorter model, same period
    period = sample_period(DEFAULT_IRREGULARITY, 60.0)
    assert period == sample_period(DEFAULT_IRREGULARITY, 30.0)
    fresh = generate_profile(list(DEFAULT_IRREGULARITY), period, dx=a.dx,
                             seed=np.random.SeedSequence(3))
    np.testing.assert_array_equal(a.z, fresh.z)
    assert b.z is a.z and not a.z.flags.writeable
    assert a.info is not b.info and a.info["model_rms_m"] != b.info["model_rms_m"]
    assert a.info["root_entropy"] == fresh.info["root_entropy"] == "3"
    other = run_profile(DEFAULT_IRREGULARITY, 60.0, seed=4)
    assert other.z is not a.z and not np.array_equal(other.z, a.z)


def _band_of(S, run):
    """The effective matrix's upper band storage, in the kernel's order."""
    m, s, lay = run.model, run.system.scheme, run.system.layouts
    u = max(S._half_bandwidth(A, lay.perm_inv) for A in (m.K, m.C, m.M))
    Kab, Cab, Mab = (S.symmetric_band(A, u, lay.perm) for A in (m.K, m.C, m.M))
    return Mab + (1 + s.alpha) * (s.gamma * s.dt * Cab + s.beta * s.dt ** 2 * Kab)


def _effective_matrix(run):
    """S = M + (1+α)(γΔt C + βΔt² K) of a prepared run, dense, in the kernel's order."""
    m, s, perm = run.model, run.system.scheme, run.system.layouts.perm
    S = np.zeros(m.K.shape)
    for A, w in ((m.M, 1.0), (m.C, (1 + s.alpha) * s.gamma * s.dt),
                 (m.K, (1 + s.alpha) * s.beta * s.dt ** 2)):
        c = A.tocoo()
        np.add.at(S, (c.row, c.col), w * c.data)
    return S[np.ix_(perm, perm)]


@pytest.mark.parametrize("track", ["shijiazhuang-line1-monolithic", "zhai-ballasted-main-line",
                                   "metro-floating-slab"])
def test_block_factor_solves_the_effective_matrix(track, rng):
    """The kernel's block-tridiagonal factor (P, D⁻¹, Q) of S, applied by its recurrences
    (z_i = b_i − P_i z_{i−1}, x_i = D_i⁻¹ z_i − Q_i x_{i+1}) in the layout the kernel reads
    (row 12 row[i] + k: column k of block i, blocks equal to the bit sharing their rows),
    solves S x = b as a dense solve does, to 1e-12; the shared rows are far fewer than the
    blocks on a periodic track."""
    from railseat.solver import BLOCK, block_tridiagonal_factor

    run = prepare_run(RunConfig(track=track, irregularity=()))
    S = _effective_matrix(run)
    n = S.shape[0]
    P, D, Q, row = run.system.layouts.blocks
    blocks = -(-n // BLOCK)
    assert row.size == blocks  # used here (half bandwidth ≤ 12)
    assert P.shape[0] == BLOCK * (row.max() + 1) < BLOCK * blocks / 1.8
    b = np.zeros(BLOCK * blocks)
    b[:n] = rng.standard_normal(n)
    x = np.zeros_like(b)

    def blk(X, i):  # block i of a factor array, rows and columns as in S
        return X[BLOCK * row[i]: BLOCK * (row[i] + 1)].T

    z = np.zeros(BLOCK)
    for i in range(blocks):
        z = b[BLOCK * i: BLOCK * (i + 1)] - blk(P, i) @ z
        x[BLOCK * i: BLOCK * (i + 1)] = z
    y = np.zeros(BLOCK)
    for i in range(blocks - 1, -1, -1):
        y = blk(D, i) @ x[BLOCK * i: BLOCK * (i + 1)] - blk(Q, i) @ y
        x[BLOCK * i: BLOCK * (i + 1)] = y
    exact = np.linalg.solve(S, b[:n])
    assert np.abs(x[:n] - exact).max() < 1e-12 * np.abs(exact).max()
    assert np.all(x[n:] == 0)  # the padding stays zero
    # a matrix that is not positive definite is refused by name, not factorised
    from railseat.kernel import NotPositiveDefinite

    bad = np.zeros((3, 30))
    bad[-1] = 1.0
    bad[-1, 17] = -1.0
    with pytest.raises(NotPositiveDefinite, match="block 1"):
        block_tridiagonal_factor(bad)
    # a band wider than a block is not cut into blocks: the envelope solve takes it
    wide = np.zeros((BLOCK + 2, 30))
    wide[-1] = 1.0
    assert all(a.shape[0] == 0 for a in block_tridiagonal_factor(wide))
    # and the rows are shared only by blocks equal to the bit: from the unshared factor
    import railseat.solver as S

    band = _band_of(S, run)
    full = S.block_tridiagonal_factor(band, share=False)
    shared = S.block_tridiagonal_factor(band)
    assert np.array_equal(full[3], np.arange(blocks))
    for Xs, Xf in zip(shared[:3], full[:3], strict=True):
        for i in range(blocks):
            assert np.array_equal(Xs[BLOCK * shared[3][i]: BLOCK * (shared[3][i] + 1)],
                                  Xf[BLOCK * i: BLOCK * (i + 1)])


@pytest.mark.parametrize("cfg", [
    RunConfig(vehicle="a-type-6car"),
    RunConfig(track="metro-floating-slab", vehicle="b-type-metro"),
], ids=["6-car-train", "floating-slab"])
def test_block_and_envelope_solves_give_the_same_run(cfg):
    """The kernel's two solves of S a = r (by blocks of 12, where the bandwidth allows, and
    by the envelope factor): the same contact forces, rail seat loads and vehicle motion,
    to 1e-10 of the wheel load, over 400 steps with irregularities."""

    run = prepare_run(cfg)
    a = run.system
    b = a.using_envelope_solve()
    assert a.track.brow.size > 0 and b.track.brow.size == 0 and b.track.cval.size > 0
    n = 400
    outs = []
    for s in (a, b):
        s.set_state(*run.state0)
        out = {"F": np.zeros((n, s.measured.size)), "P": np.zeros((n, s.x_wheel0.size)),
               "wr": np.zeros((n, s.measured.size)), "zv": np.zeros((n, s.u_v.size)),
               "eta": np.zeros((n, s.x_wheel0.size))}
        s.run(n, 1, out, 0)
        outs.append(out)
    scale = run.p0.max()
    for key in ("F", "P"):
        assert np.abs(outs[0][key] - outs[1][key]).max() < 1e-10 * scale
    assert np.abs(outs[0]["zv"] - outs[1]["zv"]).max() < 1e-12
    assert np.ptp(outs[0]["P"]) > 1e-3 * scale  # the contact was excited


def test_runs_on_one_track_share_its_model_read_only():
    """Two runs on the same track (a study's speed or seed variants) share one track model,
    whose arrays no run can change; another fastening stiffness builds its own."""
    from railseat.simulation import prepare_run

    a = prepare_run(RunConfig(speed="60 km/h", irregularity=()))
    b = prepare_run(RunConfig(speed="60 km/h", seed=7, irregularity=()))
    assert a.model is b.model
    with pytest.raises(ValueError, match="read-only"):
        a.model.K.data[0] = 0.0
    with pytest.raises(ValueError, match="read-only"):
        a.model.rail_x[0] = 0.0
    c = prepare_run(RunConfig(speed="60 km/h", irregularity=(),
                              track_overrides={"fastening": {"stiffness": "30 MN/m"}}))
    assert c.model is not a.model
    assert c.model.track.fastening.stiffness == pytest.approx(30e6)


def test_runs_on_one_track_share_its_layouts_and_leave_them_as_they_were():
    """The kernel's track arrays (S's blocks, the influence windows, K and C by diagonals)
    are prepared once for a model and time step and shared by the runs on it; a run reads
    them and leaves them unchanged; another time step prepares its own."""
    from railseat import solver as S
    from railseat.simulation import prepare_run, simulate_arrays

    cfg = RunConfig(speed="60 km/h")
    a, b = prepare_run(cfg).system, prepare_run(cfg.replace(seed=3)).system
    assert a.layouts is b.layouts and a.track is b.track
    before = [x.copy() for x in a.track if isinstance(x, np.ndarray)]
    simulate_arrays(cfg)
    after = [x for x in a.track if isinstance(x, np.ndarray)]
    assert all(np.array_equal(x, y, equal_nan=True)  # (the unread columns are NaN)
               for x, y in zip(before, after, strict=True))
    c = prepare_run(cfg.replace(dt="0.25 ms")).system
    assert c.layouts is not a.layouts and c.dt == pytest.approx(2.5e-4)
    lay = S.track_layouts(prepare_run(cfg).model, a.dt, a.alpha, None, None)
    assert lay.Xw.shape[0] > a.layouts.Xw.shape[0]  # the whole model's columns: its own entry
