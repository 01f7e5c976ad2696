"""A car at speed on a real track, railseat against an independent modal model.

The case: one A-type metro car (the paper's, 10 DOF) at 80 km/h on the Shijiazhuang track
(CHN60 rail on 40.73 MN/m fastenings at 0.6 m, on the monolithic trackbed beam on subsoil
springs) over a deterministic rail profile η(x) = 0.1 mm·sin(2πx/0.8 m) + 0.02 mm·sin(2πx/0.25 m
+ 1), ramped in over 2 m: the wheel–rail forces swing by ±9 % of the static wheel load at
28 and 89 Hz, and the rail seat loads follow the wheels over three measured fastenings.

The reference, :func:`railseat.reference.coupled.coupled_reference`, shares no code with
railseat's model or solver: rail and trackbed as sine-mode series of simply supported
Euler–Bernoulli beams (reduced to the track's own modes below 3.5 kHz, 222 of them), the car
written out as springs between points, Hertz contact, integrated by scipy's LSODA with its
error set by tolerances instead of a time step. What is equivalent: the same parameter
values, the Euler–Bernoulli rail (railseat's ``rail_model="euler"``), the same static
start, ramp and profile, the whole length of track (``moving_window=False``). What differs:
the rail and trackbed ends (free in railseat, simply supported here; 4 m and more from any
wheel), finite elements (rail a/4, trackbed one element a bay) against modes, HHT-α's time
step against a tolerance-controlled solver.

How close they must be, and why (all measured, in % of the static wheel load P₀):

- railseat's own time step is the largest part: from the default step (11 mm of travel)
  to a quarter of it its wheel–rail forces move by 0.63 %, its fastening forces by < 0.01 %;
  a rail mesh of a/8 moves them by < 0.04 %;
- the reference: from 2 to 3.5 kHz of modes its wheel–rail forces move by 0.06 %, its
  fastening forces by 0.20 %, from 3.5 to 5 kHz by 0.06 % and 0.05 %; rtol 1e-6 → 1e-8
  by 0.01 %; BDF in place of LSODA by 0.04 %;
- what is left at railseat's finest (a quarter and an eighth of the step, a/8): 0.35 % in
  the wheel–rail force and 0.08 % in the fastening forces (the ends, the elements' and the
  modes' shapes).

Measured: the default run differs from the reference by 0.78 % (wheel–rail force) and
0.10 % (fastening force), the run at a quarter step by 0.36 % and 0.10 %. Held to 1 % and
0.5 % in the wheel–rail force (its swing is ±9 %: a 10 % error in its dynamic part would
fail), 0.2 % in the fastening forces (0.5 % of their peak) at both steps.
"""

import numpy as np
import pytest

from railseat.irregularity import IrregularityComponent
from railseat.params import load_consist, load_track
from railseat.reference import discrete_support_reactions
from railseat.reference.coupled import coupled_reference, track_modal_matrices
from railseat.simulation import RunConfig, prepare_run, simulate

RAMP = 2.0


def eta(x):
    """The rail profile [m] (dip +)."""
    x = np.asarray(x, float)
    return 1e-4 * np.sin(2 * np.pi * x / 0.8) + 2e-5 * np.sin(2 * np.pi * x / 0.25 + 1.0)


@pytest.fixture(scope="module")
def case(tmp_path_factory):
    d = tmp_path_factory.mktemp("coupled")
    x = np.arange(0.0, 80.0, 0.002)  # linear interpolation between these: < 30 nm off η
    np.savetxt(d / "profile.csv", np.column_stack([x, eta(x)]), delimiter=",",
               header="x,z", comments="")
    irr = (IrregularityComponent(spectrum="csv", file=str(d / "profile.csv"), sign="dip"),)
    cfg = RunConfig(speed="80 km/h", rail_model="euler", moving_window=False, margin=4.0,
                    n_measured=3, ramp_length=RAMP, irregularity=irr)
    ds = simulate(cfg)
    fine = simulate(cfg.replace(dt=cfg.time_step / 4, output_every=4))
    run = prepare_run(cfg)
    length = run.model.n_bays * run.track.fastening.spacing
    ref = coupled_reference(run.track, load_consist("a-type-1car").cars[0], speed=cfg.speed,
                            x_front0=run.x_wheel0[0], length=length, t_eval=ds.time.values,
                            fastening_x=ds.fastening_x.values, irregularity=eta, ramp=RAMP,
                            f_cut=3500.0, method="LSODA")
    return ds, fine, ref


