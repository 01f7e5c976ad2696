"""The moving window of track against the model of the whole length run over.

The window (``moving_window = true``, the default) models only the track around the vehicle
and moves it on by one period of the track whenever the vehicle has advanced one period;
the reference is the whole-track model with 46 m of track beyond the end wheels at the
start and at the end (its own truncation is then below 1e-6 of the wheel load: measured
1.7e-9 between 46 m and 70 m on the ballasted track at 288 km/h). Both see the same
irregularity at the same places: the reference's vehicle starts 36 m further along its
longer track, so its irregularity profile is the window run's, moved on by 36 m.

The issue's tolerance: every measured fastening's peak force and the contact forces at
every step within 1e-4 of the static wheel load.
"""

import dataclasses

import numpy as np
import pytest

import railseat.simulation as simulation
from railseat.params import load_track
from railseat.simulation import RunConfig, prepare_run, simulate
from railseat.solver import shift_maps, track_dof_order
from railseat.track import build_track, static_reach, with_absorbing_ends

REF_MARGIN = 46.0  # 10 m + 36 m: a whole number of bays (0.6 m) and of slab segments (3.6 m)
TOL = 1e-4  # the issue's
DOCUMENTED = 6e-5  # what railseat.simulation's docstring states (measured ≤ 1.1e-5)


def _pair(monkeypatch, **run):
    """(window result, whole-track result) of one case, with the same irregularity."""
    cfg = RunConfig(**run)
    win = simulate(cfg)
    made = simulation.run_profile
    shift = REF_MARGIN - cfg.margin

    def moved(components, length, seed):
        # the window run's profile (its length is the window run's whole length), moved on
        p = made(components, length - 2 * shift, seed)
        return dataclasses.replace(p, x0=p.x0 + shift)

    monkeypatch.setattr(simulation, "run_profile", moved)
    ref = simulate(cfg.replace(moving_window=False, margin=REF_MARGIN))
    monkeypatch.setattr(simulation, "run_profile", made)
    return win, ref


def _errors(win, ref):
    P0 = float(ref.static_wheel_load.max())
    n = min(win.sizes["time"], ref.sizes["time"])
    dP = np.abs(win.wheel_rail_force.values[:n] - ref.wheel_rail_force.values[:n]).max()
    Fw = win.fastening_force.where(win.in_zone, drop=True).max("time").values
    Fr = ref.fastening_force.where(ref.in_zone, drop=True).max("time").values
    return dP / P0, np.abs(Fw - Fr).max() / P0


@pytest.mark.parametrize("run", [
    {},  # the paper's reference case: one A-type car, 80 km/h, irregularities
    {"vehicle": "a-type-6car"},
    {"vehicle": "moving-loads", "moving_loads": ["70 kN", "70 kN"],
     "moving_load_offsets": [0.0, -2.5], "irregularity": []},
    # above the A-type car's 100 km/h: allowed here, where the window's reach is tested
    {"track": "zhai-ballasted-main-line", "speed": "120 km/h", "allow_overspeed": True},
    {"speed": "120 km/h", "irregularity": [], "allow_overspeed": True},
], ids=["one-car", "6-car", "moving-loads", "ballasted-120", "one-car-120"])
def test_window_equals_the_whole_track_model(monkeypatch, run):
    win, ref = _pair(monkeypatch, **run)
    assert win.attrs["track_model"] == "moving window" and win.attrs["window_shifts"] > 10
    assert ref.attrs["track_model"] == "whole length run over"
    assert win.attrs["n_dof_track"] < ref.attrs["n_dof_track"]
    if run.get("irregularity", True):
        # the same irregularity under the wheels, so the comparison is a fair one
        np.testing.assert_allclose(win.irregularity, ref.irregularity, atol=1e-12)
        assert float(np.abs(win.irregularity).max()) > 1e-4
    dP, dF = _errors(win, ref)
    assert dP < DOCUMENTED < TOL and dF < DOCUMENTED
    # and the measured fastenings are the same ones at the same places
    np.testing.assert_allclose(win.fastening_x.values, ref.fastening_x.values - 36.0, atol=1e-9)


@pytest.mark.slow
def test_window_on_the_floating_slab_train(monkeypatch):
    """Shifts by whole slab segments (3.6 m), a 6-car train."""
    win, ref = _pair(monkeypatch, track="metro-floating-slab", vehicle="b-type-6car",
                     irregularity=[])
    dP, dF = _errors(win, ref)
    assert dP < TOL and dF < TOL


