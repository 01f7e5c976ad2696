"""Build an LSR prediction model for any track × vehicle: the paper's whole procedure.

Liu et al. (2021) §3 build their model for one track and one car; their conclusion asks for
one per track type and train type. :func:`build_model` runs the same procedure for the
track and vehicle of a base run:

1. **Sensitivity** (§3.2, eqs. 2–3): the base condition and each candidate parameter
   +10 %, one at a time; the candidates are speed, axle load and the parameters of the
   track's own layers (:data:`railseat.study.parameters.TRACK_PARAMETERS`: the ballast
   and subgrade of a ballasted track, the slab and isolators of a floating slab …).
2. **Main factors, by a stated rule**: the ``n_factors`` candidates with the largest
   importance max(|S_A|, |S_B|) (ties: the order of the candidates). The paper's choice
   of k_f and a for the monolithic trackbed follows from it.
3. **Orthogonal design** (§3.3, Table 4–5) on those factors over the ranges documented in
   the track set (``design_ranges``), else the base value ± 25 % (``ranges`` overrides),
   m₀ centre replicates.
4. **Regression** of A and B (eqs. 4–6, coded and actual units), the error analysis and
   the prediction model JSON; a report (Markdown, figures inline) that states each choice.

Every run goes through the study runner: parallel, resumable (a second call with the same
inputs recomputes nothing), on local processes or dask.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field, replace
from pathlib import Path

import pandas as pd

from railseat.io import atomic_write_text
from railseat.studies import DesignStudy, SensitivityStudy, design_study, sensitivity_study
from railseat.study import parameters as P
from railseat.study.design import Factor
from railseat.units import QUANTITIES, UNITS

__all__ = ["ModelBuild", "build_model", "build_models", "build_report_markdown",
           "candidate_parameters", "check_build_options", "check_ranges", "default_range",
           "main_factors", "parse_ranges", "write_build_report"]

#: Half-width of a factor's default range, relative to its base value.
DEFAULT_RELATIVE_RANGE = 0.25
RULE = ("the {n} candidate parameters with the largest importance max(|S_A|, |S_B|) of "
        "eq. (3), ties in the order of the candidates")


def candidate_parameters(base) -> tuple[str, ...]:
    """Speed, axle load (not for moving loads) and the parameters of the base run's track
    layers."""
    run = ("speed",) if base.vehicle == "moving-loads" else ("speed", "axle_load")
    return (*run, *P.TRACK_PARAMETERS[base.track_set().base])


def _display_unit(name: str) -> str:
    return QUANTITIES[P.quantity_name(name)].display


def _round3(x: float) -> float:
    if x == 0:
        return 0.0
    return round(x, 2 - int(math.floor(math.log10(abs(x)))))


def default_range(base, name: str, relative: float = DEFAULT_RELATIVE_RANGE) -> Factor:
    """The design range of factor ``name``: the track set's documented range
    (``design_ranges`` in its file) where it has one, else the base value × (1 ±
    ``relative``) rounded to three significant figures; in the factor's display unit."""
    from railseat.errors import InputError
    from railseat.units import quantity

    unit = _display_unit(name)
    scale = UNITS[unit][0]
    track = base.track_set()
    if name in track.design_ranges:
        qname = P.quantity_name(name)
        lo, hi = (quantity(qname, v, label=f"design_ranges.{name}") / scale
                  for v in track.design_ranges[name])
        if not hi > lo:
            raise InputError(f"track {track.name!r}: design_ranges.{name} must run from low "
                             f"to high, got {list(track.design_ranges[name])}")
        return Factor(name, unit, lo, hi, symbol=P.SYMBOLS.get(name, ""))
    v = P.value(base, name) / scale
    return Factor(name, unit, _round3(v * (1 - relative)), _round3(v * (1 + relative)),
                  symbol=P.SYMBOLS.get(name, ""))


