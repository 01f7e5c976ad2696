"""Parameter sets as data: TOML files in this package, loaded into pydantic v2 models.

Every field is SI internally; a file may write a value with its unit (``"40.73 MN/m"``),
converted once at load by :func:`railseat.units.to_si`. Unknown keys, missing values and
non-physical values raise :class:`ParameterError`, which names the key, the value, the
unit and the allowed range.

Built-in sets: rails ``chn60`` (default), ``60e1``; tracks
``shijiazhuang-line1-monolithic`` (default), ``bian2014-model-test``,
``zhai-ballasted-main-line`` (ballasted), ``metro-floating-slab`` (floating slab),
``metro-damping-fastener`` (damping fasteners on the monolithic trackbed); vehicles
``a-type-metro``, ``b-type-metro``, ``velaro-e-coach``; consists ``a-type-1car`` (default),
``a-type-6car``, ``b-type-6car``. Each file's ``source`` says where its values come from
and which are assumed.
"""

from __future__ import annotations

import functools
import json
import re
import tomllib
from importlib.resources import files
from pathlib import Path
from typing import Annotated, Any, Literal

from pydantic import (
    BaseModel,
    BeforeValidator,
    ConfigDict,
    Field,
    ValidationError,
    ValidationInfo,
    model_validator,
)

from railseat._memo import remember
from railseat.errors import InputError
from railseat.units import QUANTITIES, to_si

__all__ = [
    "BASES", "Ballast", "Consist", "Fastening", "Isolator", "ParameterError", "ParameterSet",
    "RailSection", "Slab", "Sleeper", "StrictModel", "Subsoil", "Track", "Trackbed", "Vehicle",
    "available", "catalogue", "constraint_texts",
    "load_consist", "load_rail", "load_track", "load_vehicle", "parse_toml",
    "read_text_file", "read_toml_file", "resolve_path", "validate",
]

_ROOT = files("railseat") / "params"


class ParameterError(InputError):
    """A parameter file or value is invalid (message names key, value, unit and range)."""


def _si(quantity: str):
    def convert(v: Any, info: ValidationInfo) -> Any:
        return to_si(v, plausible=QUANTITIES[quantity], name=info.field_name or quantity)

    return BeforeValidator(convert)


def Q(quantity: str, description: str, **constraints):  # noqa: N802
    """An SI quantity field of the named quantity (a key of
    :data:`railseat.units.QUANTITIES`): accepts a bare SI number or a ``"number unit"``
    string, refuses other types, NaN/inf and values outside the plausible range."""
    q = QUANTITIES[quantity]
    from railseat.units import SI_UNIT

    unit = SI_UNIT[q.dimension]
    return Annotated[float, _si(quantity), Field(
        description=f"{description} [{unit}]; plausible {q.describe()}",
        json_schema_extra={"unit": unit, "plausible": [q.lower, q.upper],
                           "quantity": quantity}, **constraints)]


def _is_bool_field(annotation) -> bool:
    if annotation is bool:
        return True
    return bool in getattr(annotation, "__args__", ())


class StrictModel(BaseModel):
    """Frozen pydantic model with railseat's input rules: unknown keys are errors, NaN and
    infinities are refused, and a boolean is never taken for a number (pydantic's lax
    mode reads ``true`` as 1)."""

    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)

    @model_validator(mode="before")
    @classmethod
    def _no_bool_numbers(cls, data: Any) -> Any:
        if isinstance(data, dict):
            for key, v in data.items():
                info = cls.model_fields.get(key)
                if isinstance(v, bool) and info is not None \
                        and not _is_bool_field(info.annotation) \
                        and not any(isinstance(m, BeforeValidator) for m in info.metadata):
                    raise ValueError(f"{key}: expected a number or text, got the boolean {v}")
        return data

    def replace(self, **changes):
        """A validated copy with ``changes``."""
        data = self.model_dump()
        data.update(changes)
        return validate(type(self), data, f"{type(self).__name__}")

    @functools.cached_property
    def content_key(self) -> str:
        """The set's every value as JSON text, formed once per object: what a memo of
        what is built from it is keyed by (equal values, equal key; a frozen set's values
        never change)."""
        return self.model_dump_json()

    def model_copy(self, *, update=None, deep: bool = False):
        """As pydantic's, but a copy with ``update`` is validated again (pydantic's own
        skips validation: a speed of 500 m/s or ``dt = -1`` would get through)."""
        if update:
            return self.replace(**update)
        return super().model_copy(deep=deep)


