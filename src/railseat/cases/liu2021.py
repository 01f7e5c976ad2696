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
from railseat.study.regression import ResponseSurface, fit_response_surface, relative_errors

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

    d = design()
    t5 = table5()
    A = fit_response_surface(d, t5["A"].to_numpy(), response="A")
    B = fit_response_surface(d, t5["B"].to_numpy(), response="B")
    return PredictionModel.from_surfaces(A, B, provenance={
        "source": f"{CITATION}, Table 5 (A, B of the paper's simulations)",
        "vehicle": "A-type metro car, fully loaded (14.8 t axle load)",
        "track": "Shijiazhuang Metro Line 1, monolithic trackbed",
        "speed_km_per_h": 80.0, "method": "regression of Table 5 by railseat",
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
    d = design()
    t5 = table5()
    printed = t5[["z1", "z2"]].to_numpy()
    # the printed design must be ours up to the authors' rounding of γ to 1.078
    if not np.allclose(printed, d.coded, atol=5e-4):
        raise RuntimeError("Table 5's coded levels do not match the rebuilt design")
    surfaces: dict[str, ResponseSurface] = {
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
    from railseat.simulation import RunConfig, simulate

    cfg = RunConfig(track="bian2014-model-test", speed=speed_kmh / 3.6, n_measured=12,
                    **({} if irregularity else {"irregularity": ()}))
    ds = simulate(cfg, progress=progress)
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
    """The whole case study from simulations: verification, sensitivity, design, report.

    ``quick`` runs a coarse version (4 measured fastenings) in well under a minute; the full
    version measures 40 fastenings. Both use the default time step. Every run of the two
    studies is cached in the study directories, so a rerun (or a resumed interrupted run)
    recomputes none of them that finished; the verification run (one simulation of a few
    seconds) is recomputed each time.
    """
    from railseat.simulation import RunConfig
    from railseat.studies import design_study, sensitivity_study

    outdir = Path(outdir)
    outdir.mkdir(parents=True, exist_ok=True)
    base = RunConfig(n_measured=4) if quick else RunConfig(n_measured=40)
    runner = {"kind": kind, "workers": workers, "scheduler": scheduler, "progress": progress}
    stage = getattr(progress, "stage", None)
    ver = verification(outdir / "verification")
    if stage:
        stage("sensitivity runs (Table 3)")
    sens = sensitivity_study(base, outdir / "sensitivity", **runner)
    if stage:
        stage("orthogonal-test runs (Table 5)")
    des = design_study(base, outdir / "design", **runner)
    report = _report(outdir, base, quick, ver, sens, des)
    return {"verification": ver, "sensitivity": sens, "design": des, "report": report,
            "base": base}


def _fmt_eq(coefs: dict) -> str:
    """The six coded coefficients as Markdown table cells."""
    terms = ["1", "z1", "z2", "z1*z2", "z1^2", "z2^2"]
    return " | ".join(f"{coefs[t]:.3f}" for t in terms)


#: The paper's classification of each Table 3 parameter (§4.2; its Fig. 10b gives no
#: numbers in the text).
PAPER_SENSITIVITY_CLASS = {
    "fastening_spacing": "main", "fastening_stiffness": "main", "fastening_damping": "little",
    "speed": "little", "axle_load": "little", "subsoil_stiffness": "almost none",
    "trackbed_modulus": "almost none",
}


def _report(outdir: Path, base, quick: bool, ver, sens, des) -> Path:
    from railseat._version import __version__

    t5 = table5()
    ours = des["table"]
    pub7 = published_eq7()
    sA, sB = des["surfaces"]["A"], des["surfaces"]["B"]
    errs = des["errors"]
    rank = sens["sensitivity"].table.sort_values("rank")
    lines = [
        "# Liu et al. (2021) reproduced by railseat",
        "",
        f"{CITATION}. railseat {__version__}; {'quick' if quick else 'full'} run: one A-type "
        f"car at {base.speed * 3.6:.0f} km/h, dt = {base.time_step * 1e3:.3g} ms, "
        f"{base.n_measured} measured fastenings, LSR by the bogie-half method (paper Fig. 3), "
        "irregularity FRA class 6 + Sato (the paper's Shanghai metro spectrum could not be "
        "sourced).",
        "",
        "Everything here was computed by railseat's own vertical model (10-DOF car, "
        "Timoshenko rail on discrete fastenings, trackbed beam, subsoil springs, Hertz "
        "contact); the paper used a 3D multibody model (UM) coupled to a solid FE "
        "trackbed-tunnel model. Differences of a few per cent in A and B are expected.",
        "",
        "## Verification (§2.3, Fig. 4)",
        "",
        "Case: the Bian et al. (2014) test track (k_f 28.5 MN/m, a 0.63 m), one A-type car at "
        "100 km/h on a smooth track, moving against static loading method — not the "
        "Shijiazhuang case of the sections below.",
        "",
        "| quantity | railseat | paper |",
        "|---|---|---|",
        f"| max. relative difference moving vs static | "
        f"{100 * ver['max_relative_difference']:.1f} % | ≈ 18 % |",
        f"| max. absolute difference | {100 * ver['max_absolute_difference']:.2f} % of the "
        f"wheel load | ≈ 1.7 % |",
    ]
    for lab in ("above a fastening", "mid-span"):
        lines.append(f"| fastenings > 1 %, load {lab} | {ver['sharing'][lab]['moving']} "
                     f"(static method: {ver['sharing'][lab]['static']}) | "
                     f"{ver['paper']['sharing'][lab]} |")
    lines += [
        "",
        "![Fig. 4 counterpart: moving against static LSR per fastening]"
        "(verification/verification_fig4.png)",
        "",
        "## Sensitivity (Table 3, Figs. 9–10)",
        "",
        f"Case: the Shijiazhuang track, one A-type car at {base.speed * 3.6:.0f} km/h, each "
        "parameter of Table 3 +10 % in turn.",
        "",
        "| rank | parameter | A | B | S^A | S^B | paper (§4.2, Fig. 10b) |",
        "|---|---|---|---|---|---|---|",
    ]
    for name, r in rank.iterrows():
        paper = PAPER_SENSITIVITY_CLASS.get(name, "—")
        lines.append(f"| {int(r['rank'])} | {name} | {r['A']:.4f} | {r['B']:.4f} | "
                     f"{r['S_A']:+.4f} | {r['S_B']:+.4f} | {paper} |")
    A0, B0 = sens["sensitivity"].A0, sens["sensitivity"].B0
    lines += [
        "",
        f"Base condition: A = {A0:.4f}, B = {B0:.4f}. Main parameters (|S| > 0.1): "
        f"{', '.join(sens['sensitivity'].main_parameters(0.1))}. Paper: {PAPER_SENSITIVITY}.",
        "",
        "![Fig. 9 counterpart: LSR curves of the sensitivity conditions with A and B]"
        "(sensitivity/fig9_sensitivity_curves.png)",
        "",
        "![Fig. 10a counterpart: LSR sensitivity, eq. 2](sensitivity/fig10a_sensitivity_lsr.png)",
        "",
        "![Fig. 10b counterpart: sensitivity of A and B, eq. 3]"
        "(sensitivity/fig10b_sensitivity_A_B.png)",
        "",
        "## Orthogonal test (Tables 4–5)",
        "",
        "| run | z1 | z2 | A railseat | A paper | B railseat | B paper |",
        "|---|---|---|---|---|---|---|",
    ]
    for i in range(len(ours)):
        r = ours.iloc[i]
        p = t5.iloc[i]
        lines.append(f"| {i + 1} | {r['z1']:+.3f} | {r['z2']:+.3f} | {r['A']:.3f} | "
                     f"{p['A']:.3f} | {r['B']:.3f} | {p['B']:.3f} |")
    lines += [
        "",
        "![Response surfaces of A and B over k_f and a](design/design_response_surfaces.png)",
        "",
        "## Regression (eqs. 7–8)",
        "",
        "Coded coefficients (eq. 7; z1 = k_f, z2 = a), railseat beside the paper:",
        "",
        "| | 1 | z1 | z2 | z1·z2 | z1² | z2² | R² |",
        "|---|---|---|---|---|---|---|---|",
        f"| A railseat | {_fmt_eq(sA.coefficients['coef'])} | {sA.r_squared:.3f} |",
        f"| A paper | {_fmt_eq(pub7.loc['A'])} | {pub7.loc['A', 'R2']:.3f} |",
        f"| B railseat | {_fmt_eq(sB.coefficients['coef'])} | {sB.r_squared:.3f} |",
        f"| B paper | {_fmt_eq(pub7.loc['B'])} | {pub7.loc['B', 'R2']:.3f} |",
        "",
        "Actual units (eq. 8):",
        "",
        f"- {sA.to_actual_units().equation()}",
        f"- {sB.to_actual_units().equation()}",
        "",
        "## Error analysis (Fig. 11a)",
        "",
        f"Maximum relative error of the regression at the design points: A "
        f"{100 * np.nanmax(np.abs(errs['A']['relative_error'])):.2f} %, B "
        f"{100 * np.nanmax(np.abs(errs['B']['relative_error'])):.2f} % "
        "(paper: 5.72 % and 5.21 %).",
        "",
        "![Fig. 11a counterpart: regression against the simulated A and B]"
        "(design/fig11a_regression_errors.png)",
        "",
        f"LSR of the prediction model against the simulation (Fig. 11b, c): largest absolute "
        f"error of the single-wheel curve over the ten runs "
        f"{100 * des['curve_errors']['single_wheel_max_abs_error'].max():.2f} % of the wheel "
        f"load (run 6: {100 * des['curve_errors'].loc[6, 'single_wheel_max_abs_error']:.2f} %; "
        "paper, run 6: < 3 %); of the fastening histories superposed from the car's wheels "
        "with the simulated wheel–rail forces "
        f"{100 * des['curve_errors']['bogie_max_abs_error'].max():.2f} % (run 6: "
        f"{100 * des['curve_errors'].loc[6, 'bogie_max_abs_error']:.2f} %; paper: < 5 %), "
        "with the static wheel loads "
        f"{100 * des['curve_errors']['bogie_static_max_abs_error'].max():.2f} %"
        + (" — larger: the dynamic wheel load from the irregularity is what a static "
           "superposition cannot know." if des['curve_errors']['bogie_static_max_abs_error']
           .max() > des['curve_errors']['bogie_max_abs_error'].max() else
           " — not larger in this run: the dynamic part of the wheel load did not matter."),
        "",
        "![Fig. 11b counterpart: predicted against simulated LSR curve]"
        "(design/fig11b_predicted_vs_simulated.png)",
        "",
        "![Fig. 11c counterpart: fastening force history, superposed against simulated]"
        "(design/fig11c_superposed_vs_simulated.png)",
        "",
        "## Remarks",
        "",
        "- The prediction model of this run is `design/prediction_model.json` "
        "(`railseat predict`, `railseat rsl`). The paper's own model, rebuilt from its "
        "Table 5, ships as the built-in model `liu2021`.",
        f"- The quadratic regression of this run has R² = {sA.r_squared:.3f} (A) and "
        f"{sB.r_squared:.3f} (B); the paper's Table 5 gives "
        f"{pub7.loc['A', 'R2']:.3f} and {pub7.loc['B', 'R2']:.3f}. With "
        f"{des['design'].kind.count('centre')} centre runs the pure-error estimate has "
        f"{des['design'].kind.count('centre') - 1} degree(s) of freedom.",
        "- The bogie-half method keeps the partner wheel's small uplift in each half; "
        "`railseat lsr --method deconvolve` removes it.",
        "",
        "- The paper's eq. (8) does not follow from its eq. (7) as printed (the labels of k_f "
        "and a are swapped in its linear and square terms); the actual-unit equations above "
        "are exact substitutions of railseat's eq. (7) (see `railseat reproduce liu2021 "
        "--from-table`).",
        "",
    ]
    path = outdir / "report.md"
    atomic_write_text(path, "\n".join(lines))
    return path
