"""railseat: load sharing ratio and rail seat loads under moving trains.

Implements and extends Liu et al. (2021), "Multi-Factor Modeling Method of the Load
Sharing Ratio under Moving Train Loads", Shock and Vibration, doi:10.1155/2021/5530474.
All quantities are SI (m, kg, s, N, Pa) unless a name or docstring says otherwise; an
LSR is a fraction of the load of one wheel.
"""

from railseat._version import __version__

# every export is imported on first use, so that `import railseat` (and every command)
# loads only what it needs
_LAZY = {
    "LSRFit": "railseat.lsr.fit", "fit_lsr": "railseat.lsr.fit",
    "lsr_function": "railseat.lsr.fit",
    "Factor": "railseat.study.design", "OrthogonalDesign": "railseat.study.design",
    "asterisk_arm": "railseat.study.design", "orthogonal_design": "railseat.study.design",
    "ResponseSurface": "railseat.study.regression",
    "fit_response_surface": "railseat.study.regression",
    "relative_errors": "railseat.study.regression",
    "coefficient_sensitivity": "railseat.study.sensitivity",
    "lsr_sensitivity": "railseat.study.sensitivity",
    "one_at_a_time": "railseat.study.sensitivity",
    "static_lsr": "railseat.lsr.static", "static_curve": "railseat.lsr.static",
    "simulate": "railseat.simulation", "RunConfig": "railseat.simulation",
    "extract_lsr": "railseat.lsr.extract", "PredictionModel": "railseat.prediction",
    "load_track": "railseat.params", "load_consist": "railseat.params",
    "build_track": "railseat.track",
}


def __dir__() -> list[str]:
    """Every public name, the lazy ones included (tab completion shows ``simulate``)."""
    return sorted(set(globals()) | set(__all__))


def show_versions() -> dict[str, str]:
    """Versions of railseat, Python and the key dependencies (for bug reports); printed
    and returned."""
    import platform
    from importlib.metadata import PackageNotFoundError, version

    out = {"railseat": __version__, "python": platform.python_version(),
           "platform": platform.platform()}
    for dist in ("numpy", "scipy", "numba", "pydantic", "xarray", "h5netcdf", "h5py", "pandas",
                 "matplotlib", "typer", "rich", "distributed"):
        try:
            out[dist] = version(dist)
        except PackageNotFoundError:
            out[dist] = "not installed"
    for k, v in out.items():
        print(f"{k:12s} {v}")
    return out


def __getattr__(name: str):
    if name in _LAZY:
        import importlib

        return getattr(importlib.import_module(_LAZY[name]), name)
    raise AttributeError(f"module 'railseat' has no attribute {name!r}")


__all__ = [
    "Factor", "LSRFit", "OrthogonalDesign", "PredictionModel", "ResponseSurface", "RunConfig",
    "__version__", "asterisk_arm", "build_track", "coefficient_sensitivity", "extract_lsr",
    "fit_lsr", "fit_response_surface", "load_consist", "load_track", "lsr_function",
    "lsr_sensitivity", "one_at_a_time", "orthogonal_design", "relative_errors",
    "show_versions", "simulate", "static_curve", "static_lsr",
]