_Model = StrictModel


class ParameterSet(StrictModel):
    """A named parameter set with its provenance (the keys every set file starts with)."""

    name: str = Field(description="name of the set")
    description: str = Field("", description="what the set describes")
    source: str = Field("", description="where the values come from (and which are assumed)")


class RailSection(ParameterSet):
    """Rail cross-section and material (one rail)."""

    mass_per_length: Q("rail_mass_per_length", "rail mass per unit length m_r", gt=0)
    youngs_modulus: Q("rail_youngs_modulus", "Young's modulus E", gt=0)
    second_moment: Q("rail_second_moment", "second moment of area I", gt=0)
    area: Q("rail_area", "cross-section area A", gt=0)
    shear_modulus: Q("rail_shear_modulus", "shear modulus G", gt=0)
    shear_coefficient: Annotated[float, Field(gt=0, le=1, description="Timoshenko shear "
                                              "coefficient κ [-]")]

    @property
    def bending_stiffness(self) -> float:
        """EI [N·m²]."""
        return self.youngs_modulus * self.second_moment

    @property
    def shear_stiffness(self) -> float:
        """κGA [N]."""
        return self.shear_coefficient * self.shear_modulus * self.area

    @property
    def density(self) -> float:
        """ρ = m_r / A [kg/m³] (honours the rail's mass per length)."""
        return self.mass_per_length / self.area

    @property
    def rotary_inertia(self) -> float:
        """ρI [kg·m]."""
        return self.density * self.second_moment


class Fastening(_Model):
    """Discrete rail fastenings (rail seats): Kelvin spring-dampers at spacing a."""

    stiffness: Q("fastening_stiffness", "vertical fastening stiffness k_f", gt=0)
    damping: Q("fastening_damping", "vertical fastening damping c_f", ge=0)
    spacing: Q("fastening_spacing", "fastening spacing a", gt=0)


class _BeamLayer(_Model):
    """A concrete beam under one rail (a trackbed or a floating slab): rectangular section
    b × h, Rayleigh damping ζ matched at two frequencies."""

    youngs_modulus: Q("trackbed_modulus", "Young's modulus E of the concrete", gt=0)
    density: Q("trackbed_density", "density ρ of the concrete", gt=0)
    damping_ratio: Annotated[float, Field(ge=0, lt=1, description="damping ratio ζ [-] "
                                          "(Rayleigh, matched at the two reference "
                                          "frequencies)")]
    width: Q("trackbed_dimension", "width b of the beam working with one rail", gt=0)
    depth: Q("trackbed_dimension", "depth h of the beam", gt=0)
    rayleigh_frequencies: tuple[float, float] = Field(
        (5.0, 200.0), description="frequencies at which the Rayleigh damping equals ζ [Hz]"
    )

    @property
    def area(self) -> float:
        """Cross-section area b·h [m²]."""
        return self.width * self.depth

    @property
    def second_moment(self) -> float:
        """Second moment of area b·h³/12 [m⁴]."""
        return self.width * self.depth**3 / 12.0

    @property
    def mass_per_length(self) -> float:
        """Mass per length ρ·b·h [kg/m]."""
        return self.density * self.area


class Trackbed(_BeamLayer):
    """Monolithic trackbed under one rail, modelled as a beam on the subsoil springs."""


class Subsoil(_Model):
    """Subsoil under the trackbed (per rail): k_s and c_s per fastening position; on a
    ballasted track the subgrade spring-damper under each ballast block.

    ``distribution = "discrete"`` (default) puts one spring-damper under the trackbed at
    every fastening position, the reading of the paper's "equivalent spring of subsoil";
    ``"continuous"`` smears them into a Winkler foundation k_s/a, c_s/a per metre under the
    trackbed beam (consistent element matrices). The paper finds k_s of almost no
    influence on the LSR; the choice matters little for a bed this stiff.
    """

    stiffness: Q("subsoil_stiffness", "equivalent subsoil spring stiffness k_s per "
                 "fastening position", gt=0)
    damping: Q("subsoil_damping", "subsoil damping c_s per fastening position", ge=0)
    distribution: Literal["discrete", "continuous"] = Field(
        "discrete", description="springs at the fastening positions, or smeared (Winkler)")


