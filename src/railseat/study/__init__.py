"""Studies: one-at-a-time sensitivity, orthogonal designs, response surfaces."""

from railseat.study.design import Factor, OrthogonalDesign, asterisk_arm, orthogonal_design
from railseat.study.regression import (
    ActualPolynomial,
    DomainWarning,
    ResponseSurface,
    fit_response_surface,
    relative_errors,
)
from railseat.study.sensitivity import (
    CoefficientSensitivity,
    coefficient_sensitivity,
    lsr_sensitivity,
    one_at_a_time,
)

__all__ = [
    "ActualPolynomial", "CoefficientSensitivity", "DomainWarning", "Factor",
    "OrthogonalDesign", "ResponseSurface", "asterisk_arm", "coefficient_sensitivity",
    "fit_response_surface", "lsr_sensitivity", "one_at_a_time", "orthogonal_design",
    "relative_errors",
]
