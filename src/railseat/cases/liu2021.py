"""The case study of Liu et al. (2021): Shijiazhuang Metro Line 1, A-type car, monolithic bed.

This module holds the paper's published tables (as package data) and the recipe that
rebuilds the prediction model from them:

- :func:`table3`, :func:`table4`, :func:`table5`, :func:`published_eq7`,
  :func:`published_eq8` — the paper's numbers as printed;
- :func:`design` — the paper's orthogonal design rebuilt by railseat (k_f 20–50 MN/m,
  a 0.50–0.65 m, m_0 = 2 → γ = 1.078, Table 4);
- :func:`reproduce_from_table` — eq. (7) and eq. (8) and the error analysis from
  Table 5's A and B alone.

References
----------
Y. Liu, S. Zhang, Y. Jin, Y. Song, Shock and Vibration 2021, 5530474,
doi:10.1155/2021/5530474, §4, Tables 3–5, eqs. (7)–(8), Fig. 11(a).
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np
import pandas as pd

from railseat._results import ByKey
from railseat.cases.liu2021_data import (  # the paper's data: re-exported here
    CITATION,
    FACTORS,
    PAPER_SENSITIVITY,
    citation,
    design,
    published_eq7,
    published_eq8,
    table3,
    table4,
    table5,
)
from railseat.study.design import OrthogonalDesign

__all__ = [
    "CITATION", "FACTORS", "PAPER_SENSITIVITY", "CaseStudy", "TableReproduction",
    "Verification", "citation", "design", "published_eq7", "published_eq8", "reproduce",
    "reproduce_from_table", "table3", "table4", "table5", "verification",
]



def table5_prediction_model():
    """The paper's prediction model: eqs. (7a)/(7b) rebuilt from Table 5 (railseat fit)."""
    from railseat.prediction import PredictionModel
    from railseat.study.regression import fit_response_surface

    d = design()
    t5 = table5()
    A = fit_response_surface(d, t5["A"].to_numpy(), response="A")
    B = fit_response_surface(d, t5["B"].to_numpy(), response="B")
    return PredictionModel.from_surfaces(A, B, provenance={
        "source": f"{CITATION}, Table 5 (A, B of the paper's simulations)",
        "vehicle": "A-type metro car, fully loaded (14.8 t axle load)",
        "track": "Shijiazhuang Metro Line 1, monolithic trackbed",
        "speed_km_per_h": 80.0, "method": "regression of Table 5 by railseat",
        "track_set": "shijiazhuang-line1-monolithic", "vehicle_set": "a-type-1car",
    })


@dataclass(frozen=True, eq=False)
class TableReproduction(ByKey):
    """Eqs. (7)–(8) and the error analysis rebuilt from Table 5 (:func:`reproduce_from_table`).

    Read by attribute or by key (``res["surfaces"]``, as the dict it was): ``design``,
    ``coding`` (Table 4), ``surfaces`` ("A", "B" → ResponseSurface), ``errors``,
    ``published`` (eq. 7/8 as printed), ``files`` (what :meth:`save` wrote)."""

    design: OrthogonalDesign
    coding: pd.DataFrame
    surfaces: dict
    errors: pd.DataFrame
    published: dict
    files: list = field(default_factory=list)

    def to_frame(self) -> pd.DataFrame:
        """The design with Table 5's A and B (``design.csv``)."""
        frame = self.design.to_dataframe()
        t5 = table5()
        frame["A"] = t5["A"].to_numpy()
        frame["B"] = t5["B"].to_numpy()
        return frame

    def to_dict(self) -> dict:
        """The rebuild as plain data (``railseat reproduce liu2021 --from-table --json``)."""
        import json

        return {
            "citation": CITATION, "gamma": self.design.gamma,
            "coding": json.loads(self.coding.to_json(orient="index")),
            "regressions": {k: s.summary() for k, s in self.surfaces.items()},
            "actual_units": {
                k: {"equation": s.to_actual_units().equation(),
                    "terms": {"*".join(map(str, e)): c
                              for e, c in s.to_actual_units().terms.items()}}
                for k, s in self.surfaces.items()},
            "relative_errors": {k: self.errors[k]["relative_error"].tolist()
                                for k in self.surfaces},
            "files": [str(p) for p in self.files]}

    def save(self, directory: str | Path) -> list[Path]:
        """Write the tables (CSV) and figures (response surfaces, regression against the
        table) into ``directory``; returns the files."""
        from railseat.cases.liu2021_report import write_table_reproduction

        return write_table_reproduction(self, directory)

    def report(self) -> str:
        """The rebuilt equations beside the paper's, as text."""
        from railseat.cases.liu2021_report import table_reproduction_text

        return table_reproduction_text(self)


