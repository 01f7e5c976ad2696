"""Run configuration and the vertical vehicle–track simulation (moving loading method).

``simulate(config) -> xarray.Dataset``; ``RunConfig`` is a pydantic model read from a TOML
run file in which every field has a default taken from the paper's reference case
(Liu et al. 2021, Table 3 condition 1: one A-type car at 80 km/h on the Shijiazhuang
monolithic track). Geometry of a run (x along the rail from its left end, the vehicle
travels towards +x):

    | margin | vehicle at rest | ramp-in | 3a | measured fastenings | 3a + … | margin |

The vehicle starts in static equilibrium with its rear wheel ``margin`` from the left end;
irregularities are ramped in over the first ``ramp_length`` of travel; the run stops when
the rear wheel is 3.5a past the last measured fastening. The self-weight of rail and bed
is not applied: fastening forces are those caused by the vehicle.

Track model (``moving_window``). By default the model is a window of track around the
vehicle that moves on with it (:class:`railseat.solver.MovingWindow`): it reaches
2 × the track's static reach × max(1, v / 25 m/s) beyond the end wheels (at least
``margin``), with an absorbing layer in its outer 30 %, so its cost does not grow with the
length run over nor with the measured zone. ``moving_window = false`` models the whole
length run over, as railseat did before 0.4; its ends are only ``margin`` from the
vehicle at the start and the end of the run, which near them costs up to 3e-4 of the
wheel load in the contact force at 80 km/h on the paper's track and 1.3e-3 at 120 km/h
(against a 46 m margin; the window: below 6e-5, tests/test_moving_window.py).
"""

from __future__ import annotations

import copy
import functools
import json
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, fields
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any, Literal

import numpy as np
from pydantic import BeforeValidator, Field, ModelWrapValidatorHandler, model_validator

from railseat import solver as S
from railseat._memo import remember
from railseat.errors import InputError
from railseat.io import (
    RESULT_FORMAT_VERSION,
    RESULT_TITLE,
    ArrayDataset,
    BandedArray,
    check_output,
    write_netcdf,
)
from railseat.irregularity import (
    SATO_A_VERIFIED_MAX,
    IrregularityComponent,
    Profile,
    generate_profile,
    sample_period,
)
from railseat.params import (
    ParameterError,
    StrictModel,
    load_consist,
    load_track,
    read_toml_file,
    resolve_path,
    validate,
)
from railseat.solver import ContactNotConverged, CoupledSystem, SimulationDiverged
from railseat.track import CooMatrix, build_track, static_reach, with_absorbing_ends
from railseat.units import QUANTITIES, axle_load_mass, to_si
from railseat.vehicle import MovingLoads, build_vehicle

if TYPE_CHECKING:
    import xarray as xr

__all__ = ["DEFAULT_IRREGULARITY", "ArrayDataset", "OutputOptions", "PreparedRun", "RUN_PARTS",
           "RunConfig", "Scenario", "SolverOptions", "TrackModelOptions", "load_run",
           "apply_settings", "parse_setting", "prepare_run", "simulate", "simulate_arrays",
           "simulate_file",
           "vehicle_of", "warm_up",
           "write_netcdf"]



def __getattr__(name: str):
    # SimulationResult is xarray's Dataset, looked up on use: this module does not import
    # xarray (a run written by `railseat simulate` never needs it)
    if name == "SimulationResult":
        import xarray as xr

        return xr.Dataset
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")

#: Default travel of the vehicle per time step [m]. The halving test (README): at 80 and
#: 120 km/h with irregularities, halving this changes the peak fastening force by < 0.2 %,
#: every fastening's peak by < 0.5 % and the fitted A and B by < 1e-4.
DEFAULT_TRAVEL_PER_STEP = 0.011
#: Fewest time steps per fastening spacing travelled that a run accepts: on the smooth
#: reference case the mean peak fastening force moves 0.2 % from 108 to 27 steps a
#: spacing (0.25 → 1 ms at 80 km/h), and 3 % at 4 steps (149 m/s with dt = 1 ms).
MIN_STEPS_PER_SPACING = 20
#: A time step must leave at least this many steps in the period of the highest frequency
#: the irregularity excites, v/λ_min (λ_min its shortest wavelength): HHT-α's period error
#: is then ≈ (2π/8)²/12 ≈ 5 % at that frequency and less below it. The default step (11 mm
#: of travel) leaves 9.1 at the default Sato band's 0.1 m, and shortens itself where a
#: shorter band is given.
MIN_STEPS_PER_WAVELENGTH = 8
#: The stored history (every ``output_every``-th step) keeps at least this many samples per
#: fastening spacing travelled, as ``rsl`` demands of its step.
MIN_SAMPLES_PER_SPACING = 10
#: Moving loads spread over more than this [m] are refused (a train of loads 1 km long).
MAX_LOAD_SPREAD = 1000.0

DEFAULT_IRREGULARITY = (
    IrregularityComponent(spectrum="fra", track_class=6),
    IrregularityComponent(spectrum="sato", A=4.15e-8, wavelength_min=0.1, wavelength_max=1.0),
)


@functools.lru_cache(maxsize=32)
def _critical_speed(track_json: str) -> float:
    """The critical speed [m/s] of a track (by its canonical JSON: cached, a run's config is
    validated many times in a study)."""
    from railseat.params import Track
    from railseat.support import critical_speed_estimate

    return critical_speed_estimate(Track.model_validate_json(track_json))


@functools.lru_cache(maxsize=32)
def _critical_speed_lower(track_json: str) -> float:
    """:func:`railseat.support.critical_speed_lower_estimate` of a track [m/s] by its
    canonical JSON (a result's ``track_parameters``)."""
    from railseat.params import Track
    from railseat.support import critical_speed_lower_estimate

    return critical_speed_lower_estimate(Track.model_validate(json.loads(track_json)))


def _check_resolution(per: float, least: int, what: str, unit: str, case: str,
                      remedy: str) -> None:
    """Refuse ``what`` when it leaves fewer than ``least`` ``unit`` (``per`` of them, for
    ``case``); ``remedy`` says what to give instead."""
    if per < least:
        sep = " " if remedy.startswith("to ") else ": "
        raise ValueError(f"{what}: {per:.1f} {unit} ({case}); at least {least} are "
                         f"needed{sep}{remedy}")


def _q(quantity: str, name: str):
    """Field validator: a bare SI number or "number unit", plausible for ``quantity``."""
    return BeforeValidator(lambda v: to_si(v, plausible=QUANTITIES[quantity], name=name))


def _q_or_none(quantity: str, name: str):
    return BeforeValidator(lambda v: None if v is None else
                           to_si(v, plausible=QUANTITIES[quantity], name=name))


def _q_tuple(quantity: str, name: str):
    def convert(v):
        if isinstance(v, str | bool) or not isinstance(v, list | tuple):
            raise ValueError(f"{name}: expected a list of values, got {v!r}")
        return tuple(to_si(x, plausible=QUANTITIES[quantity], name=name) for x in v)

    return BeforeValidator(convert)


