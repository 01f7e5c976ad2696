"""Rail seat load time histories for tunnel and ground-vibration models.

From a prediction model (A, B at the track's fastening stiffness and spacing, eq. 1) and the
wheel loads of a train — static (half the axle load of every axle) or the dynamic
wheel–rail forces of a simulation — the load history of a fastening (or a row of them) is

    RSL_i(t) = Σ_j P_j(t) · γ((x_j(t) − x_i)/a)

which is the excitation a 2.5D FE/BE model of a tunnel or the ground wants in place of rail
and fastenings (Liu et al. 2021 §1).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import xarray as xr

from railseat.errors import InputError
from railseat.io import RESULT_FORMAT_VERSION, RSL_TITLE
from railseat.lsr.fit import lsr_function
from railseat.lsr.superpose import superpose_rsl

__all__ = ["MATCH_TOL", "MIN_STEPS_PER_BAY", "STATIC_WHEEL_LOADS", "RailSeatLoads",
           "check_consist_speed", "check_run_matches", "check_same_wheels", "consist_history",
           "from_model", "rsl_history", "wheel_load_route", "wheel_loads_from_simulation",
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


# --------------------------------------------------------------------------- from a model
#: Relative tolerance when a simulation's speed, fastening spacing or stiffness is compared
#: with the ones a rail seat load history is asked for (``wheel_loads`` of a run).
MATCH_TOL = 1e-6


def wheel_load_route(static_wheel_loads: bool, wheel_loads, dt, seed) -> str:
    """Which wheel loads a history from a model uses — "simulated" (the default), "file"
    (a simulation result's, ``wheel_loads``) or "static" — refusing options that
    contradict it (``dt`` belongs to the static route, ``seed`` to the simulated one)."""
    if static_wheel_loads and wheel_loads is not None:
        raise InputError("give --static-wheel-loads or --wheel-loads FILE, not both")
    route = "static" if static_wheel_loads else "file" if wheel_loads is not None \
        else "simulated"
    if dt is not None and route != "static":
        raise InputError(
            "--dt sets the time step of a history with static wheel loads "
            "(--static-wheel-loads); " + (
                "the simulated wheel loads keep their simulation's step (11 mm of travel, "
                "at most 0.5 ms): add --static-wheel-loads or leave --dt out"
                if route == "simulated" else
                "the wheel loads of --wheel-loads keep that run's step: leave --dt out"))
    if seed is not None and route != "simulated":
        raise InputError(f"--seed is the irregularity seed of the simulated wheel loads; "
                         f"--{'static-wheel-loads' if route == 'static' else 'wheel-loads'}"
                         " uses none: leave --seed out")
    return route


def check_run_matches(result, speed: float, spacing: float,
                      stiffness: float | None = None) -> None:
    """Refuse a simulation ``result`` whose wheel loads are used for a history at another
    ``speed`` [m/s], fastening ``spacing`` [m] or fastening ``stiffness`` [N/m] (``None``:
    the run's own) than the run's (relative tolerance :data:`MATCH_TOL`)."""
    import json

    v_sim, a_sim = float(result.attrs["speed"]), float(result.attrs["fastening_spacing"])
    if abs(speed - v_sim) > MATCH_TOL * v_sim:
        raise InputError(f"--speed {speed:g} m/s differs from the speed of the "
                         f"--wheel-loads run, {v_sim:g} m/s")
    if abs(spacing - a_sim) > MATCH_TOL * a_sim:
        raise InputError(f"fastening spacing {spacing:g} m differs from the "
                         f"spacing of the --wheel-loads run, {a_sim:g} m")
    k_sim = json.loads(result.attrs["track_parameters"])["fastening"]["stiffness"]
    k_opt = k_sim if stiffness is None else stiffness
    if abs(k_opt - k_sim) > MATCH_TOL * k_sim:
        raise InputError(f"fastening stiffness {k_opt / 1e6:g} MN/m differs from the "
                         f"track of the --wheel-loads run, {k_sim / 1e6:g} MN/m")


def check_same_wheels(result, wheel_offsets, consist: str) -> None:
    """Refuse a ``consist`` whose wheels (``wheel_offsets`` [m]) are not those of the
    simulation ``result`` (a file's vehicle path may be written otherwise)."""
    off_opt = np.asarray(wheel_offsets, float)
    off = np.asarray(result["wheel_offset"].values, float)
    if off_opt.shape != off.shape or not np.allclose(off_opt, off, rtol=0, atol=1e-9):
        raise InputError(f"--consist {consist} is not the vehicle of the "
                         f"--wheel-loads run ({result.attrs.get('vehicle', '?')}): "
                         "its wheels are elsewhere; leave --consist out")


def check_consist_speed(consist, speed: float, allow_overspeed: bool = False) -> None:
    """Refuse a ``speed`` [m/s] above the maximum operating speed of a car of ``consist``
    (a :class:`~railseat.params.Consist`) unless ``allow_overspeed``."""
    limit = consist.speed_limit()
    if limit and speed > limit[0] * (1 + 1e-9) and not allow_overspeed:
        raise InputError(f"--speed {speed * 3.6:.4g} km/h is above the maximum operating speed "
                         f"of {limit[1].name!r} in {consist.name}, {limit[0] * 3.6:.4g} km/h; "
                         "--allow-overspeed to compute it anyway")


def consist_history(A: float, B: float, spacing: float, consist: str, speed: float,
                    n_fastenings: int = 1, dt: float | None = None) -> xr.Dataset:
    """:func:`rsl_history` of the static wheel loads of ``consist`` (a consist or vehicle
    set name) at ``speed`` [m/s]; ``dt`` defaults to 1 ms, or less where a spacing
    travelled needs it (:data:`MIN_STEPS_PER_BAY` steps)."""
    from railseat.params import load_consist
    from railseat.vehicle import build_vehicle

    train = build_vehicle(load_consist(consist))
    if dt is None:
        dt = min(1e-3, spacing / (MIN_STEPS_PER_BAY * speed))
    return rsl_history(A, B, spacing, train.wheel_offsets, speed, train.static_wheel_loads(),
                       n_fastenings=n_fastenings, dt=dt)


@dataclass(frozen=True, eq=False)
class RailSeatLoads:
    """A rail seat load history with the figures it was made from (:func:`from_model`).

    ``history`` is the :func:`rsl_history` dataset (its ``wheel_loads`` attribute says
    which wheel loads); ``A``, ``B`` the LSR curve, ``spacing`` [m], ``speed`` [m/s]."""

    history: xr.Dataset
    A: float
    B: float
    spacing: float
    speed: float

    def summary(self, output=None) -> dict:
        """The history's figures as plain data (``output``: where it was written)."""
        ds = self.history
        return {"output": None if output is None else str(output), "A": self.A, "B": self.B,
                "spacing_m": self.spacing, "speed_m_per_s": self.speed,
                "wheels": int(ds.sizes["wheel"]), "duration_s": float(ds.time[-1]),
                "max_rail_seat_load_N": float(ds.rail_seat_load.values.max()),
                "wheel_loads": ds.attrs["wheel_loads"]}

    def to_frame(self):
        """The history as a table: ``time_s`` index, a column ``fastening_<i>_N`` each."""
        df = self.history.rail_seat_load.to_pandas()
        df.columns = [f"fastening_{c}_N" for c in df.columns]
        df.index.name = "time_s"
        return df

    def save(self, path) -> Path:
        """Write the history: ``.csv`` (:meth:`to_frame` with a ``wheel_loads`` column) or
        netCDF (any other suffix), atomically."""
        from railseat.export import with_wheel_loads
        from railseat.io import atomic_write_text
        from railseat.simulation import write_netcdf

        path = Path(path)
        if path.suffix.lower() == ".csv":
            atomic_write_text(path, with_wheel_loads(self.to_frame(),
                                                     self.history.attrs["wheel_loads"]).to_csv())
        else:
            write_netcdf(self.history, path)
        return path


def _default_simulate(cfg, label: str):
    from railseat.simulation import simulate

    return simulate(cfg)


def _simulated_loads(model, model_name: str, values: dict, consist: str, track, speed: float,
                     seed: int, n_fastenings: int, allow_overspeed: bool, simulate, warn):
    """The wheel–rail forces of ``consist`` simulated at ``speed`` on the model's track
    (``track``, else the one it was built for) with the model's factor values as track
    overrides, over the passage of ``n_fastenings`` fastenings: (time, wheel offsets,
    forces, start margin, spacing, statement for the ``wheel_loads`` attribute)."""
    from railseat.params import validate
    from railseat.simulation import RunConfig, result_summary
    from railseat.study.parameters import PARAMETERS, apply

    track_set = track or model.built_for()["track"]
    if track_set is None:
        raise InputError(f"prediction model {model_name!r} does not say which track it was "
                         "built on, so its wheel loads cannot be simulated: pass --track TRACK "
                         "(the track set to simulate on), or --wheel-loads RESULT.nc (a "
                         "simulation's wheel–rail forces), or --static-wheel-loads")
    cfg = validate(RunConfig, {"vehicle": consist, "track": track_set,
                               "speed": f"{speed!r} m/s", "seed": seed,
                               "n_measured": n_fastenings, "allow_overspeed": allow_overspeed},
                   "rsl")
    for name, value in values.items():  # the model's factors (k_f, a, …) are the track's
        if name in PARAMETERS and name != "speed":
            cfg = apply(cfg, name, value)
    sim = simulate(cfg, f"simulating the wheel loads ({consist}, {speed * 3.6:g} km/h)")
    for w in result_summary(sim)["warnings"]:
        warn(w)
    t, off, P, start = wheel_loads_over_zone(sim, n_fastenings)
    tr = cfg.track_set()
    given = [f"{name} = {value:g}" for name, value in sorted(values.items())
             if name in PARAMETERS and name not in ("speed", "fastening_stiffness",
                                                    "fastening_spacing")]
    statement = ("dynamic: simulated wheel–rail forces ("
                 + ", ".join([consist, f"{speed * 3.6:g} km/h", str(track_set),
                              f"k_f {tr.fastening.stiffness / 1e6:g} MN/m",
                              f"a {tr.fastening.spacing:g} m", *given, f"seed {seed}"]) + ")")
    return t, off, P, start, tr.fastening.spacing, statement


def from_model(model, A: float, B: float, values: dict, *, model_name: str = "",
               route: str = "simulated", consist: str | None = None,
               speed: float | None = None, track: str | None = None, wheel_loads=None,
               seed: int | None = None, n_fastenings: int = 1, dt=None,
               allow_overspeed: bool = False, simulate=None, warn=None) -> RailSeatLoads:
    """The rail seat load history of ``n_fastenings`` fastenings under a whole train, from
    the LSR curve ``A``, ``B`` of a prediction ``model`` at its factor ``values`` [SI].

    ``route`` (:func:`wheel_load_route`) picks the wheel loads: "simulated" — the dynamic
    wheel–rail forces of ``consist`` (default a-type-6car) simulated at ``speed`` [m/s,
    default 80 km/h] on ``track`` (default the model's own) with irregularity ``seed``
    (default 0), by ``simulate(config, label)`` (default
    :func:`railseat.simulation.simulate`); "file" — those of the simulation result at
    ``wheel_loads`` (a path), checked against the speed, spacing, stiffness and consist;
    "static" — half the axle load of every axle, time step ``dt`` (default 1 ms).
    ``warn(message)`` hears what is worth a warning (default :func:`warnings.warn`)."""
    from railseat.params import load_consist, load_track
    from railseat.units import quantity, to_si
    from railseat.vehicle import build_vehicle

    if warn is None:
        import warnings

        def warn(message):
            warnings.warn(message, stacklevel=3)
    simulate = simulate or _default_simulate
    A, B = float(A), float(B)

    def track_spacing():
        return values.get("fastening_spacing") or load_track(track).fastening.spacing

    if route == "file":
        from railseat.io import open_result
        from railseat.result_checks import check_simulation_result

        sim = open_result(wheel_loads, "--wheel-loads")
        check_simulation_result(sim, f"--wheel-loads {wheel_loads}")
        if int(sim.attrs.get("lost_contact_wheel_steps", 0)):
            warn(f"--wheel-loads {wheel_loads}: the run lost wheel–rail contact in "
                 f"{100 * float(sim.attrs.get('lost_contact_fraction', 0)):.2g} % of its "
                 "wheel-steps; its wheel loads are beyond what a rail seat load rests on")
        spacing = track_spacing()
        v_sim = float(sim.attrs["speed"])
        v = v_sim if speed is None else float(speed)
        check_run_matches(sim, v, spacing, values.get("fastening_stiffness"))
        v_built = model.built_for()["speed_m_per_s"]
        if v_built and "speed" not in {f.name for f in model.factors} \
                and abs(v_sim - v_built) > 0.01 * v_built:
            warn(f"--wheel-loads {wheel_loads} ran at {v_sim * 3.6:.0f} km/h; model "
                 f"{model_name!r} was built at {v_built * 3.6:.0f} km/h and has no speed "
                 "factor: its LSR curve is the one of that speed")
        t, off, P = wheel_loads_from_simulation(sim)
        if consist is not None:
            check_same_wheels(sim, build_vehicle(load_consist(consist)).wheel_offsets, consist)
        ds = rsl_history(A, B, spacing, off, v, P, time=t, n_fastenings=n_fastenings)
        ds.attrs["wheel_loads"] = f"dynamic: from {wheel_loads}"
    elif route == "simulated":
        v = quantity("speed", "80 km/h") if speed is None else float(speed)
        t, off, P, start, spacing, statement = _simulated_loads(
            model, model_name, values, consist or "a-type-6car", track, v,
            0 if seed is None else seed, n_fastenings, allow_overspeed, simulate, warn)
        ds = rsl_history(A, B, spacing, off, v, P, time=t, n_fastenings=n_fastenings,
                         margin=start)
        ds.attrs["wheel_loads"] = statement
    elif route == "static":
        spacing = track_spacing()
        v = quantity("speed", "80 km/h") if speed is None else float(speed)
        step = to_si(dt if dt is not None else "1 ms", "time", name="--dt")
        cars = load_consist(consist or "a-type-6car")
        check_consist_speed(cars, v, allow_overspeed)
        veh = build_vehicle(cars)
        ds = rsl_history(A, B, spacing, veh.wheel_offsets, v, veh.static_wheel_loads(),
                         n_fastenings=n_fastenings, dt=step)
        ds.attrs["wheel_loads"] = STATIC_WHEEL_LOADS
    else:
        raise InputError(f"route {route!r}: one of simulated, file, static")
    return RailSeatLoads(ds, A, B, spacing, v)