class Sleeper(_Model):
    """Sleepers of a ballasted track: a rigid mass under each rail seat (half a sleeper per
    rail), moving vertically only (Zhai's model)."""

    mass: Q("sleeper_mass", "mass of half a sleeper M_s (the part under one rail)", gt=0)


class Ballast(_Model):
    """Ballast of a ballasted track: Zhai's five-parameter model (per rail seat, one rail).

    A ballast block of mass M_b under each sleeper end; the sleeper rests on it through
    (k_b, c_b); neighbouring blocks are coupled by shear spring-dampers (k_w, c_w); each
    block rests on the subgrade through the ``[subsoil]`` spring-damper.
    W. Zhai, K. Wang, J. Lin, "Modelling and experiment of railway ballast vibrations",
    J. Sound Vib. 270:673–683, 2004.
    """

    mass: Q("ballast_mass", "vibrating ballast mass M_b under one rail seat", gt=0)
    stiffness: Q("ballast_stiffness", "ballast stiffness k_b (sleeper on ballast)", gt=0)
    damping: Q("ballast_damping", "ballast damping c_b", ge=0)
    shear_stiffness: Q("ballast_stiffness", "shear stiffness k_w between neighbouring "
                       "ballast blocks", ge=0)
    shear_damping: Q("ballast_damping", "shear damping c_w between neighbouring ballast "
                     "blocks", ge=0)


class Slab(_BeamLayer):
    """Floating slab: concrete slab segments (Euler–Bernoulli beams of finite length, free
    joints between them) under one rail."""

    segment_length: Q("slab_length", "length of one slab segment (a whole number of "
                      "fastening spacings; joints fall midway between fastenings)", gt=0)


class Isolator(_Model):
    """Isolators (steel springs or rubber bearings) under a floating slab, one rail's share,
    on a rigid invert; a frequency-independent Kelvin element each."""

    stiffness: Q("isolator_stiffness", "vertical stiffness of one isolator (one rail's "
                 "share)", gt=0)
    damping: Q("isolator_damping", "damping of one isolator", ge=0)
    spacing: Q("isolator_spacing", "isolator spacing along the slab (the segment holds a "
               "whole number of them, the first half a spacing from its end)", gt=0)


BASES = ("trackbed", "rigid", "ballasted", "floating-slab")
#: Every layer table below the fastenings.
_LAYER_TABLES = ("trackbed", "subsoil", "sleeper", "ballast", "slab", "isolator")
#: The tables each base needs.
_BASE_TABLES = {"trackbed": ("trackbed", "subsoil"), "rigid": (),
                "ballasted": ("sleeper", "ballast", "subsoil"),
                "floating-slab": ("slab", "isolator")}


