"""Rail seat load time histories for tunnel and ground-vibration models.

From a prediction model (A, B at the track's fastening stiffness and spacing, eq. 1) and the
wheel loads of a train — static (half the axle load of every axle) or the dynamic
wheel–rail forces of a simulation — the load history of a fastening (or a row of them) is

    RSL_i(t) = Σ_j P_j(t) · γ((x_j(t) − x_i)/a)

which is the excitation a 2.5D FE/BE model of a tunnel or the ground wants in place of rail
and fastenings (Liu et al. 2021 §1).
"""

from __future__ import annotations

import numpy as np
import xarray as xr

from railseat.errors import InputError
from railseat.io import RESULT_FORMAT_VERSION, RSL_TITLE
from railseat.lsr.fit import lsr_function
from railseat.lsr.superpose import superpose_rsl

__all__ = ["MIN_STEPS_PER_BAY", "STATIC_WHEEL_LOADS", "rsl_history", "wheel_loads_from_simulation",
           "wheel_loads_over_zone"]

#: What the ``wheel_loads`` attribute of a history with static wheel loads says.
STATIC_WHEEL_LOADS = "static: half the axle load of every axle"

#: Fewest time steps of a history per fastening spacing travelled: the LSR peak
#: (width ≈ a/√(2B) ≈ a) is then sampled to better than 1 % of its height.
MIN_STEPS_PER_BAY = 10