@pytest.mark.parametrize("track", ["shijiazhuang-line1-monolithic", "zhai-ballasted-main-line",
                                   "metro-floating-slab"])
def test_shift_maps_translate_the_track_onto_itself(track):
    """Every DOF is mapped onto the DOF one period ahead (same layer, x + period), and the
    matrices are invariant under that map away from the ends: the state can be shifted
    without touching the factorised system."""
    t = load_track(track)
    m = build_track(t, n_bays=8 * t.period_bays)
    perm = track_dof_order(m)
    perm_inv = np.empty_like(perm)
    perm_inv[perm] = np.arange(perm.size)
    src, dst = shift_maps(m, perm_inv, t.period_bays)
    x, layer = m.dof_x[perm], m.dof_layer[perm]
    ok = np.flatnonzero(src >= 0)
    period = t.period_bays * t.fastening.spacing
    np.testing.assert_allclose(x[src[ok]], x[ok] + period, atol=1e-9)
    assert np.array_equal(layer[src[ok]], layer[ok])
    assert np.array_equal(dst[src[ok]], ok)  # dst inverts src
    # the DOFs not mapped are exactly those within one period of the front end
    assert np.all(x[src < 0] > m.length - period - 1e-9)
    for A in (m.K, m.C, m.M):
        Ap = A[perm][:, perm].toarray()
        inner = ok[(x[ok] > 2 * period) & (x[ok] < m.length - 2 * period)]
        np.testing.assert_allclose(Ap[np.ix_(src[inner], src[inner])],
                                   Ap[np.ix_(inner, inner)], rtol=0,
                                   atol=1e-12 * np.abs(Ap).max())
        assert np.abs(Ap[inner]).sum() > 0


def test_the_window_always_reaches_its_extent_beyond_the_end_wheels():
    """Step by step through a run: the model reaches at least the window's extent behind
    the rear wheel and ahead of the front one, and it has moved on once per period."""
    run = prepare_run(RunConfig(n_measured=2, irregularity=(), chunk_steps=10))
    sysm, w = run.system, run.system.window
    n = 400
    out = {"F": np.zeros((n, run.stored.size)), "P": np.zeros((n, 4)),
           "wr": np.zeros((n, run.stored.size)), "zv": np.zeros((n, 10)),
           "eta": np.zeros((n, 4))}
    for i in range(n):
        sysm.run(1, 1, out, i)
        x = run.x_wheel0 + sysm.speed * sysm.t - sysm.window_offset  # wheels in the model
        assert x.min() >= w.extent - 1e-9
        assert run.model.length - x.max() >= w.extent - 1e-9
    travel = sysm.speed * sysm.t
    assert sysm.window_shifts == int(travel / w.period)


def test_a_long_measured_zone_costs_no_more_track():
    """The model's size does not grow with the zone: 10 and 200 measured fastenings give
    the same window (the whole-track model grows by 190 bays)."""
    sizes = {}
    for n in (10, 200):
        for mw in (True, False):
            sizes[n, mw] = prepare_run(RunConfig(n_measured=n, irregularity=(),
                                                 moving_window=mw)).model.n_dof
    assert sizes[10, True] == sizes[200, True]
    assert sizes[200, False] - sizes[10, False] == 190 * 10  # 10 DOFs per bay


def test_static_reach_of_a_beam_on_a_winkler_foundation():
    """On a stiff, closely spaced support the rail is nearly a beam on a Winkler
    foundation: w/w(0) = e^{−βx}(cos βx + sin βx), β = (k/4EI)^{1/4} (Hetényi 1946), whose
    envelope √2·e^{−βx} falls to 1e-5 at x = ln(√2·10⁵)/β. The reach found on the discrete
    model is within a bay and a half of it (where the oscillating tail's last crest above
    the tolerance falls decides)."""
    t = load_track().rigid()
    k = t.fastening.stiffness / t.fastening.spacing
    beta = (k / (4 * t.rail.bending_stiffness)) ** 0.25
    crest = np.log(np.sqrt(2) * 1e5) / beta
    assert abs(static_reach(t, 1e-5) - crest) < 1.5 * t.fastening.spacing
    # and a softer support reaches further
    soft = t.with_(fastening={"stiffness": t.fastening.stiffness / 16})
    assert static_reach(soft, 1e-5) == pytest.approx(2 * static_reach(t, 1e-5), rel=0.15)


