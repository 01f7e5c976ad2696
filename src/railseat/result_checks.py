"""One check of a simulation result against its physics, before anything uses it.

Every consumer of a simulation result — ``railseat lsr``, ``export``, ``rsl --wheel-loads``,
the study runner (every run of every study, ``design-load`` included) — calls
:func:`check_simulation_result`, so that a result that was edited, converted or damaged
(forces in kN, a doubled static wheel load, another spacing, NaN samples, all zeros) is
refused with its reason instead of giving a wrong LSR.

The checks:

1. every force is finite, and the fastening forces are not all zero;
2. the stored static wheel loads are those of the vehicle the result's own configuration
   describes (rebuilt from it; to 1e-9), where that configuration can be rebuilt;
3. the stored fastening positions are spaced by the stored fastening spacing, and the
   wheel–rail force of each wheel averages to its static load over the record (within
   :data:`WHEEL_LOAD_TOLERANCE`; 1.000–1.011 measured);
4. **the passage impulse**: a fastening whose record covers the passage of the whole
   train carries, integrated over time, J_i = ∫F_i dt = (a/v)·ΣQ_j — the static wheel
   loads ΣQ_j of the rail times the time a/v the train takes for one spacing (the
   sharing ratios of one wheel sum to 1 over the fastenings, so ∫γ(x)dx = 1 for a
   wheel passing one fastening; the dynamic part averages out over the passage). The
   mean over the measured fastenings of J_i·v/(a·ΣQ) must lie within
   :data:`IMPULSE_TOLERANCE_MEAN` of 1 and each fastening's within
   :data:`IMPULSE_TOLERANCE_EACH` (measured: 0.99–1.03 on five reference cases, 1.04–1.09
   on FRA class 1 track, 1.04 for a 25 t freight wagon). A run that lost wheel–rail
   contact is not held to it (its impulse is the dynamics', 0.79–1.43 at 360 km/h; the
   loss is a condition reported on its own).
"""

from __future__ import annotations

import numpy as np

from railseat.errors import InputError

__all__ = ["IMPULSE_TOLERANCE_EACH", "IMPULSE_TOLERANCE_MEAN", "ResultCheckFailed",
           "check_rsl_result", "check_simulation_result", "passage_impulse_ratio"]

#: Tolerances of the passage-impulse check (fractions of 1).
IMPULSE_TOLERANCE_MEAN, IMPULSE_TOLERANCE_EACH = 0.10, 0.25
#: Tolerance of the mean wheel–rail force of each wheel against its static load.
WHEEL_LOAD_TOLERANCE = 0.10
#: A fastening's record covers the passage when its force at both ends is below this
#: fraction of the largest static wheel load.
_ENDS = 0.05


class ResultCheckFailed(InputError):
    """A simulation result breaks a condition of its physics (see the module docstring)."""


def _get(ds, name: str) -> np.ndarray:
    """A variable's values, of an ``xarray.Dataset`` or a :class:`railseat.io.ArrayDataset`."""
    if hasattr(ds, "data_vars") and isinstance(ds.data_vars, dict):
        return np.asarray(ds.values(name))
    return np.asarray(ds[name].values)


def passage_impulse_ratio(ds) -> np.ndarray | None:
    """J_i·v/(a·ΣQ) of every stored fastening whose record covers the passage of the train
    (None if none does): 1 for a result that is what it says."""
    F = _get(ds, "fastening_force")
    t = _get(ds, "time")
    Q = _get(ds, "static_wheel_load")
    v, a = float(ds.attrs["speed"]), float(ds.attrs["fastening_spacing"])
    xf = _get(ds, "fastening_x")
    xw = _get(ds, "wheel_position")
    # the whole train passed it: every wheel starts before it and ends beyond it (by the
    # reach of a wheel load, ≈ 3 spacings here), and its force is small at both ends
    reach = 3 * a
    covered = ((xw[0].max() < xf - reach) & (xw[-1].min() > xf + reach)
               & (np.abs(F[0]) < _ENDS * Q.max()) & (np.abs(F[-1]) < _ENDS * Q.max()))
    if F.shape[0] < 3 or not covered.any():
        return None
    J = np.trapezoid(F[:, covered], t, axis=0)
    return J * v / (a * Q.sum())


