"""Unit strings in parameter files, converted to SI floats once, at load.

railseat computes in SI throughout (m, kg, s, N, Pa). Parameter files and the command
line may write a quantity with its unit, ``"40.73 MN/m"``; :func:`to_si` turns it into
``4.073e7`` and checks that the unit measures what the field expects.

Why not pint: the project needs about thirty units, each converted once per file; a
small explicit table keeps the dependency list short, gives an error message that names
the field, and cannot leak a Quantity into a numeric loop (pint is ~300x slower per
operation, see ecosystem notes).
"""

from __future__ import annotations

import re

__all__ = ["UNITS", "to_si", "parse_quantity", "UnitError"]


class UnitError(ValueError):
    """A quantity string has an unknown unit or a unit of the wrong kind."""


# unit -> (factor to SI, dimension label)
UNITS: dict[str, tuple[float, str]] = {
    # length
    "m": (1.0, "length"), "mm": (1e-3, "length"), "cm": (1e-2, "length"),
    "km": (1e3, "length"),
    # mass
    "kg": (1.0, "mass"), "t": (1e3, "mass"),
    # time / frequency
    "s": (1.0, "time"), "ms": (1e-3, "time"), "Hz": (1.0, "frequency"),
    # speed
    "m/s": (1.0, "speed"), "km/h": (1 / 3.6, "speed"),
    # force
    "N": (1.0, "force"), "kN": (1e3, "force"), "MN": (1e6, "force"),
    # stiffness (force per length)
    "N/m": (1.0, "stiffness"), "kN/m": (1e3, "stiffness"), "kN/mm": (1e6, "stiffness"),
    "MN/m": (1e6, "stiffness"), "GN/m": (1e9, "stiffness"),
    # damping (force per velocity)
    "N*s/m": (1.0, "damping"), "kN*s/m": (1e3, "damping"), "MN*s/m": (1e6, "damping"),
    # pressure / modulus, and foundation modulus (N/m^2 per m of track = Pa)
    "Pa": (1.0, "pressure"), "kPa": (1e3, "pressure"), "MPa": (1e6, "pressure"),
    "GPa": (1e9, "pressure"), "N/m^2": (1.0, "pressure"), "MN/m^2": (1e6, "pressure"),
    # density, mass per length
    "kg/m^3": (1.0, "density"), "t/m^3": (1e3, "density"),
    "kg/m": (1.0, "mass per length"),
    # section properties
    "m^2": (1.0, "area"), "cm^2": (1e-4, "area"), "mm^2": (1e-6, "area"),
    "m^4": (1.0, "second moment of area"), "cm^4": (1e-8, "second moment of area"),
    "mm^4": (1e-12, "second moment of area"),
    # inertia
    "kg*m^2": (1.0, "mass moment of inertia"), "t*m^2": (1e3, "mass moment of inertia"),
    # angles
    "rad": (1.0, "angle"), "deg": (3.141592653589793 / 180, "angle"),
    # dimensionless
    "1": (1.0, "dimensionless"), "-": (1.0, "dimensionless"), "%": (0.01, "dimensionless"),
}

_NUMBER = r"[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?"
_QUANTITY = re.compile(rf"^\s*({_NUMBER})\s*(.*?)\s*$")


def _normalise_unit(unit: str) -> str:
    u = unit.strip().replace("·", "*").replace("⋅", "*").replace(" ", "*")
    u = u.replace("**", "^").replace("²", "^2").replace("³", "^3").replace("⁴", "^4")
    u = u.replace("Ns/m", "N*s/m").replace("kNs/m", "kN*s/m")
    u = u.replace("m-1", "/m") if u.endswith("*m-1") else u
    u = u.replace("*/m", "/m")
    return u or "1"


def parse_quantity(text: str) -> tuple[float, str]:
    """Split ``"40.73 MN/m"`` into ``(40.73, "MN/m")`` (unit normalised)."""
    m = _QUANTITY.match(text)
    if not m:
        raise UnitError(f"cannot read a number and a unit from {text!r}")
    return float(m.group(1)), _normalise_unit(m.group(2))


def to_si(value: float | int | str, dimension: str | None = None, *, name: str = "value") -> float:
    """Convert a number (already SI) or a ``"number unit"`` string to an SI float.

    Parameters
    ----------
    value
        A float (taken as SI) or a string such as ``"40.73 MN/m"``, ``"80 km/h"``.
    dimension
        The dimension the field expects (a label of :data:`UNITS`, e.g. ``"stiffness"``);
        ``None`` accepts any unit.
    name
        The field name, used in error messages.
    """
    if isinstance(value, bool):
        raise UnitError(f"{name}: expected a number, got {value!r}")
    if isinstance(value, int | float):
        return float(value)
    if not isinstance(value, str):
        raise UnitError(f"{name}: expected a number or a 'number unit' string, got {value!r}")
    number, unit = parse_quantity(value)
    if unit not in UNITS:
        known = ", ".join(k for k, v in UNITS.items() if dimension is None or v[1] == dimension)
        raise UnitError(f"{name}: unknown unit {unit!r} in {value!r}; known units: {known}")
    factor, dim = UNITS[unit]
    if dimension is not None and dim != dimension:
        raise UnitError(
            f"{name}: {value!r} is a {dim}, but this field is a {dimension} "
            f"(for example: " + ", ".join(k for k, v in UNITS.items() if v[1] == dimension) + ")"
        )
    return number * factor
