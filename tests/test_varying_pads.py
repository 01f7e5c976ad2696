"""Fastenings that differ from one rail seat to the next: the rail seat loads are computed
from each fastening element's own stiffness and damping, as assembled into K and C.

Independent reference: an Euler–Bernoulli rail on discrete springs of *different*
stiffness k_j, by the flexibility method (the rail's Green's function on a vanishing
Winkler foundation, as railseat.reference.static.discrete_support_reactions does for one
stiffness, with w_i = Σ G(x_i − s)P − Σ_j G(x_i − x_j) k_j w_j); it shares no code with
railseat.track or the kernel.
"""

import re

import numpy as np
import pytest

from railseat.errors import InputError
from railseat.params import load_track
from railseat.solver import CoupledSystem, MovingWindow
from railseat.track import build_track, with_fastening_pads
from railseat.vehicle import MovingLoads


def _flexibility_reactions(EI, k, a, load_x, load, k0_rel=1e-7):
    """Reactions k_j w_j [N] of springs k (one a fastening, at x = a·j) under a point load
    of ``load`` [N] at ``load_x`` [m], on an infinite Euler–Bernoulli rail."""
    k = np.asarray(k, float)
    k0 = k0_rel * k.mean() / a
    beta = (k0 / (4 * EI)) ** 0.25

    def G(x):
        z = beta * np.abs(x)
        return beta / (2 * k0) * np.exp(-z) * (np.cos(z) + np.sin(z))

    x = a * np.arange(k.size)
    A = np.eye(k.size) + G(x[:, None] - x[None, :]) * k[None, :]
    w = np.linalg.solve(A, G(x - load_x) * load)
    return k * w


@pytest.fixture(scope="module")
def scattered():
    """A rigid-base Euler rail on 61 fastenings whose pads scatter ±40 % (fixed seed), one
    of them nearly worn through (10 % stiffness), and its kernel system under a static
    load on the worn one's neighbour."""
    track = load_track("shijiazhuang-line1-monolithic").rigid()
    model = build_track(track, n_bays=60, rail_model="euler")
    rng = np.random.default_rng(11)
    k0 = track.fastening.stiffness
    k = k0 * rng.uniform(0.6, 1.4, model.fastening_x.size)
    k[31] = 0.1 * k0
    c = track.fastening.damping * rng.uniform(0.5, 1.5, k.size)
    return track, with_fastening_pads(model, k, c), k, c


def _at_rest_under(model, load, x_load, n_steps=40):
    """The kernel's rail seat loads over n_steps from the static equilibrium of one
    moving load at (nearly) zero speed."""
    veh = MovingLoads((load,))
    system = CoupledSystem.prepare(model, veh, dt=5e-4, speed=1e-9, x_wheel0=[x_load])
    u0 = model.solve_static(model.load_vector([x_load], [load]))
    dofs, N = model.rail_shape(np.array([x_load]))
    z = np.zeros(model.n_dof)
    system.set_state(u0, z, z, np.zeros(0), np.zeros(0), np.zeros(0), np.array([load]),
                     dofs, N)
    m = system.measured.size
    out = {"F": np.zeros((n_steps, m)), "P": np.zeros((n_steps, 1)),
           "wr": np.zeros((n_steps, m)), "zv": np.zeros((n_steps, 0)),
           "eta": np.zeros((n_steps, 1))}
    system.run(n_steps, 1, out, 0)
    return system, out


def test_the_pads_as_assembled_are_what_the_model_reports(scattered):
    """Each fastening's stiffness and damping read off the assembled K and C (the only
    element joining its rail DOF to the ground on a rigid base: K[r, r] minus the rail's
    own diagonal) equal the model's per-fastening values: the one statement the rail seat
    loads use."""
    track, model, k, c = scattered
    plain = build_track(track, n_bays=60, rail_model="euler")
    r = model.fastening_rail_dof
    dK = model.K.tocsr().diagonal()[r] - plain.K.tocsr().diagonal()[r]
    dC = model.C.tocsr().diagonal()[r] - plain.C.tocsr().diagonal()[r]
    np.testing.assert_allclose(dK + track.fastening.stiffness, k, rtol=1e-12)
    np.testing.assert_allclose(dC + track.fastening.damping, c, rtol=1e-12)
    np.testing.assert_array_equal(model.fastening_stiffness, k)
    assert not model.uniform_pads and plain.uniform_pads