class Track(ParameterSet):
    """A track parameter set (one rail and the structure under it).

    Layers: rail → fastening → support → foundation, chosen by ``base``:

    - ``"trackbed"``: a monolithic trackbed beam on subsoil spring-dampers;
    - ``"rigid"``: fastenings on a fixed base (the textbook static reference);
    - ``"ballasted"``: sleepers (discrete masses) on ballast blocks with shear coupling on
      the subgrade (``[subsoil]``), Zhai's five-parameter model;
    - ``"floating-slab"``: slab segments with free joints on discrete isolators on a rigid
      invert.
    """

    rail: RailSection = Field(description="the rail: a built-in rail name, a rail file or "
                              "an inline table")
    fastening: Fastening = Field(description="the fastenings (rail seats)")
    trackbed: Trackbed | None = Field(None, description="the trackbed beam (base = "
                                      "'trackbed')")
    subsoil: Subsoil | None = Field(None, description="the subsoil under the trackbed (base "
                                    "= 'trackbed')")
    sleeper: Sleeper | None = Field(None, description="the sleepers (base = 'ballasted')")
    ballast: Ballast | None = Field(None, description="the ballast (base = 'ballasted')")
    slab: Slab | None = Field(None, description="the floating slab (base = 'floating-slab')")
    isolator: Isolator | None = Field(None, description="the slab isolators (base = "
                                      "'floating-slab')")
    design_ranges: dict[str, tuple[float | str, float | str]] = Field(
        default_factory=dict, description="documented design ranges of study parameters, "
        "NAME = [FROM, TO] with units (e.g. fastening_stiffness = ['20 MN/m', '50 MN/m']): "
        "the factor ranges railseat build-model takes for this track")
    base: Literal["trackbed", "rigid", "ballasted", "floating-slab"] = Field(
        "trackbed", description="'trackbed': fastenings on a trackbed beam on subsoil "
        "springs; 'rigid': fastenings on a fixed base (the textbook static reference); "
        "'ballasted': sleepers on ballast on subgrade (the [subsoil] springs); "
        "'floating-slab': slab segments on isolators on a rigid invert")

    @model_validator(mode="before")
    @classmethod
    def _layers_used(cls, data: Any) -> Any:
        """A layer table the base does not use is refused, naming the base that would use
        it (an input is used or refused, never ignored)."""
        if isinstance(data, dict):
            base = data.get("base", "trackbed")
            if base in _BASE_TABLES:
                unused = [t for t in _LAYER_TABLES if data.get(t) is not None
                          and t not in _BASE_TABLES[base]]
                if unused:
                    users = {t: [b for b, ts in _BASE_TABLES.items() if t in ts]
                             for t in unused}
                    raise ValueError(
                        f"base = {base!r} does not use the table(s) "
                        + ", ".join(f"[{t}] (used by base = "
                                    f"{' or '.join(repr(b) for b in users[t])})"
                                    for t in unused)
                        + ": remove them, or set the base that uses them")
        return data

    @model_validator(mode="after")
    def _layers_present(self) -> Track:
        missing = [t for t in _BASE_TABLES[self.base] if getattr(self, t) is None]
        if missing:
            raise ValueError(f"base = {self.base!r} needs the table(s) "
                             f"{', '.join('[' + m + ']' for m in missing)}")
        if self.base == "ballasted" and self.subsoil.distribution != "discrete":
            raise ValueError("subsoil.distribution = 'continuous' is not a ballasted track's "
                             "subgrade: it is a spring-damper under each ballast block "
                             "(use 'discrete')")
        if self.base == "floating-slab":
            a = self.fastening.spacing
            n = self.slab.segment_length / a
            if abs(n - round(n)) > 1e-9 * n or round(n) < 2:
                raise ValueError(f"slab.segment_length = {self.slab.segment_length:g} m must "
                                 f"be a whole number (≥ 2) of fastening spacings "
                                 f"({a:g} m)")
            m = self.slab.segment_length / self.isolator.spacing
            if abs(m - round(m)) > 1e-9 * m or round(m) < 1:
                raise ValueError(f"isolator.spacing = {self.isolator.spacing:g} m must divide "
                                 f"slab.segment_length = {self.slab.segment_length:g} m "
                                 "into a whole number of isolators")
        return self

    @property
    def layers(self) -> tuple[str, ...]:
        """The layer tables in use, top down (e.g. ``("fastening", "sleeper", "ballast",
        "subsoil")``)."""
        return ("fastening", *_BASE_TABLES[self.base])

    @property
    def period_bays(self) -> int:
        """Fastening bays per period of the track along x: 1, a floating slab's segment
        length in bays."""
        if self.base == "floating-slab":
            return int(round(self.slab.segment_length / self.fastening.spacing))
        return 1

    def with_(self, **changes) -> Track:
        """A copy with nested changes, e.g. ``track.with_(fastening={"stiffness": 3e7})``."""
        data = self.model_dump()
        for key, val in changes.items():
            if isinstance(val, dict) and isinstance(data.get(key), dict):
                data[key] = {**data[key], **val}
            else:
                data[key] = val
        return validate(Track, data, f"track {self.name!r}")

    def rigid(self) -> Track:
        """The same rail and fastenings on a rigid base (the layers below dropped)."""
        return self.with_(base="rigid", **{t: None for t in _LAYER_TABLES})