#: The default rail mesh: COARSE_MESH_ELEMENTS_PER_BAY elements a bay where the run's Sato
#: roughness A (summed over its Sato components) is at most COARSE_MESH_MAX_SATO_A
#: [m²·(rad/m)²], else FINE_MESH_ELEMENTS_PER_BAY. Chosen by the convergence study in
#: tests/test_simulation.py (each measured fastening's peak force against a/32, FRA class 6
#: beneath, seeds 0–3): a/4 within 0.77–1.00 % at A = 4.15e-8 (the default), 0.86–1.09 %
#: at 1e-7, 1.01–1.23 % at 2e-7, up to 1.65 % at 1e-6 and 2.33 % at 2e-6; a/8 within 0.88 %
#: at every A up to 2e-6 (the most a Sato component may have: 4× the top of the published
#: range). Rougher rail excites more of the high frequencies a coarse mesh misses.
COARSE_MESH_ELEMENTS_PER_BAY = 4
FINE_MESH_ELEMENTS_PER_BAY = 8
COARSE_MESH_MAX_SATO_A = 5e-8


class RunConfig(StrictModel):
    """One simulation run. A bare number is SI; a string may carry its unit
    (``speed = "80 km/h"``). Every field has the paper's reference-case default."""

    vehicle: str = Field("a-type-1car", description="consist or vehicle set (name or TOML "
                         "file), or 'moving-loads'")
    moving_loads: Annotated[tuple[float, ...], _q_tuple("moving_load", "moving_loads")] = Field(
        (72.6e3,), min_length=1, description="moving-loads: force of each load [N]")
    moving_load_offsets: Annotated[tuple[float, ...], BeforeValidator(
        lambda v: tuple(to_si(x, "length", name="moving_load_offsets") for x in v)
        if isinstance(v, list | tuple) else v)] = Field(
        (0.0,), min_length=1, description="moving-loads: offsets behind the first load "
        "(≤ 0) [m]")
    axle_load: Annotated[float | None, BeforeValidator(
        lambda v: None if v is None else axle_load_mass(v))] = Field(
        None, description="static axle load [kg]: a mass ('16 t') or its weight ('157 kN'); "
        "every rigid-body mass of the vehicle is scaled to it (default: the vehicle's own)")
    mass_factor: float = Field(1.0, gt=0.1, lt=10, description="every rigid-body mass × "
                               "factor [-] (prefer axle_load)")
    vehicle_overrides: dict[str, Any] = Field(
        default_factory=dict, description="changes of every car's vehicle parameters, e.g. "
        "{primary_stiffness = '1 MN/m'} (checked like a vehicle file)")
    track: str = Field("shijiazhuang-line1-monolithic", description="track set (name or TOML)")
    track_overrides: dict[str, Any] = Field(default_factory=dict,
                                            description="nested changes of the track set")
    speed: Annotated[float, _q("speed", "speed")] = Field(
        80 / 3.6, gt=0, description="train speed [m/s]; plausible "
        f"{QUANTITIES['speed'].describe()}", json_schema_extra={"quantity": "speed"})
    dt: Annotated[float | None, _q_or_none("dt", "dt")] = Field(
        None, gt=0, description="time step [s]; default "
                             "(None): the vehicle advances 11 mm a step, at most 0.5 ms "
                             "(0.495 ms at 80 km/h), justified by the halving test, and "
                             f"{MIN_STEPS_PER_WAVELENGTH} steps in the period of the "
                             "irregularity's shortest wavelength; a given dt must leave ≥ "
                             f"{MIN_STEPS_PER_SPACING} steps per fastening spacing travelled and"
                             f" ≥ {MIN_STEPS_PER_WAVELENGTH} per shortest wavelength")
    alpha: float = Field(-0.05, ge=-1 / 3, le=0, description="HHT-α parameter [-]")
    irregularity: tuple[IrregularityComponent, ...] = Field(
        DEFAULT_IRREGULARITY, description="irregularity components; empty = smooth track")
    seed: int = Field(0, ge=0, description="root seed of the irregularity")
    ramp_length: Annotated[float, _q("length", "ramp_length")] = Field(
        5.0, ge=0, description="irregularity ramp-in length [m]")
    n_measured: int = Field(10, ge=1, le=100_000, description="number of measured "
                            "fastenings (the moving window's cost does not grow with it; "
                            "the stored histories do: see MAX_OUTPUT_BYTES)")
    measure_all: bool = Field(False, description="store every fastening of the model, not "
                              "only the measurement zone")
    margin: Annotated[float, _q("length", "margin")] = Field(
        10.0, ge=3, description="track beyond the vehicle at each end [m]: where the vehicle "
        "starts; with the moving window, the least track it models beyond the end wheels "
        "(it sizes itself from the track and speed, usually further)")
    elements_per_bay: int | None = Field(
        None, ge=1, le=32, description="rail elements per bay; default (None): "
        f"{COARSE_MESH_ELEMENTS_PER_BAY}, or {FINE_MESH_ELEMENTS_PER_BAY} where the Sato "
        f"roughness A exceeds {COARSE_MESH_MAX_SATO_A:g} (the mesh converged to 1 % of each "
        "fastening's peak force over Sato's range)")
    moving_window: bool = Field(True, description="model only the track around the vehicle "
                                "(sized from the track's static reach and the speed, at "
                                "least margin beyond each end wheel) and move it along with "
                                "the vehicle; false: model the whole length run over")
    rail_model: Literal["timoshenko", "rayleigh", "euler"] = Field(
        "timoshenko", description="rail beam: Timoshenko (shear and rotary inertia), Rayleigh "
        "(Euler–Bernoulli bending with rotary inertia) or pure Euler–Bernoulli")
    contact_profile: Literal["conical", "worn"] = Field(
        "conical", description="wheel profile of the Hertz constant: 'conical' "
        "G = 4.57 R^-0.149 1e-8, 'worn' G = 3.86 R^-0.115 1e-8 [m/N^(2/3)]")
    output_every: int = Field(1, ge=1, description="store every n-th step")
    chunk_steps: int = Field(2000, ge=1, description="steps between progress updates")
    allow_overspeed: bool = Field(
        False, description="run above the vehicle's max_operating_speed or at or above the "
        "track's critical speed (refused otherwise: a bare speed = 80 is 288 km/h)")

    @model_validator(mode="wrap")
    @classmethod
    def _speed_limits(cls, data: Any, handler: ModelWrapValidatorHandler) -> RunConfig:
        """The speed limits, checked once the fields are valid; wrapped so that it sees
        whether the speed was given as a bare number (the commonest slip)."""
        bare = isinstance(data, dict) and isinstance(data.get("speed"), int | float) \
            and not isinstance(data.get("speed"), bool)
        self = handler(data)
        self._check_speed(bare)
        return self

    @model_validator(mode="after")
    def _resolve(self):
        """The track (with its overrides) and the vehicle must load: checked here, so that
        a bad value is named with the run file, before any work starts."""
        self.track_set()
        if self.vehicle != "moving-loads":
            self.consist()
            if self.axle_load is not None and self.mass_factor != 1.0:
                raise ValueError("give axle_load or mass_factor, not both")
            defaults = {n: type(self).model_fields[n].default
                        for n in ("moving_loads", "moving_load_offsets")}
            given = [n for n, d in defaults.items() if getattr(self, n) != d]
            if given:  # used or refused: they belong to vehicle = 'moving-loads'
                raise ValueError(f"{', '.join(given)}: used only with vehicle = "
                                 f"'moving-loads', not with {self.vehicle!r}")
        elif self.vehicle_overrides:
            raise ValueError("vehicle_overrides: the 'moving-loads' vehicle has no vehicle "
                             "parameters")
        elif unused := [n for n in ("irregularity", "seed", "contact_profile")
                        if getattr(self, n) != type(self).model_fields[n].default
                        and not (n == "irregularity" and not self.irregularity)]:
            raise ValueError(f"{', '.join(unused)}: the 'moving-loads' vehicle is massless "
                             "constant forces without wheel–rail contact, which they would "
                             "act through; use a vehicle (or leave them out)")
        elif self.axle_load is not None or self.mass_factor != 1.0:
            raise ValueError("axle_load, mass_factor: the 'moving-loads' vehicle has no "
                             "masses; give the forces in moving_loads")
        a = self.track_set().fastening.spacing
        v = self.speed * 3.6
        if self.dt is not None:
            _check_resolution(
                a / (self.speed * self.dt), MIN_STEPS_PER_SPACING,
                f"dt = {self.dt * 1e3:g} ms", "time steps per fastening spacing",
                f"{a:g} m at {v:.4g} km/h", "to resolve the passage of a wheel over a "
                f"fastening: use dt ≤ {a / (MIN_STEPS_PER_SPACING * self.speed) * 1e3:.3g} ms,"
                " or leave dt out (the default: 11 mm of travel a step)")
        lam = self.shortest_wavelength
        total_A = self.sato_roughness
        if total_A > SATO_A_VERIFIED_MAX:
            raise ValueError(
                f"irregularity: the Sato components' A × scale add up to {total_A:.3g} "
                f"m²·(rad/m)², beyond {SATO_A_VERIFIED_MAX:.3g} (4× the top of the published "
                "4.15e-8 … 5e-7), where railseat's rail mesh is not verified")
        if self.dt is not None and lam is not None:
            _check_resolution(
                lam / (self.speed * self.dt), MIN_STEPS_PER_WAVELENGTH,
                f"dt = {self.dt * 1e3:g} ms",
                "time steps per period of the highest frequency the irregularity excites",
                f"{self.speed / lam:.4g} Hz: its shortest wavelength {lam:g} m at {v:.4g} km/h",
                f"use dt ≤ {lam / (MIN_STEPS_PER_WAVELENGTH * self.speed) * 1e3:.3g} ms, or "
                "leave dt out")
        if self.output_every > 1:
            travel = self.speed * self.time_step
            _check_resolution(
                a / (travel * self.output_every), MIN_SAMPLES_PER_SPACING,
                f"output_every = {self.output_every}", "stored samples per fastening spacing",
                f"{a:g} m at {v:.4g} km/h", "to keep a rail seat load's peak and its "
                "spectrum: use output_every ≤ "
                f"{max(1, int(a / (travel * MIN_SAMPLES_PER_SPACING)))}")
        if self.vehicle == "moving-loads" and min(self.moving_load_offsets) < -MAX_LOAD_SPREAD:
            raise ValueError(f"moving_load_offsets: {min(self.moving_load_offsets):g} m behind "
                             f"the first load is more than {MAX_LOAD_SPREAD:g} m (a value in mm "
                             "written as m?)")
        if self.vehicle == "moving-loads" and len(self.moving_loads) != len(
                self.moving_load_offsets):
            raise ValueError(f"moving_loads ({len(self.moving_loads)}) and "
                             f"moving_load_offsets ({len(self.moving_load_offsets)}) must have "
                             "one entry per load")
        return self

    def _check_speed(self, bare: bool = False) -> None:
        """The speed against each car's maximum operating speed and the track's critical
        speed (:func:`railseat.support.critical_speed`), unless ``allow_overspeed``."""
        if self.allow_overspeed:
            return
        kmh = self.speed * 3.6
        limit = None if self.vehicle == "moving-loads" else self.consist().speed_limit()
        if limit is not None:
            vmax, car = limit
            if self.speed > vmax * (1 + 1e-9):
                src = f" ({car.max_operating_speed_source})" \
                    if car.max_operating_speed_source else ""
                slip = (f" A bare number is m/s: if {self.speed:g} was meant in km/h, "
                        f"write speed = \"{self.speed:g} km/h\".") \
                    if bare and self.speed <= vmax * 3.6 \
                    and abs(self.speed - round(self.speed, 1)) < 1e-9 else ""
                raise ValueError(
                    f"speed = {kmh:.4g} km/h ({self.speed:.4g} m/s) is above the maximum "
                    f"operating speed of {car.name!r}, {vmax * 3.6:.4g} km/h{src}.{slip} "
                    "Set allow_overspeed = true (--set allow_overspeed=true; "
                    "--allow-overspeed on design-load, dynamic-factors and rsl) to run "
                    "above it")
        vcr = _critical_speed(self.track_set().content_key)
        if self.speed >= vcr:
            raise ValueError(
                f"speed = {kmh:.4g} km/h is at or above this track's critical speed "
                f"{vcr * 3.6:.4g} km/h (railseat.support.critical_speed): near it a moving "
                "load's response has no steady bound and the moving window does not hold; set "
                "allow_overspeed = true (--set allow_overspeed=true; --allow-overspeed on "
                "design-load, dynamic-factors and rsl) to run it anyway")

    @property
    def shortest_wavelength(self) -> float | None:
        """The shortest wavelength of the irregularity [m] (None: a smooth track, or only
        measured profiles without a stated ``wavelength_min``)."""
        lams = [c.band()[0] for c in self.irregularity]
        lams = [x for x in lams if x > 0]
        return min(lams) if lams else None

    def track_set(self):
        """The run's track parameter set with ``track_overrides`` applied."""
        return load_track(self.track, **self.track_overrides)

    def consist(self):
        """The consist of the run with ``vehicle_overrides`` applied to every car (the axle
        load scaling is applied when the vehicle model is built)."""
        consist = load_consist(self.vehicle)
        if not self.vehicle_overrides:
            return consist
        return consist.replace(cars=[c.replace(**self.vehicle_overrides)
                                     for c in consist.cars])

    def to_json(self) -> str:
        """The configuration as canonical JSON (stored in every result)."""
        return self.model_dump_json()

    # The run described in four parts, as PyBaMM separates model, parameters and solver:
    # the run file stays flat; every field belongs to exactly one part (RUN_PARTS).
    @property
    def scenario(self) -> Scenario:
        """What runs over the track: vehicle or loads, axle load, speed, irregularity."""
        return Scenario(**{k: getattr(self, k) for k in RUN_PARTS["scenario"]})

    @property
    def track_model(self) -> TrackModelOptions:
        """The track and how it is discretised (its layers come from the track set; the
        rail mesh resolved, :attr:`rail_elements_per_bay`)."""
        return TrackModelOptions(**{k: getattr(self, k) for k in RUN_PARTS["track_model"]},
                                 rail_elements_per_bay=self.rail_elements_per_bay)

    @property
    def rail_elements_per_bay(self) -> int:
        """The rail elements per bay used: ``elements_per_bay``, or the default mesh for the
        run's short-wave roughness (:data:`COARSE_MESH_MAX_SATO_A`; a measured profile's
        roughness is not known here: the coarse mesh)."""
        if self.elements_per_bay is not None:
            return self.elements_per_bay
        return (FINE_MESH_ELEMENTS_PER_BAY if self.sato_roughness > COARSE_MESH_MAX_SATO_A
                else COARSE_MESH_ELEMENTS_PER_BAY)

    @property
    def sato_roughness(self) -> float:
        """The Sato roughness the run's irregularity puts on the rail: A × scale summed over
        its Sato components [m²·(rad/m)²] (0: none)."""
        return sum(c.sato_A for c in self.irregularity)

    @property
    def solver(self) -> SolverOptions:
        """The time integration: step (resolved), HHT-α, chunking."""
        return SolverOptions(**{k: getattr(self, k) for k in RUN_PARTS["solver"]},
                             time_step=self.time_step)

    @property
    def outputs(self) -> OutputOptions:
        """What is stored: the measured fastenings, every n-th step."""
        return OutputOptions(**{k: getattr(self, k) for k in RUN_PARTS["outputs"]})

    @classmethod
    def from_parts(cls, scenario: Scenario | None = None,
                   track_model: TrackModelOptions | None = None,
                   solver: SolverOptions | None = None,
                   outputs: OutputOptions | None = None) -> RunConfig:
        """A run from its parts (each defaults to the reference case's), validated."""
        data: dict = {}
        for part in (scenario, track_model, solver, outputs):
            if part is not None:
                data.update({k: v for k, v in vars(part).items() if k not in RESOLVED})
        return validate(cls, data, "run configuration")

    @property
    def time_step(self) -> float:
        """The time step used [s]: ``dt``, or 11 mm of travel capped at 0.5 ms."""
        if self.dt is not None:
            return self.dt
        step = min(DEFAULT_TRAVEL_PER_STEP / self.speed, 5e-4)
        lam = self.shortest_wavelength
        if lam is not None:  # a band shorter than the default's: the step follows it
            step = min(step, lam / (MIN_STEPS_PER_WAVELENGTH * self.speed))
        return step


