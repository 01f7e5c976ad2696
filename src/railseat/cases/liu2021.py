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

import tomllib
from importlib.resources import files
from pathlib import Path

import numpy as np
import pandas as pd

from railseat.io import atomic_write_text
from railseat.study.design import Factor, OrthogonalDesign, orthogonal_design

__all__ = [
    "CITATION", "FACTORS", "citation", "design", "published_eq7", "published_eq8",
    "reproduce_from_table", "table3", "table4", "table5",
]

_DATA = files("railseat") / "data" / "liu2021"

#: The two main factors of the paper's orthogonal test (§4.2), in the units of Table 4.
FACTORS = (
    Factor("fastening_stiffness", "MN/m", 20.0, 50.0, symbol="k_f"),
    Factor("fastening_spacing", "m", 0.50, 0.65, symbol="a"),
)


def citation() -> dict:
    """Bibliographic record of the paper (title, authors, DOI …)."""
    return tomllib.loads((_DATA / "citation.toml").read_text(encoding="utf-8"))


CITATION = "Liu, Zhang, Jin & Song (2021), Shock and Vibration 5530474, doi:10.1155/2021/5530474"


def _csv(name: str, **kw) -> pd.DataFrame:
    with (_DATA / name).open("r", encoding="utf-8") as fh:
        return pd.read_csv(fh, **kw)


def table3() -> pd.DataFrame:
    """Table 3: the eight sensitivity conditions (units in the column names)."""
    return _csv("table3.csv", index_col="condition")


def table4() -> pd.DataFrame:
    """Table 4: factor level coding, as printed."""
    return _csv("table4.csv", index_col="factor")


def table5() -> pd.DataFrame:
    """Table 5: the design as printed (γ rounded to 1.078) with A, B, R² of each run."""
    return _csv("table5.csv", index_col="run")


def published_eq7() -> pd.DataFrame:
    """Coefficients of eqs. (7a), (7b) as printed (coded variables)."""
    return _csv("eq7.csv", index_col="response")


def published_eq8() -> pd.DataFrame:
    """Coefficients of eqs. (8a), (8b) as printed (k_f in MN/m, a in m)."""
    return _csv("eq8.csv", index_col="response")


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


def design() -> OrthogonalDesign:
    """The paper's design: 2 factors, full 2² cube, 4 star runs, 2 centre runs (N = 10)."""
    return orthogonal_design(FACTORS, center_runs=2)


def reproduce_from_table(outdir: str | Path | None = None) -> dict:
    """Rebuild eqs. (7)–(8) and the error analysis from the A and B of Table 5.

    Parameters
    ----------
    outdir : path, optional
        Where to write figures (response surfaces of A and B over k_f × a; regression
        against the table) and CSV tables. Nothing is written when ``None``.

    Returns
    -------
    dict
        ``design``, ``coding`` (Table 4 DataFrame), ``surfaces`` ({"A", "B"} →
        ResponseSurface), ``errors`` (DataFrame), ``published`` (eq. 7/8 DataFrames),
        ``files`` (paths written).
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
    out = {
        "design": d, "coding": d.coding_table(), "surfaces": surfaces, "errors": errors,
        "published": {"eq7": published_eq7(), "eq8": published_eq8()}, "files": [],
    }
    if outdir is not None:
        from railseat import plots

        outdir = Path(outdir)
        outdir.mkdir(parents=True, exist_ok=True)
        files_written = []
        p = outdir / "table4_coding.csv"
        atomic_write_text(p, d.coding_table().to_csv())
        files_written.append(p)
        p = outdir / "design.csv"
        frame = d.to_dataframe()
        frame["A"] = t5["A"].to_numpy()
        frame["B"] = t5["B"].to_numpy()
        atomic_write_text(p, frame.to_csv())
        files_written.append(p)
        p = outdir / "regression_errors.csv"
        atomic_write_text(p, errors.to_csv())
        files_written.append(p)
        p = outdir / "response_surfaces.png"
        plots.save(plots.response_surfaces(surfaces["A"], surfaces["B"]), p)
        files_written.append(p)
        p = outdir / "regression_vs_table.png"
        plots.save(plots.regression_vs_observed(surfaces["A"], surfaces["B"]), p)
        files_written.append(p)
        out["files"] = files_written
    return out


def verification(outdir: str | Path | None = None, speed_kmh: float = 100.0,
                 irregularity: bool = False, progress=None) -> dict:
    """The verification of §2.3 (Fig. 4): moving against static loading method.

    The ``bian2014-model-test`` track (k_f 28.5 MN/m, a 0.63 m) with one A-type car at
    ``speed_kmh``; the moving-method curve (bogie-half, normalised by the static wheel load)
    is evaluated at the fastenings for a load above a fastening (x = n) and at mid-span
    (x = n − ½) and compared with the static loading method on the same track.

    Returns a dict with the per-fastening table, the maximum relative and absolute
    differences (over fastenings carrying > 1 %), and the sharing counts; writes a figure
    and CSV to ``outdir`` when given.
    """
    from railseat.lsr.extract import extract_lsr
    from railseat.lsr.static import static_lsr
    from railseat.params import load_track
    from railseat.simulation import RunConfig, simulate_arrays

    cfg = RunConfig(track="bian2014-model-test", speed=speed_kmh / 3.6, n_measured=12,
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
    out = {
        "config": cfg, "curve": curve, "table": table,
        "max_relative_difference": float(np.nanmax(np.abs(sig["rel_diff"]))),
        "max_absolute_difference": float(np.max(np.abs(table["abs_diff"]))),
        "sharing": {
            lab: {"static": int((table[(table.load == lab)]["static"] > 0.01).sum()),
                  "moving": int((table[(table.load == lab)]["moving"] > 0.01).sum())}
            for lab in ("above a fastening", "mid-span")},
        "paper": {"max_relative_difference": 0.18, "max_absolute_difference": 0.017,
                  "sharing": {"above a fastening": 5, "mid-span": 6}},
        "files": [],
    }
    if outdir is not None:
        from railseat import plots

        outdir = Path(outdir)
        outdir.mkdir(parents=True, exist_ok=True)
        p = outdir / "verification_fig4.csv"
        atomic_write_text(p, table.to_csv(index=False))
        out["files"].append(p)
        p = outdir / "verification_fig4.png"
        plots.save(plots.verification_figure(table), p)
        out["files"].append(p)
        p = outdir / "verification_curve.png"
        plots.save(curve.plot(), p)
        out["files"].append(p)
    return out


#: The paper's printed sensitivity statement (§4.2, conclusion 2), for the report.
PAPER_SENSITIVITY = ("fastening spacing and fastening stiffness are the primary factors; "
                     "fastening damping, train speed and axle load have little influence; "
                     "subsoil stiffness and trackbed modulus have almost no effect")


def reproduce(outdir: str | Path = "out/liu2021", quick: bool = False, workers: int | None = None,
              kind: str = "local", scheduler: str | None = None, progress=None) -> dict:
    """The whole case study from simulations: verification, sensitivity and design (their
    tables and figures in ``outdir``); the report is rendered from this result by
    :func:`railseat.cases.liu2021_report.write_report`.

    ``quick`` runs a coarse version (4 measured fastenings) in well under a minute; the full
    version measures 40 fastenings. Both use the default time step. Every run of the two
    studies is cached in the study directories, so a rerun (or a resumed interrupted run)
    recomputes none of them that finished; the verification run (one simulation of a few
    seconds) is recomputed each time.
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
    return {"verification": ver, "sensitivity": sens, "design": des, "base": base,
            "quick": quick, "outdir": outdir}
