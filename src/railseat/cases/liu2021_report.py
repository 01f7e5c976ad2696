"""The report of the Liu et al. (2021) case study: rendering only.

:func:`render_report` turns the result of :func:`railseat.cases.liu2021.reproduce` into
Markdown with the figures inline and the paper's values beside railseat's in every table;
:func:`write_report` writes it. Nothing here computes a result.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from railseat.cases.liu2021_data import CITATION, PAPER_SENSITIVITY, published_eq7, table5
from railseat.io import atomic_write_text

__all__ = ["PAPER_SENSITIVITY_CLASS", "render_report", "table_reproduction_parts",
           "table_reproduction_text",
           "verification_text", "write_report", "write_table_reproduction",
           "write_verification"]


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


def render_report(res: dict) -> str:
    """The case-study report (Markdown, figures inline) rendered from the result of
    :func:`railseat.cases.liu2021.reproduce`; computes nothing."""
    from railseat._version import __version__

    base, quick = res["base"], res["quick"]
    ver, sens, des = res["verification"], res["sensitivity"], res["design"]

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
        "## Summary",
        "",
        f"- regressions (eq. 7): R² = {sA.r_squared:.3f} (A), {sB.r_squared:.3f} (B); the "
        f"paper's {pub7.loc['A', 'R2']:.3f} and {pub7.loc['B', 'R2']:.3f}",
        f"- largest relative error of the regression: A "
        f"{100 * np.nanmax(np.abs(errs['A']['relative_error'])):.2f} %, B "
        f"{100 * np.nanmax(np.abs(errs['B']['relative_error'])):.2f} % (paper: 5.72 % and "
        "5.21 %)",
        f"- sensitivity (eq. 3), the three largest: {', '.join(rank.index[:3])} (paper: fastening "
        "stiffness and spacing)",
        "- the model of this run: `design/prediction_model.json`",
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
    return "\n".join(lines)


def write_report(res: dict, outdir: str | Path | None = None) -> Path:
    """Write ``report.md`` into the case study's folder (atomically); returns its path."""
    path = Path(outdir or res["outdir"]) / "report.md"
    atomic_write_text(path, render_report(res))
    from railseat.report import write_html_report

    write_html_report(path)  # report.html beside it: the same, figures embedded
    return path


# --------------------------------------------------------------------------- the parts
def write_table_reproduction(res, outdir: str | Path) -> list[Path]:
    """The files of :func:`railseat.cases.liu2021.reproduce_from_table`: Table 4's coding,
    the design with Table 5's A and B, the regression errors (CSV), the response surfaces
    and the regression against the table (PNG)."""
    from railseat import plots

    outdir = Path(outdir)
    outdir.mkdir(parents=True, exist_ok=True)
    sA, sB = res["surfaces"]["A"], res["surfaces"]["B"]
    files = []
    for name, df in (("table4_coding.csv", res["design"].coding_table()),
                     ("design.csv", res.to_frame()), ("regression_errors.csv", res["errors"])):
        files.append(atomic_write_text(outdir / name, df.to_csv()))
    for name, fig in (("response_surfaces.png", plots.response_surfaces(sA, sB)),
                      ("regression_vs_table.png", plots.regression_vs_observed(sA, sB))):
        plots.save(fig, outdir / name)
        files.append(outdir / name)
    return files


def write_verification(res, outdir: str | Path) -> list[Path]:
    """The files of :func:`railseat.cases.liu2021.verification`: the per-fastening table
    (CSV), Fig. 4 and the moving-method curve (PNG)."""
    from railseat import plots

    outdir = Path(outdir)
    outdir.mkdir(parents=True, exist_ok=True)
    files = [atomic_write_text(outdir / "verification_fig4.csv",
                               res["table"].to_csv(index=False))]
    for name, fig in (("verification_fig4.png", plots.verification_figure(res["table"])),
                      ("verification_curve.png", res["curve"].plot())):
        plots.save(fig, outdir / name)
        files.append(outdir / name)
    return files


def table_reproduction_parts(res) -> dict[str, list[str]]:
    """The lines of :func:`table_reproduction_text` in three parts: ``head`` (the citation
    and the design), ``equations`` (eqs. 7 and 8, the paper's coefficients beside eq. 7)
    and ``lack_of_fit``."""
    d = res["design"]
    head = [f"Liu et al. 2021 — {CITATION}",
            f"Orthogonal design: m = {d.m}, m_c = {d.n_runs - 2 * d.m - d.center_runs}, "
            f"m_0 = {d.center_runs}, N = {d.n_runs}, star arm γ = {d.gamma:.4f} (eq. 5)"]
    surfaces = res["surfaces"]
    eqs = [f"eq. 7{'a' if name == 'A' else 'b'}  {s.equation()}"
           f"  (adj. R² = {s.adj_r_squared:.3f})" for name, s in surfaces.items()]
    pub7 = res["published"]["eq7"]
    eqs += [f"   paper: {name}^ = " + ", ".join(f"{c}: {pub7.loc[name, c]:g}"
                                                for c in pub7.columns) for name in surfaces]
    eqs += [f"eq. 8{'a' if name == 'A' else 'b'}  {s.to_actual_units().equation(digits=4)}"
            for name, s in surfaces.items()]
    lof = [f"lack of fit of {name}: F = {s.lack_of_fit['F']:.3g} "
           f"(df {s.lack_of_fit['df_lof']}, {s.lack_of_fit['df_pe']}), "
           f"p = {s.lack_of_fit['p']:.3g}" for name, s in surfaces.items() if s.lack_of_fit]
    return {"head": head, "equations": eqs, "lack_of_fit": lof}


def table_reproduction_text(res) -> str:
    """Eqs. (7) and (8) rebuilt from Table 5, each beside the paper's coefficients, and the
    lack of fit."""
    return "\n".join(line for part in table_reproduction_parts(res).values()
                     for line in part) + "\n"


def verification_text(res) -> str:
    """The verification's differences and sharing counts beside the paper's."""
    lines = [f"max relative difference {100 * res['max_relative_difference']:.1f} % "
             f"(paper ≈ 18 %), max absolute difference "
             f"{100 * res['max_absolute_difference']:.2f} % of the wheel load "
             "(paper ≈ 1.7 %)"]
    for lab, d in res["sharing"].items():
        lines.append(f"load {lab}: {d['moving']} fastenings > 1 % (moving), "
                     f"{d['static']} (static); paper: {res['paper']['sharing'][lab]}")
    return "\n".join(lines) + "\n"