def range_source(base, name: str, given: dict | None = None) -> str:
    """Where a factor's range comes from: 'given', 'track set' or '± 25 % of the base'."""
    track = base.track_set()
    if given and name in given:
        return "given"
    if name in track.design_ranges:
        return f"documented in the track set {track.name}"
    return f"± {100 * DEFAULT_RELATIVE_RANGE:.0f} % of the base value"


@dataclass(frozen=True, eq=False)
class ModelBuild:
    """What :func:`build_model` found and made (tables, choices, files): the
    :class:`~railseat.studies.SensitivityStudy`, the factors chosen by the rule, the
    :class:`~railseat.studies.DesignStudy` and its prediction model (:attr:`model`)."""

    case: str
    candidates: tuple[str, ...]
    sensitivity: SensitivityStudy
    factors: tuple[Factor, ...]
    rule: str
    design: DesignStudy
    files: list[Path] = field(default_factory=list)
    range_sources: dict = field(default_factory=dict)
    #: Parameters given a range (``ranges``) that the rule did not choose as main factors.
    unused_ranges: list[str] = field(default_factory=list)

    @property
    def model(self):
        """The :class:`~railseat.prediction.PredictionModel`."""
        return self.design["model"]

    def unused_range_messages(self) -> list[str]:
        """A sentence for each range given for a parameter the rule did not choose."""
        return [f"--range {name}: not used — the sensitivity step did not choose {name} as a "
                f"main factor ({self.rule}); the design varies "
                f"{', '.join(f.name for f in self.factors)}" for name in self.unused_ranges]

    def to_frame(self) -> pd.DataFrame:
        """The ranked sensitivity of A and B (S_A, S_B, importance, rank) of the build's
        candidates: the table the main factors were chosen from."""
        return sensitivity_table(self)[["S_A", "S_B", "importance", "rank"]]

    def to_dict(self, outdir: str | Path | None = None) -> dict:
        """The build as plain data (``railseat build-model --json``); the model and report
        paths are under ``outdir`` where given, else relative to the build's folder."""
        root = Path(outdir) if outdir is not None else Path()
        return {"case": self.case, "rule": self.rule,
                "ranking": self.sensitivity["sensitivity"].ranking(),
                "factors": [{"name": f.name, "unit": f.unit, "lower": f.lower,
                             "upper": f.upper} for f in self.factors],
                "regressions": {k: s.summary() for k, s in self.design["surfaces"].items()},
                "model": str(root / "design" / "prediction_model.json"),
                "report": str(root / "report.md")}

    def report(self) -> str:
        """The build report (Markdown, the figures linked relative to the build folder)."""
        return build_report_markdown(self, self.unused_ranges)

    def save(self, directory: str | Path) -> list[Path]:
        """Write what the build writes beside its runs into ``directory``: the two
        studies' tables and figures (``sensitivity/``, ``design/``, the prediction model
        among them), ``report.md``, ``build.json`` and ``report.html``; returns the
        files."""
        from railseat.report import write_html_report

        directory = Path(directory)
        studies = [*self.sensitivity.save(directory / "sensitivity"),
                   *self.design.save(directory / "design")]
        report, info = write_build_report(self, directory, self.unused_ranges)[:2]
        return [report, info, *studies, write_html_report(report)]


def _case(base) -> str:
    track = base.track_set()
    return (f"track {track.name} ({track.base}), vehicle {base.vehicle}, "
            f"{base.speed * 3.6:g} km/h")


def check_ranges(base, ranges: dict | None) -> None:
    """Refuse a design range for a parameter the base run's track (or vehicle) lacks: it
    would be silently unused."""
    for name in ranges or {}:
        try:
            P.value(base, name)
        except ValueError as exc:
            from railseat.errors import InputError

            raise InputError(f"--range {name}: {exc}") from None


