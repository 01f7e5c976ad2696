"""The Python API under the units rule and the CLI's checks: rsl_history, fit_lsr and
static_lsr refuse what the commands refuse (before this, B < 0 gave 1.4e197 N and NaN A,
positive offsets or negative loads went through)."""

import numpy as np
import pytest

from railseat.errors import InputError
from railseat.lsr.fit import fit_lsr
from railseat.lsr.static import static_lsr
from railseat.params import load_track
from railseat.rsl import rsl_history

OK = dict(A=3.6, B=0.4, spacing=0.6, wheel_offsets=[0.0, -2.5], speed=20.0,
          wheel_loads=[70e3, 70e3], dt=1e-3)


@pytest.mark.parametrize("change, match", [
    ({"B": -0.3}, "B = -0.3 must be > 0"),
    ({"B": 0.0}, "must be > 0"),
    ({"A": float("nan")}, "A must be a finite number"),
    ({"wheel_offsets": [0.0, 2.5]}, "wheel_offsets must be finite and ≤ 0 m"),
    ({"wheel_loads": [70e3, -70e3]}, "wheel_loads must be finite and ≥ 0 N"),
    ({"speed": 500.0}, "speed = 500 m/s is outside the plausible range"),
    ({"spacing": 600.0}, "600 m is outside the plausible range"),
])
def test_rsl_history_refuses_what_the_command_refuses(change, match):
    with pytest.raises(InputError, match=match):
        rsl_history(**{**OK, **change})


def test_rsl_history_takes_units():
    a = rsl_history(**{**OK, "speed": "72 km/h", "spacing": "600 mm", "dt": "1 ms"})
    b = rsl_history(**OK)
    np.testing.assert_allclose(a.rail_seat_load.values, b.rail_seat_load.values)


def test_fit_lsr_refuses_a_curve_that_grows_with_distance():
    x = np.linspace(-2, 2, 21)
    with pytest.raises(ValueError, match="grow with distance"):
        fit_lsr(x, 0.01 * np.exp(0.3 * x**2))
    assert fit_lsr(x, 0.35 * np.exp(-0.4 * x**2)).B == pytest.approx(0.4)


def test_static_lsr_positions_take_units():
    t = load_track()
    assert static_lsr(t, ["300 mm", "0 m"]).ratio == pytest.approx(
        static_lsr(t, [0.3, 0.0]).ratio)
    with pytest.raises(ValueError, match="positions"):
        static_lsr(t, ["30 MN/m"])