class Vehicle(ParameterSet):
    """A rail vehicle for the vertical 10-DOF model (whole-car values)."""

    carbody_mass: Q("carbody_mass", "carbody mass M_c", gt=0)
    carbody_pitch_inertia: Q("carbody_pitch_inertia", "carbody pitch inertia J_c", gt=0)
    bogie_mass: Q("bogie_mass", "bogie frame mass M_t", gt=0)
    bogie_pitch_inertia: Q("bogie_pitch_inertia", "bogie pitch inertia J_t", gt=0)
    wheelset_mass: Q("wheelset_mass", "wheelset mass M_w", gt=0)
    axle_box_mass: Q("axle_box_mass", "mass of one axle box M_b (two per wheelset)", ge=0)
    primary_stiffness: Q("suspension_stiffness", "primary vertical stiffness k_1 per axle box",
                         gt=0)
    primary_damping: Q("suspension_damping", "primary vertical damping c_1 per axle box", ge=0)
    secondary_stiffness: Q("suspension_stiffness", "secondary vertical stiffness k_2 per bogie "
                           "side", gt=0)
    secondary_damping: Q("suspension_damping", "secondary vertical damping c_2 per bogie side",
                         ge=0)
    bogie_centre_distance: Q("vehicle_length", "distance between bogie centres 2l_c", gt=0)
    wheelbase: Q("vehicle_length", "bogie wheelbase 2l_t", gt=0)
    car_length: Q("vehicle_length", "car length over couplers", gt=0)
    wheel_radius: Q("wheel_radius", "nominal wheel radius R", gt=0)
    max_operating_speed: Annotated[float | None, BeforeValidator(
        lambda v: None if v is None else to_si(v, plausible=QUANTITIES["speed"],
                                               name="max_operating_speed"))] = Field(
        None, gt=0, description="the vehicle's maximum operating speed [m/s]: a run above it "
        "is refused unless the run sets allow_overspeed (None: not stated, not checked)",
        json_schema_extra={"unit": "m/s"})
    max_operating_speed_source: str = Field(
        "", description="where max_operating_speed comes from (or that it is assumed)")

    @model_validator(mode="after")
    def _geometry(self) -> Vehicle:
        """The lengths must fit together (each is checked alone by its range): the wheels
        of a bogie apart (2R < 2l_t), the two bogies apart (2l_t < 2l_c), and every wheel
        inside the car (2l_c + 2l_t + 2R ≤ car length), so that the cars of a consist,
        coupled at their lengths, cannot overlap."""
        d, lt, lc, L = 2 * self.wheel_radius, self.wheelbase, self.bogie_centre_distance, \
            self.car_length
        if not lt > d:
            raise ValueError(f"wheelbase = {lt:g} m is not more than the wheel diameter "
                             f"{d:g} m (2 × wheel_radius): the wheels of a bogie would overlap")
        if not lc > lt:
            raise ValueError(f"wheelbase = {lt:g} m must be less than bogie_centre_distance = "
                             f"{lc:g} m: the two bogies of the car would overlap")
        if lc + lt + d > L * (1 + 1e-12):
            raise ValueError(f"car_length = {L:g} m is shorter than its outermost wheels: "
                             f"bogie_centre_distance + wheelbase + wheel diameter = "
                             f"{lc + lt + d:g} m; the cars of a consist would overlap")
        return self

    @property
    def total_mass(self) -> float:
        """M_c + 2M_t + 4(M_w + 2M_b) [kg]."""
        return (self.carbody_mass + 2 * self.bogie_mass
                + 4 * (self.wheelset_mass + 2 * self.axle_box_mass))

    @property
    def axle_load(self) -> float:
        """Static axle load as a mass, total mass / 4 [kg] (14.80 t for the A-type car)."""
        return self.total_mass / 4

    def scaled_masses(self, factor: float) -> Vehicle:
        """Every rigid-body mass and inertia × factor (the paper's condition 3: +10 %)."""
        d = self.model_dump()
        for k in ("carbody_mass", "carbody_pitch_inertia", "bogie_mass", "bogie_pitch_inertia",
                  "wheelset_mass", "axle_box_mass"):
            d[k] *= factor
        return validate(Vehicle, d, f"vehicle {self.name!r}")