def check_build_options(n_factors: int = 2, center_runs: int = 2,
                        method: str = "bogie-half") -> None:
    """Refuse a number of main factors other than 2 or 3, centre runs outside 1…20 or an
    unknown LSR extraction method, before any run."""
    from railseat.errors import InputError
    from railseat.lsr.extract import METHODS

    if not 1 <= center_runs <= 20:
        raise InputError(f"--center-runs = {center_runs}: allowed 1…20")
    if n_factors not in (2, 3):
        raise InputError(f"--factors = {n_factors}: a design of 2 or 3 main factors")
    if method not in METHODS:
        raise InputError(f"--method = {method!r}: one of {', '.join(METHODS)}")


def parse_ranges(texts) -> dict[str, Factor]:
    """Design ranges from "NAME=FROM..TO" texts with units (``--range``): name → Factor in
    the display unit of the parameter."""
    from railseat.sweep import parse_range

    given = {}
    for text in texts or []:
        r = parse_range(text, 2, what="--range")
        lo, hi = (float(v) for v in r.display()[[0, -1]])
        given[r.name] = Factor(r.name, r.display_unit, lo, hi)
    return given


def build_model(base, outdir: str | Path, *, candidates: tuple[str, ...] | None = None,
                n_factors: int = 2, ranges: dict[str, Factor] | None = None,
                center_runs: int = 2, method: str = "bogie-half", progress=None,
                **runner) -> ModelBuild:
    """Run the paper's procedure for the base run's track and vehicle (module docstring).

    Parameters
    ----------
    base : RunConfig
        The base condition (track, vehicle, speed, irregularity …).
    outdir : path
        Study directory: ``sensitivity/`` and ``design/`` (each resumable), the report.
    candidates : tuple of str, optional
        Parameters of the sensitivity step (default :func:`candidate_parameters`).
    n_factors : int
        Number of main factors of the design (2 or 3).
    ranges : dict name -> Factor, optional
        Design ranges; others default to :func:`default_range`.
    center_runs, method, progress, **runner
        As for :func:`railseat.studies.design_study`. With only ``kind``, ``workers`` and
        ``scheduler`` (or none) the build starts one pool for both of its studies and has
        its workers draw the figures (as :func:`build_models`); with an
        ``executor_override`` each study runs on that executor in turn.
    """
    outdir = Path(outdir)
    check_ranges(base, ranges)
    if set(runner) <= {"kind", "workers", "scheduler"}:  # its own pool: one for both steps
        return _build_together({"": (base, outdir, candidates, ranges)}, n_factors,
                               center_runs, method, progress, **runner)[""]
    cands = _checked_candidates(base, candidates, n_factors)
    sens = sensitivity_study(base, outdir / "sensitivity", parameters=cands, method=method,
                             progress=progress, **runner)
    build = _build_from_sensitivity(base, outdir, cands, sens, n_factors, ranges,
                                    center_runs, method, progress, **runner)
    _write_html(build, outdir)
    return build


def _write_html(build: ModelBuild, outdir: Path) -> None:
    """``report.html``: the report as one self-contained file, once its figures are
    written (a pool's workers draw them while the build goes on)."""
    from railseat.report import write_html_report

    build.files.append(write_html_report(Path(outdir) / "report.md"))


def build_models(bases: dict[str, object], outdir: str | Path, *,
                 candidates: dict[str, tuple[str, ...]] | None = None, n_factors: int = 2,
                 center_runs: int = 2, method: str = "bogie-half", progress=None,
                 kind: str = "local", workers: int | None = None,
                 scheduler: str | None = None) -> dict[str, ModelBuild]:
    """:func:`build_model` for several base runs (name → RunConfig), each into
    ``outdir/<name>``, by one pool of workers kept busy throughout: every build's
    sensitivity runs are queued at once, each build's design runs as soon as its
    sensitivity step has chosen the factors, while this process analyses the finished
    studies; a local pool's workers also draw the figures (:func:`railseat.plots.saved_by`).
    The same builds, files and resumability as one :func:`build_model` call each (each study
    is an ordinary resumable :func:`~railseat.study.runner.run_study`); the default factor
    ranges and rule of :func:`build_model`; ``candidates`` (name → parameters) as its
    ``candidates``, each build's default where not given.

    ``progress(done, failed, total)`` counts the runs of every build together (the total
    grows as the designs are queued)."""
    outdir = Path(outdir)
    stray = sorted(set(candidates or {}) - set(bases))
    if stray:
        raise ValueError(f"build_models: candidates given for {stray}, which are not among "
                         f"the builds {sorted(bases)}")
    jobs = {n: (b, outdir / n, (candidates or {}).get(n), None) for n, b in bases.items()}
    return _build_together(jobs, n_factors, center_runs, method, progress, kind, workers,
                           scheduler)


