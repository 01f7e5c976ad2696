"""Studies: one-at-a-time sensitivity, orthogonal designs, response surfaces.

The names below are looked up on first use: importing a submodule (``railseat.study.runner``
in every worker of a study's pool, ``railseat.study.parameters``) does not import the
regression's scipy.special nor the designs' pandas (about a second of each
worker's start-up).
"""

import importlib

#: public name → the submodule that defines it
_WHERE = {
    "Factor": "design", "OrthogonalDesign": "design", "asterisk_arm": "design",
    "orthogonal_design": "design",
    "ActualPolynomial": "regression", "DomainWarning": "regression",
    "ResponseSurface": "regression", "fit_response_surface": "regression",
    "relative_errors": "regression",
    "CoefficientSensitivity": "sensitivity", "coefficient_sensitivity": "sensitivity",
    "lsr_sensitivity": "sensitivity", "one_at_a_time": "sensitivity",
}

__all__ = sorted(_WHERE)


def __getattr__(name: str):
    if name in _WHERE:
        return getattr(importlib.import_module(f"{__name__}.{_WHERE[name]}"), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__():
    return sorted(set(globals()) | set(_WHERE))