@dataclass(frozen=True)
class Scenario:
    """What runs over the track (part of a :class:`RunConfig`; SI)."""

    vehicle: str
    vehicle_overrides: dict
    moving_loads: tuple
    moving_load_offsets: tuple
    axle_load: float | None
    mass_factor: float
    speed: float
    allow_overspeed: bool
    irregularity: tuple
    seed: int
    ramp_length: float
    contact_profile: str


@dataclass(frozen=True)
class TrackModelOptions:
    """The track set and its discretisation (part of a :class:`RunConfig`);
    ``rail_elements_per_bay`` is resolved (:attr:`RunConfig.rail_elements_per_bay`)."""

    track: str
    track_overrides: dict
    elements_per_bay: int | None
    rail_model: str
    margin: float
    moving_window: bool
    rail_elements_per_bay: int


@dataclass(frozen=True)
class SolverOptions:
    """The time integration (part of a :class:`RunConfig`); ``time_step`` is resolved."""

    dt: float | None
    alpha: float
    chunk_steps: int
    time_step: float


@dataclass(frozen=True)
class OutputOptions:
    """What a run stores (part of a :class:`RunConfig`)."""

    n_measured: int
    measure_all: bool
    output_every: int


#: Which part of a run each run-file key belongs to (the fields of the part classes;
#: ``SolverOptions.time_step`` is derived, not a key).
#: The run file's keys of each part (the parts' resolved values, time_step and
#: rail_elements_per_bay, are not keys).
RESOLVED = ("time_step", "rail_elements_per_bay")
RUN_PARTS = {name: tuple(f.name for f in fields(cls) if f.name not in RESOLVED)
             for name, cls in (("scenario", Scenario), ("track_model", TrackModelOptions),
                               ("solver", SolverOptions), ("outputs", OutputOptions))}