def _build_together(jobs: dict, n_factors: int, center_runs: int, method: str, progress,
                    kind: str = "local", workers: int | None = None,
                    scheduler: str | None = None) -> dict:
    """The builds ``jobs`` (name → (base, folder, candidates or None, ranges or None)) by
    one pool (see :func:`build_models`)."""
    import threading

    from railseat import plots
    from railseat.studies import design_specs, sensitivity_specs
    from railseat.study.runner import study_pool

    names = list(jobs)
    bases = {n: jobs[n][0] for n in names}
    folder = {n: Path(jobs[n][1]) for n in names}
    ranges = {n: jobs[n][3] for n in names}
    cands = {n: _checked_candidates(bases[n], jobs[n][2], n_factors) for n in names}
    lock, counts = threading.Lock(), {}

    def counter(key):
        def report(done: int, failed: int, total: int) -> None:
            with lock:
                counts[key] = (done, failed, total)
                if progress is not None:
                    progress(*(sum(c[k] for c in counts.values()) for k in range(3)))
        return report

    builds: dict[str, ModelBuild] = {}
    with study_pool(kind, workers, scheduler) as pool, \
            plots.saved_by(pool.executor if kind == "local" else None):
        sens_runs = pool.background(
            [(sensitivity_specs(bases[n], parameters=cands[n]), folder[n] / "sensitivity")
             for n in names], method=method, progress=counter("sensitivity"))
        # the runs are done when a study is read: read, not computed, failures reported
        runner = {"executor_override": pool.executor, "retry_failed": False}
        sens, design_runs = {}, {}
        for i, n in enumerate(names):
            sens_runs.wait(i)
            sens[n] = sensitivity_study(bases[n], folder[n] / "sensitivity",
                                        parameters=cands[n], method=method, **runner)
            factors = main_factors(bases[n], sens[n], cands[n], n_factors, ranges[n])
            specs = design_specs(bases[n], factors, center_runs)[1]
            design_runs[n] = pool.background([(specs, folder[n] / "design")], method=method,
                                             progress=counter(n))
        for n in names:
            design_runs[n].wait(0)
            builds[n] = _build_from_sensitivity(bases[n], folder[n], cands[n], sens[n],
                                                n_factors, ranges[n], center_runs, method,
                                                None, **runner)
    for n in names:  # the figures are written now: the pool's saving block has ended
        _write_html(builds[n], folder[n])
    return builds


def _checked_candidates(base, candidates, n_factors: int) -> tuple[str, ...]:
    """The sensitivity step's parameters, checked against the base run's track."""
    if n_factors not in (2, 3):
        raise ValueError(f"n_factors must be 2 or 3, got {n_factors}")
    cands = tuple(candidates) if candidates else candidate_parameters(base)
    for n in cands:
        P.value(base, n)  # the track has this layer (clear error otherwise)
    track = base.track_set()
    unknown_ranges = sorted(set(track.design_ranges) - set(P.PARAMETERS))
    if unknown_ranges:
        from railseat.errors import InputError

        raise InputError(f"track {track.name!r}: design_ranges names no study parameter "
                         f"{unknown_ranges}; known: {sorted(P.PARAMETERS)}")
    if len(cands) < n_factors:
        raise ValueError(f"{len(cands)} candidate parameter(s) for {n_factors} factors")
    return cands


