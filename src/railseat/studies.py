"""The paper's two studies, from simulations: sensitivity (Table 3) and orthogonal test (Table 5).

Built from the study building blocks (:mod:`railseat.study`: runner, design, regression,
sensitivity) and producing a :class:`~railseat.prediction.PredictionModel`; study files
(TOML) are read by :func:`load_study`.

- :func:`sensitivity_specs` / :func:`sensitivity_study`: the base condition and each
  parameter +10 % (the paper's Table 3: speed, axle load, k_f, c_f, a, E_t, k_s), the LSR
  fits of every run, eq. (2) curves and eq. (3) indices, the ranking, Fig. 10.
- :func:`design_specs` / :func:`design_study`: the quadratic regression orthogonal design
  of any factors (default k_f 20–50 MN/m, a 0.50–0.65 m, m₀ = 2), A and B of every run (our
  Table 5), the coded and actual-unit regressions (our eq. 7 and 8), the error analysis
  (Fig. 11a) and a :class:`~railseat.prediction.PredictionModel`.

Centre-point replicates of a design use different irregularity seeds (base seed + k), so
they are genuine replicates of the random track and give a pure-error estimate.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import ClassVar, Literal

import numpy as np
import pandas as pd
from pydantic import Field

from railseat._results import ByKey
from railseat.errors import InputError
from railseat.params import StrictModel, read_toml_file, validate
from railseat.prediction import PredictionModel
from railseat.simulation import RunConfig
from railseat.studies_report import write_design, write_sensitivity  # (their old home)
from railseat.study import parameters as P
from railseat.study.design import Factor, orthogonal_design
from railseat.study.regression import fit_response_surface, relative_errors
from railseat.study.runner import RunSpec, StudyRunsFailed, run_hash, run_study
from railseat.study.sensitivity import coefficient_sensitivity, lsr_sensitivity

__all__ = ["DEFAULT_FACTORS", "TABLE3_PARAMETERS", "DesignStudy", "SensitivityStudy",
           "StudyConfig", "design_specs", "design_study", "load_study", "sensitivity_specs",
           "sensitivity_study", "write_design", "write_sensitivity"]

TABLE3_PARAMETERS = ("speed", "axle_load", "fastening_stiffness", "fastening_damping",
                     "fastening_spacing", "trackbed_modulus", "subsoil_stiffness")

DEFAULT_FACTORS = (
    Factor("fastening_stiffness", "MN/m", 20.0, 50.0, symbol="k_f"),
    Factor("fastening_spacing", "m", 0.50, 0.65, symbol="a"),
)

LABELS = P.SYMBOLS


@dataclass(frozen=True, eq=False)
class SensitivityStudy(ByKey):
    """The one-at-a-time study (:func:`sensitivity_study`): Table 3, eqs. (2)–(3).

    Read by attribute or by key (``res["sensitivity"]``, as the dict it was).

    Attributes
    ----------
    conditions : DataFrame
        Our Table 3: each condition's parameter values [SI].
    coefficients : DataFrame
        A, B, R² and the peak LSR of each condition (``status``, ``error`` for a failed one).
    sensitivity : CoefficientSensitivity
        Eq. (3): S_A, S_B, importance and rank of each parameter.
    lsr_sensitivity : DataFrame
        Eq. (2) on the x grid, where the base LSR exceeds 1 %.
    curves : dict
        Label → (x, mean curve, A, B) of each condition (Fig. 9).
    study : StudyResult
        The runner's result.
    failed : dict
        Label → reason of each failed run.
    case : str
    files : list of Path
        What :meth:`save` wrote (empty until saved).
    """

    conditions: pd.DataFrame
    coefficients: pd.DataFrame
    sensitivity: object
    lsr_sensitivity: pd.DataFrame
    curves: dict
    study: object
    failed: dict
    case: str
    files: list = field(default_factory=list)

    def to_frame(self) -> pd.DataFrame:
        """The sensitivity of A and B (eq. 3), ranked: S_A, S_B, importance, rank … per
        parameter."""
        return self.sensitivity.table.sort_values("rank")

    def to_dict(self) -> dict:
        """The study as plain data (``railseat sensitivity --json``)."""
        return {"coefficients": json.loads(self.coefficients.to_json(orient="index")),
                "sensitivity": json.loads(self.to_frame().to_json(orient="index")),
                "ranking": self.sensitivity.ranking(), "failed": self.failed,
                "files": self.files}

    def save(self, directory: str | Path) -> list[Path]:
        """Write the tables (CSV) and figures (Figs. 9, 10a, 10b) into ``directory``
        (:func:`railseat.studies_report.write_sensitivity`); returns the files."""
        from railseat.studies_report import write_sensitivity

        return write_sensitivity(self, directory)

    def report(self) -> str:
        """The study in Markdown: the coefficients of each condition, the ranked
        sensitivity."""
        from railseat.studies_report import sensitivity_markdown

        return sensitivity_markdown(self)


@dataclass(frozen=True, eq=False)
class DesignStudy(ByKey):
    """The orthogonal test (:func:`design_study`): Table 5, eqs. (7)–(8), Fig. 11.

    Read by attribute or by key (``res["table"]``, as the dict it was).

    Attributes
    ----------
    design : OrthogonalDesign
    table : DataFrame
        Our Table 5: the design with A, B, R² and the run hash of each run.
    surfaces : dict
        "A", "B" → :class:`~railseat.study.regression.ResponseSurface`.
    errors : DataFrame
        The regressions' relative errors at each run (Fig. 11a).
    curve_errors : DataFrame
        The model's LSR and superposed histories against each run (Fig. 11b, c).
    example : dict
        The data of Figs. 11(b, c) for one run.
    model : PredictionModel
    study : StudyResult
    files : list of Path
        What :meth:`save` wrote (empty until saved).
    """

    design: object
    table: pd.DataFrame
    surfaces: dict
    errors: pd.DataFrame
    curve_errors: pd.DataFrame
    example: dict
    model: PredictionModel
    study: object
    files: list = field(default_factory=list)

    def to_frame(self) -> pd.DataFrame:
        """Table 5: the design points (coded and actual), A, B, R² and hash of each run."""
        return self.table

    def to_dict(self, directory: str | Path | None = None) -> dict:
        """The study as plain data (``railseat design --json``); ``model`` is the path of
        the prediction model in ``directory`` (where given)."""
        return {"table": json.loads(self.table.drop(columns="kind").to_json(orient="records")),
                "regressions": {k: s.summary() for k, s in self.surfaces.items()},
                "model": None if directory is None
                else str(Path(directory) / "prediction_model.json"),
                "files": self.files}

    def save(self, directory: str | Path) -> list[Path]:
        """Write the tables (CSV), the prediction model (JSON) and the figures (response
        surfaces, Figs. 11a–c) into ``directory``
        (:func:`railseat.studies_report.write_design`); returns the files."""
        from railseat.studies_report import write_design

        return write_design(self, directory)

    def report(self) -> str:
        """The study in Markdown: Table 5, the regressions and their errors."""
        from railseat.studies_report import design_markdown

        return design_markdown(self)


def sensitivity_specs(base, change: float = 0.10,
                      parameters: tuple[str, ...] = TABLE3_PARAMETERS) -> list[RunSpec]:
    """Condition 1 = base; condition j + 1 = parameter j × (1 + change)."""
    specs = [RunSpec("base", base)]
    for name in parameters:
        specs.append(RunSpec(name, P.apply(base, name, P.value(base, name) * (1 + change))))
    return specs


def _ab(rec: dict, label: str) -> tuple[float, float]:
    if rec.get("status") != "done":
        raise StudyRunsFailed("sensitivity study (the base condition is needed for every "
                              "index)", {label: rec.get("error")})
    r = rec["result"]
    return r["fit_A"], r["fit_B"]


def sensitivity_study(base, outdir: str | Path, change: float = 0.10,
                      parameters: tuple[str, ...] = TABLE3_PARAMETERS, method: str = "bogie-half",
                      save: bool = True, **runner) -> SensitivityStudy:
    """Run the one-at-a-time study (its runs in ``outdir``, resumable) and, with ``save``,
    write its tables and figures there (:meth:`SensitivityStudy.save`).

    Returns a :class:`SensitivityStudy`: ``conditions`` (our Table 3, SI),
    ``coefficients`` (A, B, R² per condition), ``sensitivity``
    (:class:`~railseat.study.sensitivity.CoefficientSensitivity`), ``lsr_sensitivity``
    (eq. 2 on the x grid), ``study`` (runner result), ``files`` (what was saved).
    """
    outdir = Path(outdir)
    specs = sensitivity_specs(base, change, parameters)
    res = run_study(specs, outdir, method=method, **runner)
    conditions = pd.DataFrame(
        [{"condition": i + 1, "label": s.label, "hash": s.hash,
          **{f"{n} [{P.PARAMETERS[n][0]}]": P.value(s.config, n) for n in parameters}}
         for i, s in enumerate(specs)]).set_index("condition")
    coeffs = []
    for i, s in enumerate(specs):
        rec = res.records[s.label]
        row = {"condition": i + 1, "label": s.label, "status": rec.get("status")}
        if rec.get("status") == "done":
            r = rec["result"]
            row.update({"A": r["fit_A"], "B": r["fit_B"], "R2": r["fit_r_squared"],
                        "peak_lsr": r["peak_lsr_mean_curve"]})
        else:
            row["error"] = rec.get("error")
        coeffs.append(row)
    coeffs = pd.DataFrame(coeffs).set_index("condition")
    A0, B0 = _ab(res.records["base"], "base")
    done = [n for n in parameters if res.records[n].get("status") == "done"]
    sens = coefficient_sensitivity(
        (A0, B0), {n: _ab(res.records[n], n) for n in done},
        {n: P.value(base, n) for n in done},
        {n: P.value(specs[1 + parameters.index(n)].config, n) for n in done})
    x = np.asarray(res.records["base"]["result"]["curve_x"])
    g0 = np.asarray(res.records["base"]["result"]["curve_mean"], dtype=float)
    eq2 = {"x": x}
    for n in done:
        g1 = np.asarray(res.records[n]["result"]["curve_mean"], dtype=float)
        s = lsr_sensitivity(g0, g1, P.value(base, n), P.value(specs[1 + parameters.index(n)]
                                                                 .config, n), n)
        eq2[n] = np.where(g0 > 0.01, s, np.nan)  # only where the LSR exceeds 1 %
    eq2 = pd.DataFrame(eq2)
    curves = {}
    for i, s in enumerate(specs):
        rec = res.records[s.label]
        if rec.get("status") == "done":
            r = rec["result"]
            name = "base" if s.label == "base" else f"{LABELS.get(s.label, s.label)} "
            name += "" if s.label == "base" else f"+{100 * change:g} %"
            curves[f"{i + 1} {name}"] = (r["curve_x"], r["curve_mean"], r["fit_A"], r["fit_B"])
    out = SensitivityStudy(conditions=conditions, coefficients=coeffs, sensitivity=sens,
                           lsr_sensitivity=eq2, curves=curves, study=res,
                           failed=res.failures(),
                           case=f"{base.vehicle}, {base.speed * 3.6:.0f} km/h, {base.track}")
    return replace(out, files=out.save(outdir)) if save else out


def design_specs(base, factors=DEFAULT_FACTORS, center_runs: int = 2, fraction: str = "full"):
    """The orthogonal design and one run per design point (centre replicates reseeded)."""
    d = orthogonal_design(list(factors), center_runs=center_runs, fraction=fraction)
    for f in d.factors:
        if f.name not in P.PARAMETERS:
            raise ValueError(f"design factor {f.name!r} is not a study parameter; known: "
                             f"{sorted(P.PARAMETERS)}")
    specs = []
    k_centre = 0
    for i, (row, kind) in enumerate(zip(d.actual, d.kind, strict=True)):
        cfg = base
        for f, v in zip(d.factors, row, strict=True):
            cfg = P.apply(cfg, f.name, P.to_si_value(f.name, v, f.unit))
        if kind == "centre":
            cfg = cfg.replace(seed=base.seed + k_centre)
            k_centre += 1
        specs.append(RunSpec(f"run{i + 1}", cfg))
    return d, specs


def design_study(base, outdir: str | Path, factors=DEFAULT_FACTORS, center_runs: int = 2,
                 fraction: str = "full", method: str = "bogie-half", save: bool = True,
                 **runner) -> DesignStudy:
    """Run the orthogonal test from simulations (its runs in ``outdir``, resumable):
    regressions, errors, prediction model, as a :class:`DesignStudy`; with ``save`` its
    tables, model and figures are written there too (:meth:`DesignStudy.save`)."""
    from railseat._version import __version__

    outdir = Path(outdir)
    d, specs = design_specs(base, factors, center_runs, fraction)
    res = run_study(specs, outdir, method=method, **runner)
    if res.failures():
        raise StudyRunsFailed("design study (the regression needs every run)", res.failures())
    A = np.array([res.records[s.label]["result"]["fit_A"] for s in specs])
    B = np.array([res.records[s.label]["result"]["fit_B"] for s in specs])
    R2 = np.array([res.records[s.label]["result"]["fit_r_squared"] for s in specs])
    table = d.to_dataframe()
    table["A"], table["B"], table["R2"] = A, B, R2
    table["hash"] = [s.hash for s in specs]
    sA = fit_response_surface(d, A, "A")
    sB = fit_response_surface(d, B, "B")
    errors = pd.concat({"A": relative_errors(sA), "B": relative_errors(sB)}, axis=1)
    study_hash = run_hash(base)  # provenance: the base configuration
    model = PredictionModel.from_surfaces(sA, sB, provenance={
        "vehicle": base.vehicle, "track": base.track, "speed_m_per_s": base.speed,
        "speed_km_per_h": base.speed * 3.6, "method": method,
        "base_config_hash": study_hash, "run_hashes": [s.hash for s in specs],
        "railseat_version": __version__,
    })
    curve_err, example = _prediction_errors(model, d, specs, res, outdir)
    out = DesignStudy(design=d, table=table, surfaces={"A": sA, "B": sB}, errors=errors,
                      curve_errors=curve_err, example=example, model=model, study=res)
    return replace(out, files=out.save(outdir)) if save else out


def _prediction_errors(model, d, specs, res, outdir: Path) -> tuple[pd.DataFrame, dict]:
    """Fig. 11(b, c): the model's LSR against each run's simulated LSR.

    ``single_wheel``: max |γ_model(x) − γ_sim(x)| over |x| ≤ 3 (the run's mean extracted
    curve); ``bogie``: max |Σ_j P_j(t) γ_model(x_j(t)) − F_sim(t)| / P₀ over the measured
    fastenings' histories, with the simulated wheel–rail forces P_j(t) (superposition of the
    single-wheel curve for the car's wheels); ``bogie_static``: the same with static P₀.
    Also returns the data of Fig. 11(b, c) for run 6 (as the paper), or the last run.
    """
    from railseat.io import read_arrays
    from railseat.lsr.fit import lsr_function
    from railseat.lsr.superpose import superpose_rsl

    rows = []
    pick = 5 if len(specs) > 5 else len(specs) - 1
    example: dict = {}
    for i, s in enumerate(specs):
        vals = {f.name: v * f.si_per_unit for f, v in zip(d.factors, d.actual[i], strict=True)}
        p = model.predict(**vals, check_domain=False)
        A, B = float(p.A), float(p.B)
        r = res.records[s.label]["result"]
        x = np.asarray(r["curve_x"])
        g = np.asarray(r["curve_mean"], dtype=float)
        ok = np.isfinite(g) & (np.abs(x) <= 3)
        single = float(np.max(np.abs(lsr_function(x[ok], A, B) - g[ok])))
        # the study's own result files, read through h5py (xarray's open is ≈ 20× slower)
        ds = read_arrays(outdir / "runs" / f"{s.hash}.nc",
                         ("fastening_force", "static_wheel_load", "wheel_rail_force",
                          "wheel_position"))
        zone = ds.values("in_zone")
        F = ds.values("fastening_force")[:, zone]
        P0 = ds.values("static_wheel_load")
        Pd = ds.values("wheel_rail_force")
        a = float(ds.attrs["fastening_spacing"])
        xw, xf = ds.values("wheel_position"), ds.values("fastening_x")[zone]

        def gam(xx, A=A, B=B):
            return lsr_function(xx, A, B)

        Rd, Rs = superpose_rsl(gam, xw, xf, a, Pd, P0)  # the curve evaluated once
        if i == pick:
            j = F.shape[1] // 2
            example = {"run": i + 1, "x": x[ok], "g": g[ok], "A": A, "B": B,
                       "t": ds.values("time"), "F": F[:, j], "Rd": Rd[:, j], "Rs": Rs[:, j],
                       "fastening": int(ds.values("fastening")[zone][j])}
        rows.append({"run": i + 1, "A_model": A, "B_model": B,
                     "single_wheel_max_abs_error": single,
                     "bogie_max_abs_error": float(np.max(np.abs(Rd - F)) / P0.max()),
                     "bogie_static_max_abs_error": float(np.max(np.abs(Rs - F)) / P0.max())})
    return pd.DataFrame(rows).set_index("run"), example


# --------------------------------------------------------------------------- study files
# Example study file:
#
#     outdir = "out/design"
#     method = "bogie-half"          # LSR extraction method
#     center_runs = 2                # design only
#     [[factors]]                    # design only (default: k_f 20–50 MN/m, a 0.50–0.65 m)
#     name = "fastening_stiffness"
#     unit = "MN/m"
#     lower = 20
#     upper = 50
#     [base]                         # any RunConfig field; defaults = the reference case
#     speed = "80 km/h"


class StudyConfig(StrictModel):
    """A study file: the base run (a run-file table) and the study's own settings."""

    outdir: str | None = Field(None, description="study directory (default out/sensitivity "
                               "or out/design; -o overrides)")
    method: Literal["single", "bogie-half", "deconvolve"] = Field(
        "bogie-half", description="LSR extraction method of every run")
    change: float = Field(0.10, gt=-0.5, lt=1.0, description="relative change of each "
                          "parameter [-] (the paper: +10 %)")
    parameters: tuple[str, ...] = Field(
        TABLE3_PARAMETERS, description="sensitivity: the study parameters changed one at a "
        "time (the paper's Table 3)")
    factors: tuple[Factor, ...] = Field(  # validated by Factor.__post_init__
        DEFAULT_FACTORS, description="design: the factors (name, unit, lower, upper, "
        "symbol); default k_f 20–50 MN/m and a 0.50–0.65 m")
    center_runs: int = Field(2, ge=1, le=20, description="design: centre-point replicates "
                             "m_0 (each with its own irregularity seed)")
    fraction: Literal["full", "half"] = Field(
        "full", description="design: full factorial cube or a resolution ≥ V half fraction "
        "(m ≥ 5)")
    base: RunConfig = Field(default_factory=RunConfig, description="the base run: any "
                            "run-file key")

    #: The keys only one of the two study commands uses.
    USED_ONLY_BY: ClassVar[dict[str, tuple[str, ...]]] = {
        "sensitivity": ("change", "parameters"),
        "design": ("factors", "center_runs", "fraction")}

    def refuse_unused(self, command: str, where: str = "study file") -> None:
        """Refuse the keys given in the file that ``command`` (``sensitivity`` or
        ``design``) does not use, naming the command that would."""
        other = next(c for c in self.USED_ONLY_BY if c != command)
        given = [k for k in self.USED_ONLY_BY[other] if k in self.model_fields_set]
        if given:
            raise InputError(f"{where}: {', '.join(given)} {'is' if len(given) == 1 else 'are'}"
                             f" used only by `railseat {other}`, not by `railseat {command}`: "
                             "remove it, or run that command")


def load_study(path: str | Path | None = None, **overrides) -> StudyConfig:
    """Read a study file (TOML); missing fields take the paper's study on the reference case."""
    from railseat.simulation import resolve_run_paths

    data = read_toml_file(path, "study file")
    if path is not None and isinstance(data.get("base"), dict):
        data["base"] = resolve_run_paths(data["base"], Path(path).resolve().parent)
    data.update({k: v for k, v in overrides.items() if v is not None})
    return validate(StudyConfig, data, f"study file {path}" if path else "study")