def load_run(path: str | Path | None = None, settings: Sequence[str] = (),
             **overrides) -> RunConfig:
    """Read a run file (TOML); missing fields take the paper's reference-case defaults.
    ``settings``: ``KEY=VALUE`` changes on top (:func:`apply_settings`)."""
    data = read_toml_file(path, "run file")
    if path is not None:
        data = resolve_run_paths(data, Path(path).resolve().parent)
    data.update(overrides)
    data = apply_settings(data, settings)
    where = f"run file {path}" if path else "run configuration"
    return validate(RunConfig, data, where + (" with --set" if settings else ""))


def parse_setting(text: str, where: str = "--set") -> tuple[list[str], Any]:
    """``KEY=VALUE`` → (the key's dotted path, the value): the value is read as TOML
    (``"10 MN/m"``, ``0.6``, ``true``, ``[1, 2]``), or taken as text where it is not TOML
    (``10 MN/m`` unquoted)."""
    import tomllib

    key, sep, value = text.partition("=")
    path = [k.strip() for k in key.split(".")]
    if not sep or not all(path) or not value.strip():
        raise InputError(f"{where} {text!r}: write KEY=VALUE, e.g. "
                         "isolator.stiffness=\"10 MN/m\" or speed=\"90 km/h\"")
    try:
        v = tomllib.loads(f"v = {value.strip()}")["v"]
    except tomllib.TOMLDecodeError:
        v = value.strip()
    return path, v


def apply_settings(data: dict, settings: Sequence[str], where: str = "--set") -> dict:
    """A run table with ``KEY=VALUE`` changes: a run-file key (``speed``,
    ``track_overrides.fastening.stiffness``), a key of the track's tables
    (``isolator.stiffness``, ``fastening.spacing``: into ``track_overrides``) or of the
    vehicle (``primary_stiffness``: into ``vehicle_overrides``). Validated with the run."""
    from railseat.params import Track, Vehicle

    out = copy.deepcopy(data)
    for text in settings:
        path, value = parse_setting(text, where)
        head = path[0]
        if head in RunConfig.model_fields:
            target, keys = out, path
        elif head in Track.model_fields:
            target, keys = out.setdefault("track_overrides", {}), path
        elif head in Vehicle.model_fields and len(path) == 1:
            target, keys = out.setdefault("vehicle_overrides", {}), path
        else:
            raise InputError(f"{where} {text!r}: {'.'.join(path)!r} is not a run-file key, "
                             "a track table's key (e.g. fastening.stiffness, "
                             "isolator.stiffness) or a vehicle key (e.g. primary_stiffness)")
        for k in keys[:-1]:
            nxt = target.setdefault(k, {})
            if not isinstance(nxt, dict):
                raise InputError(f"{where} {text!r}: {k!r} is not a table")
            target = nxt
        target[keys[-1]] = value
    return out


def resolve_run_paths(data: dict, base: Path) -> dict:
    """Relative file names in a run table (``vehicle``, ``track``, irregularity ``file``)
    resolved against ``base``, the folder of the file that holds them."""
    out = dict(data)
    for key in ("vehicle", "track"):
        if isinstance(out.get(key), str):
            out[key] = resolve_path(out[key], base)
    irr = out.get("irregularity")
    if isinstance(irr, list):
        out["irregularity"] = [
            {**c, "file": resolve_path(c["file"], base)}
            if isinstance(c, dict) and isinstance(c.get("file"), str) else c for c in irr]
    return out


def vehicle_of(cfg: RunConfig):
    """The vehicle model a run simulates: its consist with every rigid-body mass scaled to
    the run's axle load (or mass factor), or its moving loads."""
    if cfg.vehicle == "moving-loads":
        return MovingLoads(tuple(cfg.moving_loads), tuple(cfg.moving_load_offsets))
    consist = cfg.consist()
    factor = cfg.mass_factor if cfg.axle_load is None else \
        cfg.axle_load / consist.cars[0].axle_load
    if factor != 1.0:
        consist = consist.replace(cars=[c.scaled_masses(factor)
                                        for c in consist.cars])
    return build_vehicle(consist)