def _expected_static_loads(ds) -> np.ndarray | None:
    """The static wheel loads of the result's own configuration, rebuilt (None where it
    cannot be: a vehicle or track file that is not here)."""
    from railseat.simulation import RunConfig, vehicle_of

    try:
        cfg = RunConfig.model_validate_json(ds.attrs["config"])
        return np.asarray(vehicle_of(cfg).static_wheel_loads(), float)
    except Exception:  # noqa: BLE001 - a file not here: the check cannot be made, not failed
        return None


def check_simulation_result(ds, where: str = "simulation result") -> None:
    """Refuse a simulation result that breaks its physics (see the module docstring);
    ``where`` names it in the message (the file, or the run)."""
    def fail(why: str):
        raise ResultCheckFailed(f"{where}: {why}; it is not used (rerun 'railseat simulate' "
                                "for a result that is what it says)")

    F = _get(ds, "fastening_force")
    P = _get(ds, "wheel_rail_force")
    Q = _get(ds, "static_wheel_load")
    for name, arr in (("fastening_force", F), ("wheel_rail_force", P),
                      ("static_wheel_load", Q)):
        bad = int(np.count_nonzero(~np.isfinite(arr)))
        if bad:
            fail(f"{bad} of {arr.size} values of {name} are not finite (NaN or infinite)")
    if not np.any(F):
        fail("every fastening force is zero")
    if not np.all(Q > 0):
        fail("a static wheel load is not positive")
    expected = _expected_static_loads(ds)
    if expected is not None and (expected.shape != Q.shape
                                 or not np.allclose(Q, expected, rtol=1e-9, atol=0)):
        fail(f"its static wheel loads ({Q.max() / 1e3:.6g} kN) are not those of the vehicle its "
             f"configuration describes ({expected.max() / 1e3:.6g} kN)")
    xf = _get(ds, "fastening_x")
    idx = _get(ds, "fastening")
    a = float(ds.attrs["fastening_spacing"])
    if xf.size > 1:
        step = np.diff(xf) / np.diff(idx)
        if not np.allclose(step, a, rtol=1e-9, atol=1e-12):
            fail(f"its fastenings are {np.median(step):.6g} m apart, its fastening_spacing "
                 f"says {a:.6g} m")
    lost = int(ds.attrs.get("lost_contact_wheel_steps", 0))
    if not lost and P.shape[0] > 2:
        # the wheel–rail force of each wheel averages to its static load over the record
        # (the dynamic part has no mean: 1.000–1.011 on the reference cases and FRA 1)
        w = P.mean(axis=0) / Q
        if np.any(np.abs(w - 1) > WHEEL_LOAD_TOLERANCE):
            fail(f"its wheel–rail forces average {float(np.mean(w)):.4g} × the static wheel "
                 f"loads (1 ± {WHEEL_LOAD_TOLERANCE:g} expected) — forces in another unit, "
                 "or loads edited?")
    ratio = passage_impulse_ratio(ds)
    if ratio is not None and not lost:
        mean = float(ratio.mean())
        if abs(mean - 1) > IMPULSE_TOLERANCE_MEAN or \
                np.any(np.abs(ratio - 1) > IMPULSE_TOLERANCE_EACH):
            fail(f"the fastening forces integrated over the passage carry {mean:.4g} × the "
                 f"static wheel loads (1 ± {IMPULSE_TOLERANCE_MEAN:g} expected: "
                 "∫F dt = (a/v)·ΣQ) — forces in another unit, or loads, speed or spacing "
                 "edited?")


def check_rsl_result(ds, where: str = "rail seat load history") -> None:
    """Refuse a rail seat load history (``railseat rsl``) with samples that are not finite
    or that is all zeros (its spectrum would be blank or meaningless)."""
    R = _get(ds, "rail_seat_load")
    bad = int(np.count_nonzero(~np.isfinite(R)))
    if bad:
        raise ResultCheckFailed(f"{where}: {bad} of {R.size} rail seat load samples are not "
                                "finite (NaN or infinite); it is not used")
    if not np.any(R):
        raise ResultCheckFailed(f"{where}: every rail seat load is zero; it is not used")
