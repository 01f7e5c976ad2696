"""Vehicle model (Table 1) and Hertz contact."""

import numpy as np
import pytest

from railseat.contact import hertz_compression, hertz_constant, hertz_force, hertz_stiffness
from railseat.params import load_consist, load_vehicle
from railseat.reference import half_car_natural_frequencies
from railseat.vehicle import GRAVITY, MovingLoads, build_vehicle


def test_axle_load_from_table1():
    # 48 100 + 2·1650 + 4·1780 + 8·84 = 59 192 kg → 14.80 t per axle (paper §4.1)
    v = load_vehicle("a-type-metro")
    assert v.total_mass == pytest.approx(59192.0)
    assert v.axle_load / 1000 == pytest.approx(14.80, abs=0.005)


def test_static_wheel_loads_are_half_axle_loads():
    veh = build_vehicle(load_consist("a-type-1car"))
    P = veh.static_wheel_loads()
    # symmetric car: every wheel carries (total mass / 8)·g on one rail
    assert np.allclose(P, 59192.0 / 8 * GRAVITY, rtol=1e-12)
    assert P.sum() == pytest.approx(veh.gravity_force.sum(), rel=1e-12)


VEHICLES = ["a-type-metro", "b-type-metro", "velaro-e-coach", "freight-wagon-25t"]


@pytest.mark.parametrize("name", VEHICLES)
def test_static_wheel_loads_of_every_vehicle(name):
    """Each wheel of a symmetric car carries g·(axle load)/2 on its rail, the axle load
    being the total of the set's masses / 4 (summed here from the file's values)."""
    v = load_vehicle(name)
    total = v.carbody_mass + 2 * v.bogie_mass + 4 * (v.wheelset_mass + 2 * v.axle_box_mass)
    P = build_vehicle(v).static_wheel_loads()
    np.testing.assert_allclose(P, total / 8 * GRAVITY, rtol=1e-12)


@pytest.mark.parametrize("name", VEHICLES)
def test_eigenfrequencies_on_rigid_track(name):
    v = load_vehicle(name)
    veh = build_vehicle(v)
    f = np.sort(veh.natural_frequencies())
    # Closed forms (wheels fixed, half car; railseat.reference.half_car_natural_frequencies):
    # by symmetry the bounce modes are those of the 2-DOF system [carbody M_c/2 on 2k2] +
    # [both bogies M_t on 2k2 + 4k1]; the pitch modes of [J_c/2 on 2k2 l_c²] + [bogies M_t/2
    # each, antisymmetric, on k2 + 2k1]; bogie pitch J_t/2 on 2k1 l_t² (each bogie).
    modes = half_car_natural_frequencies(v)
    bounce = modes["bounce"]
    expected = np.sort(np.concatenate(list(modes.values())))
    assert np.allclose(f, expected, rtol=1e-9)
    if name != "a-type-metro":
        # carbody bounce: a passenger car on air springs 0.5–1.2 Hz, a loaded freight
        # wagon on steel spring nests 1.5–4 Hz
        lo, hi = (1.5, 4.0) if name.startswith("freight") else (0.5, 1.2)
        assert lo < f[0] < hi
        return
    # and the usual ranges quoted for this car (REFERENCES.md §6.3): carbody bounce ≈ 0.6 Hz,
    # pitch ≈ 1.2 Hz, bogie bounce ≈ 7 Hz
    assert 0.55 < f[0] < 0.7 and 1.1 < f[1] < 1.3
    assert 6.5 < bounce[1] < 7.5


def test_consist_geometry():
    veh = build_vehicle(load_consist("a-type-6car"))
    assert veh.n_cars == 6 and veh.n_wheels == 24 and veh.n_dof == 60
    off = veh.wheel_offsets
    assert off[0] == 0 and np.all(np.diff(off) < 0)
    # within a car: 2.5 m wheelbase, bogie centres 15.7 m; cars 22.8 m apart
    assert off[0] - off[1] == pytest.approx(2.5)
    assert off[0] - off[2] == pytest.approx(15.7)
    assert off[0] - off[4] == pytest.approx(22.8)


def test_mass_factor():
    v = load_vehicle().scaled_masses(1.1)
    assert v.axle_load == pytest.approx(1.1 * 14798.0)
    assert v.primary_stiffness == load_vehicle().primary_stiffness


def test_moving_loads_validation():
    with pytest.raises(ValueError, match="offsets"):
        MovingLoads((1.0, 2.0), (0.0,))


def test_hertz():
    G = hertz_constant(0.42)
    # REFERENCES.md §5.2 [D]: G = 5.20e-8 for R = 0.42 m; δ = 0.090 mm at 72.6 kN;
    # linearised stiffness 1.20e9 N/m
    assert G == pytest.approx(4.57 * 0.42**-0.149 * 1e-8)
    assert G == pytest.approx(5.20e-8, rel=2e-3)
    P = 72.6e3
    d = hertz_compression(P, G)
    assert d == pytest.approx(G * P ** (2 / 3))
    assert d == pytest.approx(0.090e-3, rel=0.01)
    assert hertz_force(d, G) == pytest.approx(P)
    assert hertz_force(-1e-5, G) == 0.0
    assert hertz_stiffness(P, G) == pytest.approx(1.20e9, rel=0.01)
    assert hertz_constant(0.42, "worn") == pytest.approx(3.86 * 0.42**-0.115 * 1e-8)
    with pytest.raises(ValueError, match="wheel_radius"):
        hertz_constant(2.0)
    with pytest.raises(ValueError, match="profile"):
        hertz_constant(0.42, "flat")