@functools.lru_cache(maxsize=8)
def _drawn_profile(components: tuple, period: float, dx: float, seed: int):
    """:func:`railseat.irregularity.generate_profile` once per (spectra, period, grid,
    seed) in a process: the runs of a study that share a seed share its profile (common
    random numbers; ≈ 20 ms a run). Its z is read-only, so that no run changes another's."""
    p = generate_profile(list(components), period, dx=dx, seed=np.random.SeedSequence(seed))
    p.z.flags.writeable = False
    p.info["sample_rms_m"] = float(np.sqrt(np.mean(p.z ** 2)))
    return p


def run_profile(components, length: float, seed: int):
    """The irregularity profile of a run over a model of ``length`` [m].

    The grid spacing follows the shortest wavelength (λ_min/10, at most 2 cm) and the
    period :func:`railseat.irregularity.sample_period`: the whole band is drawn (no wave
    cut at the model length), and changing the track does not change the profile.
    """
    spectral = [c for c in components if c.spectrum != "csv"]
    lam_min = min((c.band()[0] for c in spectral), default=0.2)
    dx = min(lam_min / 10, 0.02)
    has_csv = any(c.spectrum == "csv" for c in components)
    period = length if has_csv else sample_period(components, length)
    if has_csv:  # a measured profile is read each time (its file may change)
        profile = generate_profile(list(components), period, dx=dx,
                                   seed=np.random.SeedSequence(seed))
    else:
        drawn = _drawn_profile(tuple(components), period, dx, int(seed))
        profile = Profile(drawn.x0, drawn.dx, drawn.z, copy.deepcopy(drawn.info))
    band_var = sum(c.spectrum_object().variance() for c in spectral)
    # the grid points x ≤ length, a prefix of the grid: the grid's x only that far (a
    # drawn profile's period is many model lengths)
    m = min(profile.z.size, max(0, int((length - profile.x0) / profile.dx)) + 2)
    x = profile.x0 + profile.dx * np.arange(m)
    inside = int(np.count_nonzero(x <= length))
    if "sample_rms_m" not in profile.info:  # a measured profile (a draw carries its own)
        profile.info["sample_rms_m"] = float(np.sqrt(np.mean(profile.z ** 2)))
    profile.info.update({
        "period_m": None if has_csv else float(profile.z.size * profile.dx),
        "band_rms_m": float(np.sqrt(band_var)),
        "model_rms_m": float(np.sqrt(np.mean(profile.z[:inside] ** 2))),
    })
    return profile


@dataclass
class PreparedRun:
    """A run set up at t = 0 (static equilibrium): models, kernel system and geometry."""

    config: RunConfig
    track: Any
    model: Any
    vehicle: Any
    system: CoupledSystem
    profile: Any
    measured: np.ndarray
    stored: np.ndarray
    x_wheel0: np.ndarray
    offsets: np.ndarray
    p0: np.ndarray
    n_steps: int
    state0: tuple

    def output_arrays(self) -> dict[str, np.ndarray]:
        """The kernel's output arrays for the whole run, zeros, a row each
        ``output_every`` steps (refused first if they would not fit: MAX_OUTPUT_BYTES):
        F the stored fastenings' forces [N], wr the rail's displacement there [m] — each
        row the band of stored fastenings the model can hold, from the stored fastening
        first[row] on (:class:`railseat.kernel.structs.Records`: every stored fastening
        where the model holds them all) —, P the contact forces [N], zv the vehicle's
        displacements [m or rad], eta the irregularity at each wheel [m]."""
        cfg = self.config
        n_out, band = self.n_steps // cfg.output_every, self.system.band_width
        nw, nv = self.offsets.size, self.system.u_v.size
        _check_output_size(n_out, band, nw, nv, cfg)
        return {"F": np.zeros((n_out, band)), "P": np.zeros((n_out, nw)),
                "wr": np.zeros((n_out, band)), "zv": np.zeros((n_out, nv)),
                "eta": np.zeros((n_out, nw)), "first": np.zeros(n_out, dtype=np.int64)}

    def fastening_history(self, out: dict, name: str, n_out: int):
        """The stored fastenings' history ``name`` (F or wr) of ``out`` over its first
        n_out rows: the numpy array, or a :class:`railseat.io.BandedArray` where a moving
        window holds fewer fastenings than are stored."""
        data, m = out[name][:n_out], self.stored.size
        if data.shape[1] == m:
            return data
        return BandedArray(data, out["first"][:n_out], m)


#: Track models built in this process: see :func:`track_model`.
_TRACK_MODELS: dict[tuple, Any] = {}
_TRACK_MODELS_KEPT = 8


def track_model(track, n_bays: int, elements_per_bay: int, rail_model: str,
                absorbing_layer: float | None = None):
    """The finite-element model of ``track`` over ``n_bays`` bays
    (:func:`railseat.track.build_track`), with an absorbing layer of that length [m] at
    each end if given (:func:`railseat.track.with_absorbing_ends`).

    Built once per process for equal arguments (the runs of a study on one track share it,
    and its factorised stiffness): the model is frozen and its arrays are made read-only,
    so that no run can change another's."""
    key = (track.content_key, int(n_bays), int(elements_per_bay), rail_model,
           None if absorbing_layer is None else float(absorbing_layer))
    return remember(_TRACK_MODELS, key, lambda: _frozen_track_model(
        track, n_bays, elements_per_bay, rail_model, absorbing_layer), _TRACK_MODELS_KEPT)


def _frozen_track_model(track, n_bays, elements_per_bay, rail_model, absorbing_layer):
    model = build_track(track, n_bays=n_bays, elements_per_bay=elements_per_bay,
                        rail_model=rail_model)
    if absorbing_layer is not None:
        model = with_absorbing_ends(model, absorbing_layer, ABSORBING_RATE)
    for value in vars(model).values():
        for arr in ((value.row, value.col, value.data) if isinstance(value, CooMatrix)
                    else (value,)):
            if isinstance(arr, np.ndarray):
                arr.flags.writeable = False
    return model


