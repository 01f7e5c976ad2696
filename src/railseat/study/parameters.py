"""Study parameters: names a track engineer uses, mapped onto a run configuration.

Every parameter has an SI unit; :func:`apply` returns a copy of a
:class:`~railseat.simulation.RunConfig` with the parameter set to a value, and
:func:`value` reads it back. The names are those of the paper's Table 3.
"""

from __future__ import annotations

from railseat.params import load_consist, load_track
from railseat.units import UNITS, quantity

__all__ = ["PARAMETERS", "apply", "value", "to_si_value"]

#: name -> (SI unit, description)
PARAMETERS = {
    "speed": ("m/s", "train speed v"),
    "axle_load": ("kg", "static axle load m_a (every rigid-body mass scaled)"),
    "fastening_stiffness": ("N/m", "fastening stiffness k_f"),
    "fastening_damping": ("N*s/m", "fastening damping c_f"),
    "fastening_spacing": ("m", "fastening spacing a"),
    "trackbed_modulus": ("Pa", "trackbed Young's modulus E_t"),
    "subsoil_stiffness": ("N/m", "subsoil spring stiffness k_s"),
}

_TRACK_KEYS = {
    "fastening_stiffness": ("fastening", "stiffness"),
    "fastening_damping": ("fastening", "damping"),
    "fastening_spacing": ("fastening", "spacing"),
    "trackbed_modulus": ("trackbed", "youngs_modulus"),
    "subsoil_stiffness": ("subsoil", "stiffness"),
}


def _check(name: str) -> None:
    if name not in PARAMETERS:
        raise ValueError(f"unknown study parameter {name!r}; known: {sorted(PARAMETERS)}")


def to_si_value(name: str, number: float, unit: str) -> float:
    """Convert ``number`` in ``unit`` to the SI unit of parameter ``name``."""
    _check(name)
    si_unit = PARAMETERS[name][0]
    if unit not in UNITS or UNITS[unit][1] != UNITS[si_unit][1]:
        raise ValueError(f"{name}: unit {unit!r} is not a unit of {UNITS[si_unit][1]} "
                         f"(SI: {si_unit})")
    return float(number) * UNITS[unit][0]


def _base_axle_load(cfg) -> float:
    consist = load_consist(cfg.vehicle)
    return consist.cars[0].axle_load


def value(cfg, name: str) -> float:
    """Value of parameter ``name`` in run configuration ``cfg`` [SI]."""
    _check(name)
    if name == "speed":
        return float(cfg.speed)
    if name == "axle_load":
        return cfg.axle_load if cfg.axle_load is not None else \
            _base_axle_load(cfg) * cfg.mass_factor
    table, key = _TRACK_KEYS[name]
    track = load_track(cfg.track, **cfg.track_overrides) if cfg.track_overrides \
        else load_track(cfg.track)
    return float(getattr(getattr(track, table), key))


def apply(cfg, name: str, new_value: float):
    """Copy of ``cfg`` with parameter ``name`` set to ``new_value`` [SI]."""
    _check(name)
    new_value = quantity(name, new_value)  # type, unit, finiteness and plausibility
    if name == "speed":
        return cfg.replace(speed=new_value)
    if name == "axle_load":
        return cfg.replace(axle_load=new_value, mass_factor=1.0)
    table, key = _TRACK_KEYS[name]
    overrides = {k: dict(v) if isinstance(v, dict) else v for k, v in cfg.track_overrides.items()}
    overrides.setdefault(table, {})[key] = new_value
    new = cfg.replace(track_overrides=overrides)
    load_track(new.track, **overrides)  # validates (raises ParameterError with the key)
    return new