def reproduce_from_table(outdir: str | Path | None = None) -> TableReproduction:
    """Rebuild eqs. (7)–(8) and the error analysis from the A and B of Table 5.

    Parameters
    ----------
    outdir : path, optional
        Where to write figures (response surfaces of A and B over k_f × a; regression
        against the table) and CSV tables (:meth:`TableReproduction.save`). Nothing is
        written when ``None``.

    Returns
    -------
    TableReproduction
        ``design``, ``coding`` (Table 4 DataFrame), ``surfaces`` ({"A", "B"} →
        ResponseSurface), ``errors`` (DataFrame), ``published`` (eq. 7/8 DataFrames),
        ``files`` (paths written); read by key as well.
    """
    from railseat.study.regression import fit_response_surface, relative_errors

    d = design()
    t5 = table5()
    printed = t5[["z1", "z2"]].to_numpy()
    # the printed design must be ours up to the authors' rounding of γ to 1.078
    if not np.allclose(printed, d.coded, atol=5e-4):
        raise RuntimeError("Table 5's coded levels do not match the rebuilt design")
    surfaces: dict = {  # "A", "B" → railseat.study.regression.ResponseSurface
        name: fit_response_surface(d, t5[name].to_numpy(), response=name) for name in ("A", "B")
    }
    errors = pd.concat(
        {name: relative_errors(s) for name, s in surfaces.items()}, axis=1
    )
    out = TableReproduction(design=d, coding=d.coding_table(), surfaces=surfaces,
                            errors=errors, published={"eq7": published_eq7(),
                                                      "eq8": published_eq8()})
    return out if outdir is None else replace(out, files=out.save(outdir))


@dataclass(frozen=True, eq=False)
class Verification(ByKey):
    """The verification of §2.3 (:func:`verification`): the moving against the static
    loading method per fastening (``table``), the largest relative and absolute
    differences, the sharing counts, the paper's values, the moving-method ``curve`` and
    its run ``config``; ``files`` what :meth:`save` wrote. Read by key as well."""

    config: object
    curve: object
    table: pd.DataFrame
    max_relative_difference: float
    max_absolute_difference: float
    sharing: dict
    paper: dict
    files: list = field(default_factory=list)

    def to_frame(self) -> pd.DataFrame:
        """The per-fastening table (``verification_fig4.csv``)."""
        return self.table

    def to_dict(self) -> dict:
        """The verification as plain data (``railseat reproduce verification --json``)."""
        import json

        return {"max_relative_difference": self.max_relative_difference,
                "max_absolute_difference": self.max_absolute_difference,
                "sharing": self.sharing, "paper": self.paper,
                "table": json.loads(self.table.to_json(orient="records")),
                "files": self.files,
                "fit": self.curve.fit.as_dict() if self.curve.fit else None}

    def save(self, directory: str | Path) -> list[Path]:
        """Write the table (CSV) and the figures into ``directory``; returns the files."""
        from railseat.cases.liu2021_report import write_verification

        return write_verification(self, directory)

    def report(self) -> str:
        """The differences beside the paper's, as text."""
        from railseat.cases.liu2021_report import verification_text

        return verification_text(self)


def verification(outdir: str | Path | None = None, speed: float = 100 / 3.6,
                 irregularity: bool = False, progress=None) -> Verification:
    """The verification of §2.3 (Fig. 4): moving against static loading method.

    The ``bian2014-model-test`` track (k_f 28.5 MN/m, a 0.63 m) with one A-type car at
    ``speed`` [m/s] (default 100 km/h); the moving-method curve (bogie-half, normalised by
    the static wheel load) is evaluated at the fastenings for a load above a fastening
    (x = n) and at mid-span (x = n − ½) and compared with the static loading method on the
    same track.

    Returns a :class:`Verification`: the per-fastening table, the maximum relative and
    absolute differences (over fastenings carrying > 1 %), and the sharing counts; writes a
    figure and CSV to ``outdir`` when given (:meth:`Verification.save`).
    """
    from railseat.lsr.extract import extract_lsr
    from railseat.lsr.static import static_lsr
    from railseat.params import load_track
    from railseat.simulation import RunConfig, simulate_arrays

    cfg = RunConfig(track="bian2014-model-test", speed=speed, n_measured=12,
                    **({} if irregularity else {"irregularity": ()}))
    ds = simulate_arrays(cfg, progress=progress)  # the arrays: no xarray needed (≈ 0.4 s)
    curve = extract_lsr(ds, method="bogie-half")
    track = load_track("bian2014-model-test")
    a = track.fastening.spacing
    st = static_lsr(track, [0.0, a / 2])
    n = np.arange(-5, 6)
    rows = []
    for label, j, xs in (("above a fastening", 0, n.astype(float)),
                         ("mid-span", 1, 0.5 - n.astype(float))):
        shares = st.shares(j)
        for k, x in zip(n, xs, strict=True):
            if abs(x) > curve.x_max:  # the moving curve covers |D| ≤ 3a, as in the paper
                continue
            s_val = shares[int(k)]
            m_val = float(curve(x))
            rows.append({"load": label, "fastening": int(k), "x": float(x), "static": s_val,
                         "moving": m_val, "abs_diff": m_val - s_val,
                         "rel_diff": (m_val - s_val) / s_val if abs(s_val) > 0.01 else np.nan})
    table = pd.DataFrame(rows)
    sig = table[np.abs(table["static"]) > 0.01]
    out = Verification(
        config=cfg, curve=curve, table=table,
        max_relative_difference=float(np.nanmax(np.abs(sig["rel_diff"]))),
        max_absolute_difference=float(np.max(np.abs(table["abs_diff"]))),
        sharing={
            lab: {"static": int((table[(table.load == lab)]["static"] > 0.01).sum()),
                  "moving": int((table[(table.load == lab)]["moving"] > 0.01).sum())}
            for lab in ("above a fastening", "mid-span")},
        paper={"max_relative_difference": 0.18, "max_absolute_difference": 0.017,
               "sharing": {"above a fastening": 5, "mid-span": 6}})
    return out if outdir is None else replace(out, files=out.save(outdir))