def prepare_run(cfg: RunConfig) -> PreparedRun:
    """Build the track, vehicle, irregularity and kernel system of a run, at equilibrium.

    Each step reads one part of the run: the track model, the scenario (vehicle, speed,
    irregularity), the solver options and the outputs."""
    sc, tm, so, out = cfg.scenario, cfg.track_model, cfg.solver, cfg.outputs
    track = cfg.track_set()
    a = track.fastening.spacing
    veh = vehicle_of(cfg)
    offsets = np.asarray(veh.wheel_offsets, float)
    if np.any(offsets > 1e-12):
        raise ParameterError("moving_load_offsets must be ≤ 0 (behind the first load) [m]")
    span = float(-offsets.min())
    x_lead0 = tm.margin + span
    zone_start = math.ceil((x_lead0 + sc.ramp_length + 3 * a) / a - 1e-9)
    measured = zone_start + np.arange(out.n_measured)
    zone_end_x = measured[-1] * a
    travel = zone_end_x + 3.5 * a - tm.margin
    length = x_lead0 + travel + tm.margin
    n_bays = math.ceil(length / a)
    n_model, window = n_bays, None
    if tm.moving_window:
        extent = window_extent(track, sc.speed, tm.margin, tm.rail_elements_per_bay,
                               tm.rail_model)
        n_model, window = _moving_window(track, span, tm.margin, extent)
    model = track_model(track, n_model, tm.rail_elements_per_bay, tm.rail_model,
                        None if window is None else window.absorbing_layer)
    per = out.output_every
    n_steps = int(math.ceil(travel / sc.speed / so.time_step / per)) * per
    x_wheel0 = x_lead0 + offsets

    profile = None
    if sc.irregularity:
        profile = run_profile(sc.irregularity, n_bays * a, sc.seed)

    p0 = veh.static_wheel_loads()
    x_model0 = x_wheel0 - (window.start if window is not None else 0.0)  # in the model
    u0 = model.solve_static(model.load_vector(x_model0, p0))
    dofs, N = model.rail_shape(x_model0)
    stored = np.arange(n_bays + 1) if out.measure_all else measured
    system = CoupledSystem.prepare(
        model, veh, dt=so.time_step, speed=sc.speed, x_wheel0=x_wheel0, alpha=so.alpha,
        profile=profile, ramp=sc.ramp_length, measured=stored,
        contact_profile=sc.contact_profile, window=window)
    if isinstance(veh, MovingLoads):
        uv0 = np.zeros(0)
    else:
        w0 = model.rail_deflection(u0, x_model0)
        eta0 = np.zeros_like(w0) if (profile is None or sc.ramp_length > 0) \
            else profile(x_wheel0)
        uv0 = veh.static_state(w0 + system.G * p0 ** (2 / 3) + eta0)
    zeros = np.zeros(model.n_dof)
    state0 = (u0, zeros, zeros, uv0, np.zeros_like(uv0), np.zeros_like(uv0), p0, dofs, N)
    system.set_state(*state0)
    return PreparedRun(cfg, track, model, veh, system, profile, measured, stored, x_wheel0,
                       offsets, p0, n_steps, state0)


#: Moving window of track (``moving_window = true``): the model reaches beyond the end
#: wheels WINDOW_REACH_FACTOR × the track's static reach (where a point load's rail
#: deflection and rail seat loads fall below WINDOW_REACH_TOL of their peaks), lengthened
#: in proportion to the speed above WINDOW_SPEED_REF (the wake a train leaves and the
#: waves it sends ahead reach further at speed), never less than ``margin``; the outer
#: ABSORBING_FRACTION of that reach at each end is an absorbing layer of rate
#: ABSORBING_RATE (:func:`railseat.track.with_absorbing_ends`). Chosen by the study in
#: tests/test_moving_window.py: peak rail seat loads and contact forces within 1e-4 of the
#: wheel load of the whole-track model with 46 m margins (measured ≤ 5e-5) on every track
#: type at 80 km/h and up to 288 km/h.
WINDOW_REACH_TOL = 1e-5
WINDOW_REACH_FACTOR = 2.0
WINDOW_SPEED_REF = 25.0
ABSORBING_FRACTION = 0.3
ABSORBING_RATE = 1500.0


def window_extent(track, speed: float, margin: float = 0.0, elements_per_bay: int = 4,
                  rail_model: str = "timoshenko") -> float:
    """How far a moving window of track reaches beyond the end wheels [m] (see
    WINDOW_REACH_FACTOR): 2 × the static reach × max(1, speed / 25 m/s), at least
    ``margin``. ``speed`` in m/s."""
    reach = static_reach(track, WINDOW_REACH_TOL, elements_per_bay, rail_model)
    return max(margin, WINDOW_REACH_FACTOR * reach * max(1.0, speed / WINDOW_SPEED_REF))


def _moving_window(track, span: float, margin: float, extent: float):
    """Bays of a model that moves with the vehicle, and its :class:`MovingWindow`.

    The model reaches at least ``extent`` behind the rear wheel and ahead of the front one
    (the vehicle starts ``margin`` from the track's origin, so the model may begin behind
    it); it moves on by one period of the track (one bay; a floating slab's segment) each
    time the rear wheel is a period further from its left end than at the start."""
    a = track.fastening.spacing
    bays = track.period_bays
    period = bays * a
    k = max(0, math.ceil((extent - margin) / period - 1e-9))  # periods behind the origin
    start = -k * period
    n_win = math.ceil((k * period + margin + span + extent + period) / a - 1e-9)
    return n_win, S.MovingWindow(period=period, trigger=margin - start + period, bays=bays,
                                 start=start, extent=extent,
                                 absorbing_layer=ABSORBING_FRACTION * extent)


def simulate(config: RunConfig | None = None, progress: Callable[[float], None] | None = None,
             ) -> xr.Dataset:
    """Run the coupled simulation and return its result as an xarray Dataset.

    The same as :func:`simulate_arrays` ``(config, progress).to_xarray()``.

    Parameters
    ----------
    config : RunConfig, optional
        Defaults to the paper's reference case.
    progress : callable, optional
        Called with the completed fraction (0–1) between chunks.

    Raises
    ------
    SimulationDiverged
        NaN/inf or a runaway response; the message states dt and the highest natural
        frequency of the track model.
    """
    return simulate_arrays(config, progress).to_xarray()


def simulate_file(run_file: str | Path | None = None, output: str | Path = "run.nc",
                  settings: Sequence[str] = (),
                  progress: Callable[[float], None] | None = None) -> dict:
    """``railseat simulate``: the run file ``run_file`` (None: the reference case) with
    ``settings`` (KEY=VALUE, :func:`apply_settings`) simulated, its result written to
    ``output`` (netCDF, atomically; the path checked before any work), and its summary:
    :func:`result_summary` with the output's path and the run's wall time [s]."""
    import time

    check_output(output, (".nc",), "--output")
    cfg = load_run(run_file, settings)
    t0 = time.perf_counter()
    # numpy arrays written as netCDF without xarray (its import is ≈ 0.4 s of the command)
    ds = simulate_arrays(cfg, progress)
    wall = time.perf_counter() - t0
    write_netcdf(ds, output)
    return {"output": str(output), **result_summary(ds), "wall_time_s": wall}