class Consist(ParameterSet):
    """A train: a list of vehicles, front first, coupled at their car lengths."""

    cars: list[Vehicle] = Field(min_length=1, description="the cars, front first: vehicle "
                                "set names, files or inline tables")
    roles: list[str] = Field([], description="a label per car (e.g. motor, trailer)")

    def speed_limit(self) -> tuple[float, Vehicle] | None:
        """The lowest ``max_operating_speed`` of the cars [m/s] and the car that sets it
        (None: no car states one)."""
        stated = [(c.max_operating_speed, c) for c in self.cars
                  if c.max_operating_speed is not None]
        return min(stated, key=lambda x: x[0]) if stated else None


def constraint_texts(info) -> list[str]:
    """The bounds of a pydantic field as text (``["> 0", "≤ 400"]``)."""
    out = []
    for m in info.metadata:
        for attr, sym in (("gt", ">"), ("ge", "≥"), ("lt", "<"), ("le", "≤")):
            v = getattr(m, attr, None)
            if v is not None:
                out.append(f"{sym} {v:g}")
    return out


def _describe(model: type[BaseModel], loc: tuple) -> str:
    """Description (with unit) of the field at ``loc`` in ``model``, if any."""
    cur: Any = model
    info = None
    for part in loc:
        if not (isinstance(cur, type) and issubclass(cur, BaseModel)):
            break
        info = cur.model_fields.get(str(part))
        if info is None:
            return ""
        ann = info.annotation
        args = getattr(ann, "__args__", ())
        nxt = next((a for a in (ann, *args) if isinstance(a, type) and issubclass(a, BaseModel)),
                   None)
        cur = nxt
    if info is None:
        return ""
    rng = constraint_texts(info)
    out = info.description or ""
    if rng:
        out += f"; allowed {' and '.join(rng)}"
    return out


def validate(model: type[BaseModel], data: dict, where: str):
    """Validate ``data`` into ``model``; errors become one :class:`ParameterError` naming
    each key, its value, its unit and its allowed range."""
    try:
        return model.model_validate(data)
    except ValidationError as exc:
        lines = []
        for e in exc.errors():
            key = ".".join(str(p) for p in e["loc"])
            desc = _describe(model, e["loc"])
            value = e.get("input")
            if e["type"] == "missing":
                lines.append(f"{key}: missing value ({desc})" if desc else f"{key}: missing")
            elif e["type"] == "extra_forbidden":
                lines.append(f"{key}: unknown key (misspelt?) with value {value!r}")
            else:
                msg = e["msg"].removeprefix("Value error, ")
                last = str(e["loc"][-1]) if e["loc"] else ""
                inner = re.match(r"^([A-Za-z_]\w*)(: | = )", msg)
                if last and (msg.startswith(f"{last} = ") or msg.startswith(f"{last}: ")):
                    line = key + msg[len(last):]  # the message already shows the value
                elif not key:
                    line = msg  # a check of the whole table
                elif inner and e["type"] == "value_error" and isinstance(value, dict) \
                        and inner.group(1) in value:
                    line = f"{key}.{msg}" if key else msg  # a model-level check of one key
                else:
                    line = f"{key} = {value!r}: {msg}"
                lines.append(line + (f" — {desc}" if desc else ""))
        if len(lines) == 1:
            raise ParameterError(f"invalid {where}: {lines[0]}") from None
        raise ParameterError(f"invalid {where}:\n  " + "\n  ".join(lines)) from None


def read_text_file(path: str | Path, what: str) -> str:
    """Text of a user file (UTF-8); every failure is one :class:`ParameterError` that names
    the file and the problem (missing, a folder, unreadable, binary, not UTF-8, empty)."""
    p = Path(path)
    if not p.exists():
        raise ParameterError(f"{what} {p}: no such file")
    if not p.is_file():
        raise ParameterError(f"{what} {p}: not a regular file")
    try:
        raw = p.read_bytes()
    except OSError as exc:
        raise ParameterError(f"{what} {p}: cannot read ({exc.strerror or exc})") from None
    if b"\x00" in raw:
        raise ParameterError(f"{what} {p}: a binary file, not text")
    try:
        text = raw.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise ParameterError(f"{what} {p}: not UTF-8 text (byte {exc.start})") from None
    if not text.strip():
        raise ParameterError(f"{what} {p}: the file is empty")
    return text