@dataclass(frozen=True, eq=False)
class CaseStudy(ByKey):
    """The whole case study from simulations (:func:`reproduce`): the
    :class:`Verification`, the :class:`~railseat.studies.SensitivityStudy` and the
    :class:`~railseat.studies.DesignStudy`, their ``base`` run, ``quick`` and the
    ``outdir`` they were written to. Read by key as well (``res["design"]``)."""

    verification: Verification
    sensitivity: object
    design: object
    base: object
    quick: bool
    outdir: Path

    def to_frame(self) -> pd.DataFrame:
        """Our Table 5 (the design study's table)."""
        return self.design.table

    def to_dict(self) -> dict:
        """The case study as plain data (``railseat reproduce liu2021 --json``, less the
        wall time and the report's path)."""
        import json

        ver, sens, des = self.verification, self.sensitivity, self.design
        return {
            "quick": self.quick,
            "verification": {k: ver[k] for k in ("max_relative_difference",
                                                 "max_absolute_difference", "sharing")},
            "sensitivity_ranking": sens.sensitivity.ranking(),
            "table5": json.loads(des.table[["z1", "z2", "A", "B", "R2"]]
                                 .to_json(orient="records")),
            "regressions": {k: s.summary() for k, s in des.surfaces.items()},
            "prediction_model": str(Path(self.outdir) / "design" / "prediction_model.json"),
        }

    def report(self) -> str:
        """The report, Markdown (:func:`railseat.cases.liu2021_report.render_report`)."""
        from railseat.cases.liu2021_report import render_report

        return render_report(self)

    def save(self, directory: str | Path | None = None) -> Path:
        """Write ``report.md`` and ``report.html`` into ``directory`` (default the case
        study's folder, where its studies' figures are); returns the report's path."""
        from railseat.cases.liu2021_report import write_report

        return write_report(self, directory)


def reproduce(outdir: str | Path = "out/liu2021", quick: bool = False, workers: int | None = None,
              kind: str = "local", scheduler: str | None = None, progress=None
              ) -> CaseStudy:
    """The whole case study from simulations: verification, sensitivity and design (their
    tables and figures in ``outdir``); the report is rendered from this result by
    :func:`railseat.cases.liu2021_report.write_report`.

    ``quick`` runs a coarse version (4 measured fastenings) in well under a minute; the full
    version measures 40 fastenings. Both use the default time step. Every run of the two
    studies is cached in the study directories, so a rerun (or a resumed interrupted run)
    recomputes none of them that finished; the verification run (one simulation of a few
    seconds) is recomputed each time. Returns a :class:`CaseStudy`.
    """
    from railseat import plots
    from railseat.simulation import RunConfig
    from railseat.study.runner import study_pool

    outdir = Path(outdir)
    outdir.mkdir(parents=True, exist_ok=True)
    base = RunConfig(n_measured=4) if quick else RunConfig(n_measured=40)
    stage = getattr(progress, "stage", None)
    # one pool for both studies, started (and its workers warmed) first; every run of both
    # studies is queued before the verification runs here, so the workers compute while
    # this process verifies and imports; a local pool's workers (same file system) also
    # draw and write the figures once their runs are done; the studies' tables and figures
    # are then made from their finished runs
    with study_pool(kind, workers, scheduler) as pool, \
            plots.saved_by(pool.executor if kind == "local" else None):
        # (imported once the workers are starting: they warm up meanwhile)
        from railseat.studies import (
            design_specs,
            design_study,
            sensitivity_specs,
            sensitivity_study,
        )

        if stage:
            stage("study runs (Tables 5 and 3)")
        sens_dir, des_dir = outdir / "sensitivity", outdir / "design"
        # the design's runs first: its analysis (regressions, errors, four figures) is the
        # longer one, and runs while the sensitivity's runs end
        runs = pool.background([(design_specs(base)[1], des_dir),
                                (sensitivity_specs(base), sens_dir)], progress=progress)
        ver = verification(outdir / "verification")
        # every run is done then: read, not computed (a failed one is reported, not retried)
        runner = {"executor_override": pool.executor, "retry_failed": False}
        runs.wait(0)
        des = design_study(base, des_dir, **runner)
        runs.wait(1)
        sens = sensitivity_study(base, sens_dir, **runner)
    return CaseStudy(verification=ver, sensitivity=sens, design=des, base=base, quick=quick,
                     outdir=outdir)