def test_kernel_rail_seat_loads_on_scattered_pads_match_the_flexibility_solution(scattered):
    """A static wheel load beside a worn pad: the kernel's rail seat loads (stepped at rest
    from the static equilibrium) equal the independent flexibility solution with each
    fastening's own stiffness to 1e-5 of the load, and sum to the load. With one stiffness
    for every fastening (what the kernel used before it read each element's own) the worn
    pad's load would be off by a factor of ten."""
    track, model, k, _ = scattered
    a, load, x_load = track.fastening.spacing, 70e3, 30 * track.fastening.spacing
    system, out = _at_rest_under(model, load, x_load)
    ref = _flexibility_reactions(track.rail.bending_stiffness, k, a, x_load, load)
    F = out["F"]
    assert np.abs(F - F[0]).max() < 1e-9 * load  # at rest: the static state stays
    np.testing.assert_allclose(F[-1], ref, rtol=0, atol=1e-5 * load)
    assert F[-1].sum() == pytest.approx(load, rel=1e-9)  # equilibrium
    assert F[-1, 31] < 0.3 * F[-1, 30]  # the worn pad passes its share on
    # the model's own rail seat loads of the kernel's state: the same numbers
    u, v, _ = system.track_state()
    np.testing.assert_allclose(model.fastening_forces(u, v), F[-1], rtol=0,
                               atol=1e-9 * load)


def test_damping_of_each_pad_enters_the_rail_seat_load(scattered):
    """Set in motion (a load on the rail at rest), the kernel's rail seat loads are
    k_i(w_r − w_b) + c_i(ẇ_r − ẇ_b) with each pad's own k_i and c_i, from its state: the
    damping term differs pad by pad."""
    track, model, k, c = scattered
    load, x_load = 70e3, 30 * track.fastening.spacing
    system = CoupledSystem.prepare(model, MovingLoads((load,)), dt=5e-4, speed=1e-9,
                                   x_wheel0=[x_load])
    dofs, N = model.rail_shape(np.array([x_load]))
    z = np.zeros(model.n_dof)
    system.set_state(z, z, z, np.zeros(0), np.zeros(0), np.zeros(0), np.array([load]),
                     dofs, N)
    m = system.measured.size
    out = {"F": np.zeros((20, m)), "P": np.zeros((20, 1)), "wr": np.zeros((20, m)),
           "zv": np.zeros((20, 0)), "eta": np.zeros((20, 1))}
    system.run(20, 1, out, 0)
    u, v, _ = system.track_state()
    r = model.fastening_rail_dof
    expect = k * u[r] + c * v[r]
    np.testing.assert_allclose(out["F"][-1], expect, rtol=1e-12, atol=1e-9 * load)
    # the damping term is not small here, and one damping for all pads would be off by
    # far more than the tolerance above
    assert np.abs(c * v[r]).max() > 0.02 * np.abs(expect).max()
    assert np.abs((c - c.mean()) * v[r]).max() > 1e-3 * load


def test_a_moving_window_of_a_track_that_does_not_repeat_is_refused(scattered):
    _, model, _, _ = scattered
    w = MovingWindow(period=0.6, trigger=3.0, bays=1)
    with pytest.raises(ValueError, match="differ from one rail seat to the next"):
        CoupledSystem.prepare(model, MovingLoads((1.0,)), dt=5e-4, speed=10.0,
                              x_wheel0=[3.0], window=w)


@pytest.mark.parametrize("k, msg", [
    (-1.0, "fastening stiffness = -1 N/m"), (np.nan, "fastening stiffness"),
    (0.0, "fastening stiffness = 0 N/m"),
    (25.0, "outside the plausible range 1–1000 MN/m; did you mean 25 MN/m"),
    ("abc", "cannot read a number and a unit from 'abc'"),
    ([40e6, 40e6], "one value, or one for each of the model's 61 fastenings; got 2"),
])
def test_bad_pad_values_are_refused_by_name(scattered, k, msg):
    """Pads are checked like a parameter file's values: unit, plausible range, count."""
    _, model, _, _ = scattered
    with pytest.raises(InputError, match=re.escape(msg)):
        with_fastening_pads(model, k)


def test_pads_take_units():
    model = build_track(load_track("shijiazhuang-line1-monolithic"), n_bays=10)
    pads = with_fastening_pads(model, "25 MN/m", damping=["30 kN*s/m"] * 11)
    np.testing.assert_array_equal(pads.fastening_stiffness, 25e6)
    np.testing.assert_array_equal(pads.fastening_damping, 30e3)


def test_uniform_pads_leave_the_model_to_the_bit():
    """Setting every pad to the track's own value changes nothing: K and C as built."""
    model = build_track(load_track("shijiazhuang-line1-monolithic"), n_bays=10)
    same = with_fastening_pads(model, model.fastening_stiffness)
    np.testing.assert_array_equal(same.K.toarray(), model.K.toarray())
    np.testing.assert_array_equal(same.C.toarray(), model.C.toarray())
    assert same.uniform_pads


def test_a_system_run_before_its_state_is_set_says_so(scattered):
    _, model, _, _ = scattered
    system = CoupledSystem.prepare(model, MovingLoads((1.0,)), dt=5e-4, speed=1.0,
                                   x_wheel0=[3.0])
    with pytest.raises(RuntimeError, match=r"set the initial state first \(set_state\)"):
        system.run(1, 1, {}, 0)
