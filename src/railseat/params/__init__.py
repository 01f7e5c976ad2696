"""Parameter sets as data: TOML files in this package, loaded into pydantic v2 models.

Every field is SI internally; a file may write a value with its unit (``"40.73 MN/m"``),
converted once at load by :func:`railseat.units.to_si`. Unknown keys, missing values and
non-physical values raise :class:`ParameterError`, which names the key, the value, the
unit and the allowed range.

Built-in sets: rails ``chn60`` (default), ``60e1``; tracks
``shijiazhuang-line1-monolithic`` (default), ``bian2014-model-test``; vehicles
``a-type-metro``; consists ``a-type-1car`` (default), ``a-type-6car``.
"""

from __future__ import annotations

import tomllib
from importlib.resources import files
from pathlib import Path
from typing import Annotated, Any, Literal

from pydantic import BaseModel, BeforeValidator, ConfigDict, Field, ValidationError

from railseat.units import to_si

__all__ = [
    "Consist", "Fastening", "ParameterError", "RailSection", "Subsoil", "Track", "Trackbed",
    "Vehicle", "available", "load_consist", "load_rail", "load_track", "load_vehicle",
    "read_toml_file", "validate",
]

_ROOT = files("railseat") / "params"


class ParameterError(ValueError):
    """A parameter file or value is invalid (message names key, value, unit and range)."""


def _si(dimension: str):
    def convert(v: Any) -> Any:
        if isinstance(v, str):
            return to_si(v, dimension)
        return v

    return BeforeValidator(convert)


def Q(dimension: str, unit: str, description: str, **constraints):  # noqa: N802
    """An SI quantity field: accepts a float (SI) or a ``"number unit"`` string."""
    return Annotated[float, _si(dimension), Field(description=f"{description} [{unit}]",
                                                  json_schema_extra={"unit": unit},
                                                  **constraints)]