def parse_toml(text: str, where: str) -> dict:
    """TOML text to a dict; a syntax error names the file (``where``) and the line."""
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ParameterError(f"{where}: not valid TOML: {exc}") from None


def read_toml_file(path: str | Path | None, what: str) -> dict:
    """Read a user TOML file (run or study file) into a dict; ``None`` gives ``{}``."""
    if path is None:
        return {}
    return parse_toml(read_text_file(path, what), f"{what} {path}")


def resolve_path(value: str, base: Path | None) -> str:
    """A relative file path written in a file is relative to that file's folder."""
    p = Path(value)
    if base is None or p.is_absolute() or p.suffix.lower() not in (".toml", ".csv"):
        return value
    return str((base / p).resolve())


def available(kind: Literal["rails", "tracks", "vehicles", "consists"]) -> list[str]:
    """Names of the built-in parameter sets of a kind."""
    return sorted(p.name.removesuffix(".toml") for p in (_ROOT / kind).iterdir()
                  if p.name.endswith(".toml"))


def catalogue(kind: Literal["rails", "tracks", "vehicles", "consists"]) -> list[dict]:
    """The built-in sets of a kind, each as ``{"name", "description", "source"}`` read from
    its file (what ``railseat list`` shows)."""
    out = []
    for name in available(kind):
        data = tomllib.loads((_ROOT / kind / f"{name}.toml").read_text(encoding="utf-8"))
        out.append({"name": name, "description": data.get("description", ""),
                    "source": data.get("source", "")})
    return out


def _merged(base: dict, changes: dict) -> dict:
    """``base`` with ``changes``: a table merges key by key (recursively), anything else
    replaces."""
    out = dict(base)
    for k, v in changes.items():
        out[k] = _merged(out[k], v) if isinstance(v, dict) and isinstance(out.get(k), dict) \
            else v
    return out


def _read(kind: str, name_or_path: str | Path, _chain: tuple = ()) -> tuple[dict, str]:
    """The raw table of a parameter set and where it came from. A file with ``extends =
    "NAME"`` (a built-in set or another file, relative to it) starts from that set and
    changes what it names, table by table (``[isolator] stiffness = "10 MN/m"`` changes that
    key only); its ``name`` defaults to the file's stem."""
    data, where = _read_one(kind, name_or_path)
    if "extends" not in data:
        return data, where
    parent = data.pop("extends")
    if not isinstance(parent, str):
        raise ParameterError(f"{where}: extends = {parent!r}: give the name of a built-in "
                             f"{kind[:-1]} set or a .toml file")
    p = Path(name_or_path)
    parent = resolve_path(parent, p.parent if p.suffix.lower() == ".toml" else None)
    if parent in _chain or len(_chain) > 10:
        raise ParameterError(f"{where}: extends {parent!r} again (a circle of extends: "
                             f"{' → '.join(map(str, (*_chain, parent)))})")
    parent_kind = kind
    if kind == "consists" and not Path(parent).suffix and parent in available("vehicles"):
        parent_kind = "vehicles"  # a vehicle file that extends a built-in vehicle
    base, _ = _read(parent_kind, parent, (*_chain, str(name_or_path)))
    merged = _merged(base, data)
    if "name" not in data:
        merged["name"] = p.stem
    merged["source"] = (f"{base.get('source', '')}; changed by {where} (extends "
                        f"{parent!r})").lstrip("; ")
    return merged, where