def wheel_loads_from_simulation(result: xr.Dataset) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(time [s], wheel offsets [m], wheel–rail forces [N] (n_t, n_w)) of a simulation."""
    t = np.asarray(result["time"].values, float)
    off = np.asarray(result["wheel_offset"].values, float)
    P = np.asarray(result["wheel_rail_force"].values, float)
    return t - t[0], off, P


def wheel_loads_over_zone(result: xr.Dataset, n_fastenings: int = 1, margin: float = 3.0
                          ) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
    """The wheel–rail forces of a simulation while its wheels pass its measured zone.

    As :func:`wheel_loads_from_simulation`, cut to the part of the run from the front wheel
    ``margin``·a before the first measured fastening until the last wheel is ``margin``·a
    past the ``n_fastenings``-th (after the irregularity's ramp-in, where the forces are the
    run's own and not a transient), with the time from 0 at the cut's start. Returns
    (time [s], wheel offsets [m], wheel–rail forces [N] (n_t, n_w), start): ``start`` is
    how many spacings the front wheel is before the first measured fastening at time 0;
    ``rsl_history(..., time=time, margin=start)`` puts every wheel where it was in the
    simulation (fastening 0 of the history is the first measured fastening)."""
    t, off, P = wheel_loads_from_simulation(result)
    a = float(result.attrs["fastening_spacing"])
    zone = [int(result.attrs["zone_first_fastening"]), int(result.attrs["zone_last_fastening"])]
    if int(n_fastenings) != n_fastenings or not 1 <= n_fastenings <= zone[1] - zone[0] + 1:
        raise InputError(f"n_fastenings must be 1…{zone[1] - zone[0] + 1} (the measured "
                         f"fastenings of the simulation), got {n_fastenings}")
    x_first = zone[0] * a
    x_last = x_first + (n_fastenings - 1) * a
    xw = np.asarray(result["wheel_position"].values, float)
    front, rear = xw[:, int(np.argmax(off))], xw[:, int(np.argmin(off))]
    i0 = int(np.searchsorted(front, x_first - margin * a))
    i1 = int(np.searchsorted(rear, x_last + margin * a))
    if i0 == 0 or i1 >= t.size:
        raise InputError(f"the simulation does not cover the passage of its wheels over "
                         f"fastenings {zone[0]}…{zone[0] + n_fastenings - 1} with {margin:g} "
                         "spacings either side")
    start = (x_first - front[i0]) / a
    return t[i0:i1 + 1] - t[i0], off, P[i0:i1 + 1], float(start)


def rsl_history(A: float, B: float, spacing: float, wheel_offsets, speed: float,
                wheel_loads, time=None, n_fastenings: int = 1, dt: float = 1e-3,
                margin: float = 3.0) -> xr.Dataset:
    """Rail seat load histories of ``n_fastenings`` consecutive fastenings.

    Parameters
    ----------
    A, B : float
        LSR function coefficients (eq. 1).
    spacing : float
        Fastening spacing a [m].
    wheel_offsets : array_like
        Wheel positions relative to the front wheel (0, negative behind) [m].
    speed : float
        Train speed [m/s].
    wheel_loads : array_like
        Static wheel loads (n_w,) [N], or dynamic ones (n_t, n_w) on ``time``.
    time : array_like, optional
        Time of dynamic wheel loads [s]; for static loads a time axis is made with step
        ``dt`` from the front wheel ``margin``·a before fastening 0 until the last wheel is
        ``margin``·a past the last fastening.
    """
    from railseat.units import quantity, to_si

    # the units rule and the CLI's checks hold for the Python call too
    speed = quantity("speed", speed)
    spacing = quantity("fastening_spacing", spacing)
    if time is None:
        dt = to_si(dt, "time", name="dt")
    for name, v in (("A", A), ("B", B)):
        if isinstance(v, bool) or not np.isfinite(float(v)):
            raise InputError(f"rsl_history: {name} must be a finite number, got {v!r}")
    if not float(B) > 0:
        raise InputError(f"rsl_history: B = {B!r} must be > 0 (a curve that decays with "
                         "distance; B ≤ 0 grows without bound)")
    off = np.asarray(wheel_offsets, float)
    if off.size == 0 or not np.all(np.isfinite(off)) or np.any(off > 0):
        raise InputError("rsl_history: wheel_offsets must be finite and ≤ 0 m (0 for the "
                         "front wheel, negative behind it)")
    if not np.all(np.isfinite(np.asarray(wheel_loads, float))) or \
            np.any(np.asarray(wheel_loads, float) < 0):
        raise InputError("rsl_history: wheel_loads must be finite and ≥ 0 N")
    if int(n_fastenings) != n_fastenings or n_fastenings < 1:
        raise InputError(f"n_fastenings must be an integer ≥ 1, got {n_fastenings}")
    dt_max = spacing / (MIN_STEPS_PER_BAY * speed)
    if time is None and not 0 < dt <= dt_max:
        raise InputError(
            f"dt = {dt:g} s: the history must sample the passage of a wheel over one "
            f"fastening spacing ({spacing:g} m at {speed:g} m/s) in at least "
            f"{MIN_STEPS_PER_BAY} steps; use 0 < dt ≤ {dt_max:.3g} s")
    P = np.asarray(wheel_loads, float)
    xf = spacing * np.arange(n_fastenings)
    span = -off.min()
    if P.ndim == 1:
        if P.size != off.size:
            raise ValueError(f"{P.size} wheel loads for {off.size} wheels")
        x_start = -margin * spacing
        duration = (xf[-1] + margin * spacing + span - x_start) / speed
        t = np.arange(0.0, duration + 0.5 * dt, dt)
    else:
        if time is None or P.shape != (np.size(time), off.size):
            raise ValueError("dynamic wheel loads need a time axis of matching length and "
                             "one column per wheel")
        t = np.asarray(time, float)
        x_start = -margin * spacing
    xw = x_start + speed * t[:, None] + off[None, :]
    R = superpose_rsl(lambda x: lsr_function(x, A, B), xw, xf, spacing, P)
    return xr.Dataset(
        {"rail_seat_load": (("time", "fastening"), R, {"units": "N",
                                                       "long_name": "rail seat load"}),
         "wheel_position": (("time", "wheel"), xw, {"units": "m",
                                                    "long_name": "wheel position"})},
        coords={"time": ("time", t, {"units": "s"}), "fastening": np.arange(n_fastenings),
                "fastening_x": ("fastening", xf, {"units": "m"}),
                "wheel": np.arange(off.size), "wheel_offset": ("wheel", off, {"units": "m"})},
        attrs={"title": RSL_TITLE, "Conventions": "CF-1.8",
               "result_format_version": RESULT_FORMAT_VERSION, "A": A, "B": B,
               "spacing": spacing, "speed": speed, "fastening_spacing": spacing,
               "lsr_function": "exp(A - B x^2) * 1 %",
               "wheel_loads": "dynamic" if P.ndim == 2 else STATIC_WHEEL_LOADS})