class _Model(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class RailSection(_Model):
    """Rail cross-section and material (one rail)."""

    name: str
    description: str = ""
    source: str = ""
    mass_per_length: Q("mass per length", "kg/m", "rail mass per unit length m_r", gt=0)
    youngs_modulus: Q("pressure", "Pa", "Young's modulus E", gt=0)
    second_moment: Q("second moment of area", "m^4", "second moment of area I", gt=0)
    area: Q("area", "m^2", "cross-section area A", gt=0)
    shear_modulus: Q("pressure", "Pa", "shear modulus G", gt=0)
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

    stiffness: Q("stiffness", "N/m", "vertical fastening stiffness k_f", gt=0, lt=1e11)
    damping: Q("damping", "N·s/m", "vertical fastening damping c_f", ge=0, lt=1e9)
    spacing: Q("length", "m", "fastening spacing a", gt=0.1, lt=2.0)


class Trackbed(_Model):
    """Monolithic trackbed under one rail, modelled as a beam on the subsoil springs."""

    youngs_modulus: Q("pressure", "Pa", "trackbed Young's modulus E_t", gt=0)
    density: Q("density", "kg/m^3", "trackbed density ρ_t", gt=0)
    damping_ratio: Annotated[float, Field(ge=0, lt=1, description="trackbed damping ratio "
                                          "ζ_t [-] (Rayleigh, matched at the two "
                                          "reference frequencies)")]
    width: Q("length", "m", "width of trackbed working with one rail", gt=0)
    depth: Q("length", "m", "depth of trackbed", gt=0)
    rayleigh_frequencies: tuple[float, float] = Field(
        (5.0, 200.0), description="frequencies at which the Rayleigh damping equals ζ_t [Hz]"
    )

    @property
    def area(self) -> float:
        return self.width * self.depth

    @property
    def second_moment(self) -> float:
        return self.width * self.depth**3 / 12.0

    @property
    def mass_per_length(self) -> float:
        return self.density * self.area


class Subsoil(_Model):
    """Subsoil under the trackbed (per rail): k_s and c_s per fastening position.

    ``distribution = "discrete"`` (default) puts one spring-damper under the trackbed at
    every fastening position, the reading of the paper's "equivalent spring of subsoil";
    ``"continuous"`` smears them into a Winkler foundation k_s/a, c_s/a per metre under the
    trackbed beam (consistent element matrices). The paper finds k_s of almost no
    influence on the LSR; the choice matters little for a bed this stiff.
    """

    stiffness: Q("stiffness", "N/m", "equivalent subsoil spring stiffness k_s per fastening "
                 "position", gt=0)
    damping: Q("damping", "N·s/m", "subsoil damping c_s per fastening position", ge=0)
    distribution: Literal["discrete", "continuous"] = Field(
        "discrete", description="springs at the fastening positions, or smeared (Winkler)")


class Track(_Model):
    """A track parameter set (one rail and the structure under it)."""

    name: str
    description: str = ""
    source: str = ""
    rail: RailSection
    fastening: Fastening
    trackbed: Trackbed | None = None
    subsoil: Subsoil | None = None
    base: Literal["trackbed", "rigid"] = Field(
        "trackbed", description="'trackbed': fastenings on a trackbed beam on subsoil "
        "springs; 'rigid': fastenings on a fixed base (the textbook static reference)")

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
        """The same track on a rigid base."""
        return self.with_(base="rigid")


class Vehicle(_Model):
    """A rail vehicle for the vertical 10-DOF model (whole-car values)."""

    name: str
    description: str = ""
    source: str = ""
    carbody_mass: Q("mass", "kg", "carbody mass M_c", gt=0)
    carbody_pitch_inertia: Q("mass moment of inertia", "kg·m²", "carbody pitch inertia J_c",
                             gt=0)
    bogie_mass: Q("mass", "kg", "bogie frame mass M_t", gt=0)
    bogie_pitch_inertia: Q("mass moment of inertia", "kg·m²", "bogie pitch inertia J_t", gt=0)
    wheelset_mass: Q("mass", "kg", "wheelset mass M_w", gt=0)
    axle_box_mass: Q("mass", "kg", "mass of one axle box M_b (two per wheelset)", ge=0)
    primary_stiffness: Q("stiffness", "N/m", "primary vertical stiffness k_1 per axle box",
                         gt=0)
    primary_damping: Q("damping", "N·s/m", "primary vertical damping c_1 per axle box", ge=0)
    secondary_stiffness: Q("stiffness", "N/m", "secondary vertical stiffness k_2 per bogie "
                           "side", gt=0)
    secondary_damping: Q("damping", "N·s/m", "secondary vertical damping c_2 per bogie side",
                         ge=0)
    bogie_centre_distance: Q("length", "m", "distance between bogie centres 2l_c", gt=0)
    wheelbase: Q("length", "m", "bogie wheelbase 2l_t", gt=0)
    car_length: Q("length", "m", "car length over couplers", gt=0)
    wheel_radius: Q("length", "m", "nominal wheel radius R", gt=0.1, lt=1.0)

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


class Consist(_Model):
    """A train: a list of vehicles, front first, coupled at their car lengths."""

    name: str
    description: str = ""
    source: str = ""
    cars: list[Vehicle] = Field(min_length=1)
    roles: list[str] = []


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
    rng = []
    for m in info.metadata:
        for attr, sym in (("gt", ">"), ("ge", "≥"), ("lt", "<"), ("le", "≤")):
            v = getattr(m, attr, None)
            if v is not None:
                rng.append(f"{sym} {v:g}")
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
                lines.append(f"{key} = {value!r}: {msg}" + (f" — {desc}" if desc else ""))
        raise ParameterError(f"invalid {where}:\n  " + "\n  ".join(lines)) from None


def read_toml_file(path: str | Path | None, what: str) -> dict:
    """Read a user TOML file (run or study file) into a dict; ``None`` gives ``{}``."""
    if path is None:
        return {}
    try:
        return tomllib.loads(Path(path).read_text(encoding="utf-8"))
    except (OSError, tomllib.TOMLDecodeError) as exc:
        raise ParameterError(f"{what} {path}: {exc}") from None


def available(kind: Literal["rails", "tracks", "vehicles", "consists"]) -> list[str]:
    """Names of the built-in parameter sets of a kind."""
    return sorted(p.name.removesuffix(".toml") for p in (_ROOT / kind).iterdir()
                  if p.name.endswith(".toml"))


def _read(kind: str, name_or_path: str | Path) -> tuple[dict, str]:
    p = Path(name_or_path)
    if p.suffix == ".toml" and p.exists():
        text, where = p.read_text(encoding="utf-8"), str(p)
    else:
        res = _ROOT / kind / f"{str(name_or_path).lower()}.toml"
        if not res.is_file():
            raise ParameterError(
                f"no {kind[:-1]} parameter set {str(name_or_path)!r}: give a .toml file or one "
                f"of {available(kind)}"  # type: ignore[arg-type]
            )
        text, where = res.read_text(encoding="utf-8"), f"built-in {kind[:-1]} {name_or_path!r}"
    try:
        return tomllib.loads(text), where
    except tomllib.TOMLDecodeError as exc:
        raise ParameterError(f"{where}: not valid TOML: {exc}") from None


def load_vehicle(name_or_path: str | Path = "a-type-metro") -> Vehicle:
    """Load a vehicle parameter set by built-in name or from a TOML file."""
    data, where = _read("vehicles", name_or_path)
    return validate(Vehicle, data, where)


def load_consist(name_or_path: str | Path = "a-type-1car") -> Consist:
    """Load a consist (train) by built-in name or from a TOML file.

    ``cars`` lists vehicle set names (or inline tables). A single vehicle name is also
    accepted and gives a one-car consist.
    """
    try:
        data, where = _read("consists", name_or_path)
    except ParameterError:
        v = load_vehicle(name_or_path)
        return Consist(name=v.name, cars=[v], roles=[""])
    data["cars"] = [load_vehicle(c).model_dump() if isinstance(c, str) else c
                    for c in data.get("cars", [])]
    return validate(Consist, data, where)


def load_rail(name_or_path: str | Path = "chn60") -> RailSection:
    """Load a rail section by built-in name or from a TOML file."""
    data, where = _read("rails", name_or_path)
    return validate(RailSection, data, where)


def load_track(name_or_path: str | Path = "shijiazhuang-line1-monolithic", **overrides) -> Track:
    """Load a track parameter set by built-in name or from a TOML file.

    The ``rail`` key may name a built-in rail (``"chn60"``) or hold a rail table inline.
    ``overrides`` replace top-level tables or keys (see :meth:`Track.with_`).
    """
    data, where = _read("tracks", name_or_path)
    rail = data.get("rail", "chn60")
    if isinstance(rail, str):
        data["rail"] = load_rail(rail).model_dump()
    track = validate(Track, data, where)
    return track.with_(**overrides) if overrides else track