def _read_one(kind: str, name_or_path: str | Path) -> tuple[dict, str]:
    p = Path(name_or_path)
    if p.suffix.lower() == ".toml" or p.exists():
        where = f"{kind[:-1]} file {p}"
        text = read_text_file(p, f"{kind[:-1]} file")
    else:
        res = _ROOT / kind / f"{str(name_or_path).lower()}.toml"
        if not res.is_file():
            raise ParameterError(
                f"no {kind[:-1]} parameter set {str(name_or_path)!r}: give a .toml file or one "
                f"of {available(kind)}"  # type: ignore[arg-type]
            )
        text, where = res.read_text(encoding="utf-8"), f"built-in {kind[:-1]} {name_or_path!r}"
    # a copy of the top level: the loaders replace keys (a track's rail, a consist's cars)
    return dict(_parsed(text, where)), where


@functools.lru_cache(maxsize=256)
def _parsed(text: str, where: str) -> dict:
    """:func:`parse_toml`, once per text in a process (the file is read each time, so an
    edited file is parsed again): a study's runs load the same few parameter sets."""
    return parse_toml(text, where)


#: Validated parameter sets by (model, where, content as JSON): see :func:`_validated`.
_VALIDATED: dict[tuple, BaseModel] = {}
_VALIDATED_KEPT = 256


def _validated(model: type[BaseModel], data: dict, where: str):
    """:func:`validate`, once per model and content in a process (the models are frozen,
    so runs may share one): a study's runs load the same few parameter sets. The content is
    keyed by its JSON text; what JSON cannot write is validated each time, and what fails
    validation is not kept."""
    try:
        key = (model, where, json.dumps(data, sort_keys=True))
    except (TypeError, ValueError):
        return validate(model, data, where)
    return remember(_VALIDATED, key, lambda: validate(model, data, where), _VALIDATED_KEPT)


def load_vehicle(name_or_path: str | Path = "a-type-metro") -> Vehicle:
    """Load a vehicle parameter set by built-in name or from a TOML file."""
    data, where = _read("vehicles", name_or_path)
    return _validated(Vehicle, data, where)


def load_consist(name_or_path: str | Path = "a-type-1car") -> Consist:
    """Load a consist (train) by built-in name or from a TOML file.

    ``cars`` lists vehicle set names (or inline tables). A single vehicle name is also
    accepted and gives a one-car consist.
    """
    p = Path(name_or_path)
    is_file = p.suffix.lower() == ".toml" or p.exists()
    if not is_file and not (_ROOT / "consists" / f"{str(name_or_path).lower()}.toml").is_file():
        if not (_ROOT / "vehicles" / f"{str(name_or_path).lower()}.toml").is_file():
            raise ParameterError(
                f"no consist or vehicle {str(name_or_path)!r}: give a .toml file or one of "
                f"{available('consists') + available('vehicles')}")
        v = load_vehicle(name_or_path)
        return Consist(name=v.name, cars=[v], roles=[""])
    data, where = _read("consists", name_or_path)
    if "cars" not in data:  # a vehicle file
        v = _validated(Vehicle, data, where.replace("consist file", "vehicle file"))
        return Consist(name=v.name, cars=[v], roles=[""])
    base = p.parent if is_file else None
    cars = data.get("cars")
    if not isinstance(cars, list):
        raise ParameterError(f"{where}: 'cars' must be a list of vehicle names, files or "
                             f"tables, got {cars!r}")
    data["cars"] = [load_vehicle(resolve_path(c, base)).model_dump() if isinstance(c, str)
                    else c for c in cars]
    return _validated(Consist, data, where)


def load_rail(name_or_path: str | Path = "chn60") -> RailSection:
    """Load a rail section by built-in name or from a TOML file."""
    data, where = _read("rails", name_or_path)
    return _validated(RailSection, data, where)


def load_track(name_or_path: str | Path = "shijiazhuang-line1-monolithic", **overrides) -> Track:
    """Load a track parameter set by built-in name or from a TOML file.

    The ``rail`` key may name a built-in rail (``"chn60"``) or hold a rail table inline.
    ``overrides`` replace top-level tables or keys (see :meth:`Track.with_`).
    """
    data, where = _read("tracks", name_or_path)
    p = Path(name_or_path)
    base = p.parent if (p.suffix.lower() == ".toml" or p.exists()) else None
    rail = data.get("rail", "chn60")
    if isinstance(rail, str):
        data["rail"] = load_rail(resolve_path(rail, base)).model_dump()
    track = _validated(Track, data, where)
    return track.with_(**overrides) if overrides else track

