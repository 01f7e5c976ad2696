"""Load sharing ratio curves: fit, static method, classical formulas, extraction."""

from railseat.lsr.fit import LSRFit, fit_lsr, lsr_function

__all__ = ["LSRFit", "fit_lsr", "lsr_function"]