def simulate_arrays(config: RunConfig | None = None,
                    progress: Callable[[float], None] | None = None) -> ArrayDataset:
    """:func:`simulate`'s result as numpy arrays (a :class:`railseat.io.ArrayDataset`: the
    variables, coordinates and attributes of the Dataset), for a caller that writes it
    (:func:`write_netcdf`) or reads a few figures (:func:`result_summary`) without
    importing xarray."""
    from railseat._version import __version__

    cfg = config or RunConfig()
    run = prepare_run(cfg)
    model, veh, system = run.model, run.vehicle, run.system
    n_steps, stored, measured = run.n_steps, run.stored, run.measured
    x_wheel0, offsets, p0, profile, track = run.x_wheel0, run.offsets, run.p0, run.profile, \
        run.track
    a = track.fastening.spacing
    out = run.output_arrays()
    nw, nv = offsets.size, system.u_v.size
    done = 0
    k = 0
    peak_static = float(np.max(p0))
    chunk = max(1, cfg.chunk_steps // cfg.output_every) * cfg.output_every
    while done < n_steps:
        m = min(chunk, n_steps - done)  # both multiples of output_every
        k_prev = k
        k = system.run(m, cfg.output_every, out, k)
        done += m
        row = _runaway(system, out, k_prev, k, peak_static)
        if row is not None:  # the step of the event: the first stored step that shows it
            step = min(done, (row + 1) * cfg.output_every)
            raise SimulationDiverged(_divergence_message(
                model, cfg, step, float(x_wheel0[0] + cfg.speed * step * cfg.time_step)))
        _check_contact_newton(system, x_wheel0, cfg)
        if progress is not None:
            progress(done / n_steps)
    n_out = k
    t = cfg.time_step * cfg.output_every * np.arange(1, n_out + 1)
    x_w = x_wheel0[None, :] + cfg.speed * t[:, None]
    data_vars = {
        "fastening_force": (("time", "fastening"), run.fastening_history(out, "F", n_out),
                            {"units": "N", "long_name": "rail seat load (compression +)"}),
        "rail_displacement": (("time", "fastening"), run.fastening_history(out, "wr", n_out),
                              {"units": "m", "long_name": "rail deflection at fastening "
                               "(downward +)"}),
        "wheel_rail_force": (("time", "wheel"), out["P"][:n_out],
                             {"units": "N", "long_name": "wheel-rail contact force"}),
        "wheel_position": (("time", "wheel"), x_w, {"units": "m",
                                                     "long_name": "wheel position"}),
        "irregularity": (("time", "wheel"), out["eta"][:n_out],
                         {"units": "m", "long_name": "irregularity under wheel (dip +)"}),
        "static_wheel_load": (("wheel",), p0, {"units": "N",
                                               "long_name": "static wheel load"}),
    }
    coords = {
        "time": ("time", t, {"units": "s", "long_name": "time", "standard_name": "time"}),
        "fastening": ("fastening", stored, {}),
        "fastening_x": ("fastening", stored * a, {"units": "m",
                                                  "long_name": "fastening position"}),
        "in_zone": ("fastening", np.isin(stored, measured), {}),
        "wheel": ("wheel", np.arange(nw), {}),
        "wheel_offset": ("wheel", offsets, {"units": "m",
                                            "long_name": "wheel offset behind the front "
                                            "wheel"}),
    }
    if nv:
        data_vars["vehicle_dof"] = (("time", "dof"), out["zv"][:n_out],
                                    {"units": "m or rad", "long_name": "vehicle displacements"})
        coords["dof"] = ("dof", np.array(veh.names), {})
    return ArrayDataset(
        data_vars=data_vars, coords=coords,
        attrs={
            "title": RESULT_TITLE, "Conventions": "CF-1.8",
            "result_format_version": RESULT_FORMAT_VERSION,
            "config": cfg.to_json(),
            "track_parameters": json.dumps(track.model_dump()),
            "seed": cfg.seed,
            "irregularity_info": json.dumps(profile.info if profile else {}),
            "railseat_version": __version__,
            "scheme": f"HHT-alpha (alpha={cfg.alpha}), banded Cholesky, implicit Hertz",
            "dt": cfg.time_step, "speed": cfg.speed, "fastening_spacing": a,
            "rail_elements_per_bay": model.elements_per_bay,
            **_speed_limit_attrs(cfg),
            "n_dof_track": model.n_dof, "n_dof_vehicle": nv, "n_steps": n_steps,
            "newton_iterations_per_step": float(system.stats[0] / max(done, 1)),
            **_window_attrs(system, model),
            **_contact_attrs(system, x_wheel0, cfg, measured, a),
            "irregularity_band_rms_m": float(profile.info.get("band_rms_m", 0.0))
            if profile else 0.0,
            "zone_first_fastening": int(measured[0]), "zone_last_fastening": int(measured[-1]),
            "vehicle": cfg.vehicle,
        },
    )


#: Largest stored result a run may allocate [bytes] (the histories of every stored
#: fastening, wheel and vehicle DOF at every stored step).
MAX_OUTPUT_BYTES = 4 * 2**30


def _check_output_size(n_out: int, n_stored: int, nw: int, nv: int, cfg: RunConfig) -> None:
    """Refuse, before any work, a run whose stored histories would not fit."""
    size = 8 * n_out * (2 * n_stored + 3 * nw + nv)
    if size > MAX_OUTPUT_BYTES:
        every = math.ceil(size / MAX_OUTPUT_BYTES * cfg.output_every)
        raise ParameterError(
            f"the stored histories of this run would take {size / 2**30:.1f} GiB "
            f"({n_out} stored steps × {n_stored} fastenings a step; limit "
            f"{MAX_OUTPUT_BYTES / 2**30:g} GiB): store fewer steps (output_every ≥ {every}) "
            "or fewer fastenings (n_measured, measure_all = false)")


def _speed_limit_attrs(cfg: RunConfig) -> dict:
    """The lowest maximum operating speed of the run's cars [m/s], where one is stated
    (the summary warns of a run above it, which ``allow_overspeed`` let through)."""
    if cfg.vehicle == "moving-loads":
        return {}
    limit = cfg.consist().speed_limit()
    return {} if limit is None else {"max_operating_speed": float(limit[0]),
                                     "max_operating_speed_car": limit[1].name}


def _window_attrs(system, model) -> dict:
    """How the track was modelled: the whole length run over, or a moving window."""
    w = system.window
    if w is None:
        return {"track_model": "whole length run over"}
    return {"track_model": "moving window", "window_length_m": model.length,
            "window_extent_m": w.extent, "window_shifts": system.window_shifts,
            "absorbing_layer_m": w.absorbing_layer}


def warm_up(xarray: bool = True) -> None:
    """Load what a run needs into this process (the compiled kernel, built the first time
    on this machine; or numba's JIT kernel from its cache) with a tiny run, so that a timed
    or parallel run after it does not pay for that; ``xarray=False``: the run's arrays only
    (a study worker's runs need no xarray)."""
    arrays = simulate_arrays(RunConfig(n_measured=1, margin=3.0, irregularity=(),
                                       moving_window=False))
    # the modules of an irregularity's draw, which numpy loads on first use (≈ 5 and 15 ms)
    import numpy.fft  # noqa: F401
    import numpy.random  # noqa: F401

    if xarray:
        arrays.to_xarray()


def _check_contact_newton(system, x_wheel0, cfg: RunConfig) -> None:
    st = system.stats
    if st[S.STAT_NOT_CONVERGED] > 0:
        step = int(st[S.STAT_FIRST_NOT_CONVERGED])
        j = int(st[S.STAT_NOT_CONVERGED_WHEEL])
        t = step * cfg.time_step
        raise ContactNotConverged(
            f"the wheel–rail contact forces did not converge in {system.scheme.newton_max_iter} "
            f"Newton iterations at step {step} (t = {t:.6g} s), wheel {j} at "
            f"x = {x_wheel0[j] + cfg.speed * t:.4g} m; reduce dt (now {cfg.time_step:g} s) "
            "or check the irregularity there")


def _contact_attrs(system, x_wheel0, cfg: RunConfig, measured, a: float) -> dict:
    """Loss of contact as result attributes: how often, first where and when."""
    st = system.stats
    n_lost = int(st[S.STAT_LOST_CONTACT])
    out = {"lost_contact_wheel_steps": n_lost,
           "lost_contact_fraction": n_lost / max(1, system.steps_done * x_wheel0.size)}
    if n_lost:
        step, j = int(st[S.STAT_FIRST_LOST_CONTACT]), int(st[S.STAT_LOST_CONTACT_WHEEL])
        t = step * cfg.time_step
        x = float(x_wheel0[j] + cfg.speed * t)
        out.update({"lost_contact_first_time_s": t, "lost_contact_first_wheel": j,
                    "lost_contact_first_x_m": x})
    return out


def result_summary(ds: xr.Dataset | ArrayDataset) -> dict:
    """The key figures of a simulation result, with warnings a user must see (loss of
    contact, an irregularity band that the model length cuts)."""
    # numpy selections: xarray's where() would import dask.array to ask whether these are
    # dask arrays (0.45 s of a `railseat simulate` here)
    val = _values(ds)
    F = val("fastening_force")
    # the peak over the measured zone: column by column (a banded history is not formed)
    peak_F = float((F.column_max() if isinstance(F, BandedArray) else F.max(axis=0))[
        val("in_zone")].max())
    P = val("wheel_rail_force")
    cfg = json.loads(ds.attrs["config"])
    warnings = []
    n_lost = int(ds.attrs.get("lost_contact_wheel_steps", 0))
    if n_lost:
        lost_zone = _lost_in_zone(ds)
        warnings.append(
            f"loss of wheel–rail contact in {n_lost} wheel-steps "
            f"({100 * float(ds.attrs['lost_contact_fraction']):.2g} % of all), first wheel "
            f"{ds.attrs['lost_contact_first_wheel']} at x = "
            f"{ds.attrs['lost_contact_first_x_m']:.4g} m, t = "
            f"{ds.attrs['lost_contact_first_time_s']:.4g} s"
            + ("; some of it while a wheel is over the measured fastenings" if lost_zone
               else ""))
    vmax = ds.attrs.get("max_operating_speed")
    if vmax is not None and float(ds.attrs["speed"]) > float(vmax) * (1 + 1e-9):
        warnings.append(
            f"{float(ds.attrs['speed']) * 3.6:.4g} km/h is above the maximum operating speed "
            f"of {ds.attrs.get('max_operating_speed_car', 'a car')!r}, "
            f"{float(vmax) * 3.6:.4g} km/h (run with allow_overspeed = true): a speed the "
            "car is not built for")
    # elsewhere the lower estimate is the critical speed the run's validation refused at
    base = json.loads(ds.attrs["track_parameters"]).get("base")
    low = _critical_speed_lower(ds.attrs["track_parameters"]) \
        if base == "floating-slab" else math.inf
    if float(ds.attrs["speed"]) >= low:
        warnings.append(
            f"{float(ds.attrs['speed']) * 3.6:.4g} km/h is above the lower estimate of this "
            f"track's critical speed, {low * 3.6:.4g} km/h (floating slab, its bending "
            "neglected; the jointed slab's lies between it and the refused upper bound): a "
            "resonance of the track may be near")
    return {
        "vehicle": cfg["vehicle"], "track": cfg["track"],
        "speed_m_per_s": float(ds.attrs["speed"]), "speed_km_per_h": float(ds.attrs["speed"]) * 3.6,
        "dt_s": float(ds.attrs["dt"]), "simulated_time_s": float(val("time")[-1]),
        "n_dof_track": int(ds.attrs["n_dof_track"]), "n_steps": int(ds.attrs["n_steps"]),
        "static_wheel_load_N": float(val("static_wheel_load").max()),
        "peak_fastening_force_N": peak_F,
        "peak_wheel_rail_force_N": float(P.max()), "min_wheel_rail_force_N": float(P.min()),
        "lost_contact_wheel_steps": n_lost,
        "newton_iterations_per_step": float(ds.attrs["newton_iterations_per_step"]),
        "warnings": warnings,
    }


def _values(ds: xr.Dataset | ArrayDataset) -> Callable[[str], np.ndarray]:
    """The numpy data of a variable by name, of a Dataset or an ArrayDataset."""
    if isinstance(ds, ArrayDataset):
        return ds.values
    return lambda name: ds[name].values


def _lost_in_zone(ds: xr.Dataset | ArrayDataset) -> bool:
    """Whether a stored sample has a wheel off the rail within 3a of a measured fastening."""
    val = _values(ds)
    a = float(ds.attrs["fastening_spacing"])
    xz = val("fastening_x")[val("in_zone")]
    P = val("wheel_rail_force")
    xw = val("wheel_position")
    near = (xw[..., None] >= xz.min() - 3 * a) & (xw[..., None] <= xz.max() + 3 * a)
    return bool(np.any((P == 0) & near[..., 0]))


#: Runaway limits: a wheel–rail force above this multiple of the static wheel load (a
#: Hertz contact on a linear track is not a model of such an impact: wheel flats and
#: dipped joints give 2–4 times the static load), a rail deflection above RUNAWAY_RAIL_M,
#: a vehicle displacement above RUNAWAY_VEHICLE_M.
RUNAWAY_FORCE_FACTOR = 10.0
RUNAWAY_RAIL_M = 0.05
RUNAWAY_VEHICLE_M = 1.0


def _runaway(system, out, k0: int, k1: int, peak_static: float) -> int | None:
    """The first stored row of the chunk just computed (rows k0…k1−1) with NaN/inf or a
    runaway response, k1 where only the state at the chunk's end shows it; None if none."""
    limits = {"P": RUNAWAY_FORCE_FACTOR * peak_static, "wr": RUNAWAY_RAIL_M,
              "zv": RUNAWAY_VEHICLE_M}
    first = None
    for key, arr in out.items():
        c = arr[k0:k1].reshape(k1 - k0, -1)
        if not c.size:
            continue
        bad = ~np.all(np.isfinite(c), axis=1)
        if key in limits:
            with np.errstate(invalid="ignore"):
                bad |= np.max(np.abs(c), axis=1) > limits[key]
        hit = np.flatnonzero(bad)
        if hit.size and (first is None or k0 + hit[0] < first):
            first = k0 + int(hit[0])
    if first is not None:
        return first
    st = system.state
    state = (*st.track[:2], st.contact.p, st.vehicle.u_v)
    big = not all(np.all(np.isfinite(x)) for x in state)
    big = big or np.max(np.abs(system.u)) > RUNAWAY_RAIL_M
    if system.u_v.size:
        big = big or np.max(np.abs(system.u_v)) > RUNAWAY_VEHICLE_M
    return k1 if big else None


def _divergence_message(model, cfg: RunConfig, step: int, x_front: float) -> str:
    import scipy.sparse.linalg as spla

    try:
        lam = spla.eigsh(model.K.tocsc(), k=1, M=model.M.tocsc(), which="LM",
                         return_eigenvectors=False)[0]
        fmax = math.sqrt(max(lam, 0)) / (2 * math.pi)
        fmax_s = f"{fmax:.4g} Hz"
    except Exception:  # pragma: no cover - eigen solver failure is itself diagnostic
        fmax_s = "unknown"
    dt = cfg.time_step
    return (f"simulation diverged at step {step} (t = {step * dt:.4g} s, front wheel at "
            f"x = {x_front:.4g} m): NaN/inf or "
            f"runaway response with dt = {dt:g} s; highest natural frequency of the "
            f"track model {fmax_s}. Reduce dt or check the parameters (e.g. an "
            "irregularity that lifts the wheel far off the rail).")