def main_factors(base, sens: dict, cands: tuple[str, ...], n_factors: int = 2,
                 ranges: dict[str, Factor] | None = None) -> tuple[Factor, ...]:
    """Step 2 and the design ranges of step 3: the ``n_factors`` candidates of largest
    importance in the sensitivity study ``sens`` (:func:`railseat.studies.sensitivity_study`),
    each with its range (``ranges``, else :func:`default_range`)."""
    if sens["failed"]:
        from railseat.study.runner import StudyRunsFailed

        raise StudyRunsFailed("model build: sensitivity step", sens["failed"])
    table = sens["sensitivity"].table
    order = sorted(cands, key=lambda n: (-table.loc[n, "importance"], cands.index(n)))
    ranges = dict(ranges or {})
    return tuple(ranges.get(n) or default_range(base, n) for n in order[:n_factors])


def _build_from_sensitivity(base, outdir: Path, cands, sens, n_factors, ranges, center_runs,
                            method, progress, **runner) -> ModelBuild:
    """Steps 2–4 after the sensitivity step: factors, design, regressions, report."""
    factors = main_factors(base, sens, cands, n_factors, ranges)
    chosen = [f.name for f in factors]
    unknown = sorted(set(ranges or {}) - set(chosen))
    des = design_study(base, outdir / "design", factors=factors, center_runs=center_runs,
                       method=method, progress=progress, **runner)
    build = ModelBuild(case=_case(base), candidates=cands, sensitivity=sens,
                       factors=factors, rule=RULE.format(n=n_factors), design=des,
                       range_sources={n: range_source(base, n, ranges) for n in chosen},
                       unused_ranges=unknown)
    return replace(build, files=write_build_report(build, outdir, unused_ranges=unknown))


def _build_summary(build: ModelBuild) -> list[str]:
    """The report's opening summary: the factors chosen, the fit of the regressions, their
    largest errors and where the model is."""
    des = build.design
    err, cerr = des["errors"], des["curve_errors"]
    sA, sB = des["surfaces"]["A"], des["surfaces"]["B"]
    factors = ", ".join(f"{f.name} {f.lower:g}–{f.upper:g} {f.unit}" for f in build.factors)
    return ["## Summary", "",
            f"- main factors ({build.rule}): {factors}",
            f"- regressions: R² = {sA.r_squared:.3f} (A), {sB.r_squared:.3f} (B); largest "
            f"relative error A {100 * err['A']['relative_error'].abs().max():.2f} %, B "
            f"{100 * err['B']['relative_error'].abs().max():.2f} %",
            f"- LSR curve of the model against the simulations: largest error "
            f"{100 * cerr['single_wheel_max_abs_error'].max():.2f} % of the wheel load",
            "- the model: `design/prediction_model.json` (`railseat predict <that file>`), "
            "valid within the factor ranges above, at this vehicle and speed"]


def write_build_report(build: ModelBuild, outdir: str | Path,
                       unused_ranges: list[str] | None = None) -> list[Path]:
    """The build report (``report.md``, figures of both steps inline) and ``build.json``."""
    outdir = Path(outdir)
    sens, des = build.sensitivity, build.design
    t = sens["sensitivity"].table.sort_values("rank")
    files = [outdir / "report.md", outdir / "build.json"]
    atomic_write_text(files[0], build_report_markdown(build, unused_ranges))
    atomic_write_text(files[1], json.dumps({
        "case": build.case, "candidates": list(build.candidates), "rule": build.rule,
        "ranking": sens["sensitivity"].ranking(),
        "sensitivity": json.loads(t[["S_A", "S_B", "importance", "rank"]]
                                  .to_json(orient="index")),
        "factors": [{"name": f.name, "unit": f.unit, "lower": f.lower, "upper": f.upper}
                    for f in build.factors],
        "model": str(Path("design") / "prediction_model.json")}, indent=2))
    return files + [p for p in sens["files"] + des["files"] if isinstance(p, Path)]