def test_static_reach_is_computed_once_for_equal_arguments(monkeypatch):
    """A process's runs share a track's static reach (one model built and solved per track,
    not per run); a track that differs in any parameter, another tolerance or mesh, gets
    its own — never another track's stale reach."""
    from railseat import track as T

    calls = []
    inner = T._static_reach
    monkeypatch.setattr(T, "_static_reach", lambda *a: calls.append(a) or inner(*a))
    T._reach_of.cache_clear()
    t = load_track()
    first = static_reach(t, 1e-5)
    assert static_reach(load_track(), 1e-5) == first and len(calls) == 1
    soft = t.with_(fastening={"stiffness": t.fastening.stiffness / 16})
    for args in ((soft, 1e-5), (t, 1e-4), (t, 1e-5, 2)):
        assert static_reach(*args) == inner(*args, *((4,) if len(args) == 2 else ()),
                                            "timoshenko")
    assert len(calls) == 4
    assert static_reach(soft, 1e-5) > first


def test_absorbing_layer_damps_only_the_ends_and_leaves_statics_alone():
    t = load_track()
    m = build_track(t, n_bays=60)
    a = with_absorbing_ends(m, 6.0, 1500.0)
    dC = (a.C - m.C).toarray()
    inner = (m.dof_x > 6.0 + 1e-9) & (m.dof_x < m.length - 6.0 - 1e-9)
    assert np.abs(dC[np.ix_(inner, inner)]).max() == 0.0
    assert np.abs(dC[np.ix_(inner, ~inner)]).max() == 0.0
    # at the very end: η = rate, and D M D has the mass matrix times η on the end node
    end = int(np.argmax(m.dof_x))
    assert dC[end, end] == pytest.approx(1500.0 * m.M[end, end], rel=1e-12)
    # every entry is D M D with D diagonal: dC_ij² M_ii M_jj = dC_ii dC_jj M_ij² (η itself
    # drops out, so this checks the form of the product, not a copy of its formula)
    Md = m.M.toarray()
    diag_c, diag_m = np.diag(dC), np.diag(Md)
    np.testing.assert_allclose(dC**2 * np.outer(diag_m, diag_m),
                               np.outer(diag_c, diag_c) * Md**2,
                               rtol=0, atol=1e-9 * np.abs(np.outer(diag_c, diag_c) * Md**2).max())
    # symmetric, positive semi-definite (a damping), K and M untouched
    np.testing.assert_allclose(dC, dC.T, atol=1e-9 * np.abs(dC).max())
    assert np.linalg.eigvalsh(dC).min() > -1e-9 * np.abs(dC).max()
    assert (a.K - m.K).nnz == 0 and (a.M - m.M).nnz == 0
    with pytest.raises(ValueError, match="absorbing layer length"):
        with_absorbing_ends(m, m.length, 1500.0)


def test_the_window_follows_the_speed_and_the_margin():
    t = load_track()
    reach = static_reach(t, simulation.WINDOW_REACH_TOL)
    slow = simulation.window_extent(t, 20.0)
    assert slow == pytest.approx(simulation.WINDOW_REACH_FACTOR * reach)
    assert simulation.window_extent(t, 50.0) == pytest.approx(2 * slow)
    assert simulation.window_extent(t, 20.0, margin=40.0) == 40.0


def test_the_window_keeps_up_even_when_a_step_is_longer_than_a_period():
    """The kinematics alone (the speed set far beyond anything physical after set-up): the
    model moves on as many periods as the vehicle advanced in a step, so the wheels never
    leave it."""
    run = prepare_run(RunConfig(vehicle="moving-loads", irregularity=(), n_measured=2))
    sysm, w = run.system, run.system.window
    sysm.wheels = sysm.wheels._replace(speed=2.5 * w.period / sysm.dt)  # 2.5 periods a step
    n = 6
    out = {"F": np.zeros((n, run.stored.size)), "P": np.zeros((n, 1)),
           "wr": np.zeros((n, run.stored.size)), "zv": np.zeros((n, 0)),
           "eta": np.zeros((n, 1))}
    for i in range(n):
        sysm.run(1, 1, out, i)
        x = run.x_wheel0 + sysm.speed * sysm.t - sysm.window_offset
        assert w.trigger - w.period <= x.min() < w.trigger
    assert sysm.window_shifts == int(sysm.speed * sysm.t / w.period)


def test_a_support_too_soft_to_size_a_window_is_refused():
    from railseat.params import ParameterError

    with pytest.raises(ParameterError, match="moving window cannot be sized"):
        static_reach(load_track(), tol=1e-300)  # never "far enough": the model's cap