@pytest.mark.slow  # the reference: ≈ 20 s of LSODA on 222 modes
def test_static_start_and_profile_are_the_same(case):
    ds, _, ref = case
    np.testing.assert_allclose(ref.P0, ds.static_wheel_load.values, rtol=1e-12)
    # the profile railseat's wheels saw, ramp included, is the one given to the reference
    s = np.minimum(float(ds.attrs["speed"]) * ds.time.values, RAMP)
    ramp = np.where(s < RAMP, 0.5 * (1 - np.cos(np.pi * s / RAMP)), 1.0)
    np.testing.assert_allclose(ds.irregularity.values, ramp[:, None] * eta(ds.wheel_position),
                               rtol=0, atol=3e-8)


@pytest.mark.slow
def test_wheel_rail_forces_agree_with_the_modal_reference(case):
    ds, fine, ref = case
    P0 = float(ds.static_wheel_load.max())
    assert np.ptp(ref.P) > 0.15 * P0  # the forces really swing
    err = np.max(np.abs(ds.wheel_rail_force.values - ref.P)) / P0
    n = min(fine.sizes["time"], ref.t.size)
    np.testing.assert_allclose(fine.time.values[:n], ref.t[:n], rtol=0, atol=1e-9)
    err_fine = np.max(np.abs(fine.wheel_rail_force.values[:n] - ref.P[:n])) / P0
    assert err < 0.01 and err_fine < 0.005, (err, err_fine)


@pytest.mark.slow
def test_fastening_forces_agree_with_the_modal_reference(case):
    ds, fine, ref = case
    P0 = float(ds.static_wheel_load.max())
    F = ds.fastening_force.values
    assert F.max() > 0.35 * P0  # every wheel passes every measured fastening
    assert np.max(np.abs(F - ref.F)) / P0 < 0.002
    n = min(fine.sizes["time"], ref.t.size)
    assert np.max(np.abs(fine.fastening_force.values[:n] - ref.F[:n])) / P0 < 0.002


def test_modal_track_statics_against_the_flexibility_method():
    """The reference's track alone: the rail on rigid supports as 400 sine modes on 60 m,
    a unit load over the middle fastening: its fastening reactions are the flexibility
    method's (railseat.reference.static: Green's function of the infinite beam; REFERENCES.md §2.11:
    0.3784, 0.2507, 0.0874), to the truncation of the series and the simply supported ends
    (1e-4)."""
    from railseat.reference.coupled import sine_modes

    track = load_track().rigid()
    a, L = track.fastening.spacing, 60.0
    tr = track_modal_matrices(track, L, 400, 0)
    x_load = 30.0
    q = np.linalg.solve(tr["K"], sine_modes(L, 400, [x_load])[0])
    R = track.fastening.stiffness * tr["fastening_map"] @ q
    i0 = int(round(x_load / a))
    xi, Rg = discrete_support_reactions(track.rail.bending_stiffness,
                                        track.fastening.stiffness, a, [0.0], [1.0])
    np.testing.assert_allclose(R[i0 - 3:i0 + 4], Rg[np.abs(xi) < 3.5 * a], atol=1e-4)
    assert R[i0] == pytest.approx(0.3784, abs=1e-4)
    assert R.sum() == pytest.approx(1.0, abs=1e-6)