def build_report_markdown(build: ModelBuild, unused_ranges: list[str] | None = None) -> str:
    """The text of the build report: each step's table, choice and figure."""
    sens, des = build.sensitivity, build.design
    t = sens["sensitivity"].table.sort_values("rank")
    lines = [f"# LSR prediction model — {build.case}", "",
             "The procedure of Liu et al. (2021) §3 for this track and vehicle: sensitivity "
             "of A and B to each candidate parameter (+10 %, eq. 3), the main factors by the "
             "rule below, a quadratic regression orthogonal design on them, regressions of A "
             "and B and their errors.", "", *_build_summary(build), "",
             "## 1. Sensitivity of A and B (eq. 3)", "",
             "Importance = max(\\|S_A\\|, \\|S_B\\|).", "",
             "| parameter | S_A | S_B | importance | rank |",
             "|---|---:|---:|---:|---:|"]
    for name, r in t.iterrows():
        lines.append(f"| {name} | {r['S_A']:+.3f} | {r['S_B']:+.3f} | {r['importance']:.3f} "
                     f"| {int(r['rank'])} |")
    lines += ["", "![LSR of each condition](sensitivity/fig9_sensitivity_curves.png)", "",
              "## 2. Main factors", "", f"Rule: {build.rule}.", ""]
    for f in build.factors:
        src = build.range_sources.get(f.name)
        lines.append(f"- **{f.name}**: {f.lower:g}–{f.upper:g} {f.unit}"
                     + (f" (range {src})" if src else ""))
    if unused_ranges:
        lines += ["", f"Ranges given for parameters not chosen (unused): "
                  f"{', '.join(unused_ranges)}."]
    lines += ["", "## 3. Orthogonal design and regression", "",
              "| run | " + " | ".join(f"{f.name} [{f.unit}]" for f in build.factors)
              + " | A | B | R² |", "|---" * (len(build.factors) + 4) + "|"]
    table = des["table"]
    cols = [f"{f.name} [{f.unit}]" for f in build.factors]
    for i, (_, r) in enumerate(table.iterrows()):
        vals = " | ".join(f"{r[c]:.4g}" for c in cols)
        lines.append(f"| {i + 1} | {vals} | {r['A']:.4f} | {r['B']:.4f} | {r['R2']:.3f} |")
    lines.append("")
    for s in des["surfaces"].values():
        lines += [f"- {s.equation()}", f"  - actual units: {s.to_actual_units().equation()}"]
    err = des["errors"]
    cerr = des["curve_errors"]
    lines += ["", "## 4. Errors", "",
              f"- largest relative error of the regression: A "
              f"{100 * err['A']['relative_error'].abs().max():.2f} %, B "
              f"{100 * err['B']['relative_error'].abs().max():.2f} %",
              f"- single-wheel LSR curve: largest |γ_model − γ_sim| "
              f"{100 * cerr['single_wheel_max_abs_error'].max():.2f} % of the wheel load",
              f"- rail seat load history by superposition (simulated wheel–rail forces): "
              f"largest error {100 * cerr['bogie_max_abs_error'].max():.2f} % of the static "
              "wheel load",
              "", "![regression errors](design/fig11a_regression_errors.png)", "",
              "![predicted vs simulated](design/fig11b_predicted_vs_simulated.png)", "",
              "![superposed vs simulated](design/fig11c_superposed_vs_simulated.png)", "",
              "The model: `design/prediction_model.json` (load it with "
              "`railseat predict <that file>`); its validity domain is the design "
              "ranges above, at this vehicle and speed."]
    return "\n".join(lines) + "\n"


def sensitivity_table(build: ModelBuild) -> pd.DataFrame:
    """The ranked sensitivity table of the build (for printing)."""
    return build.sensitivity["sensitivity"].table.sort_values("rank")
