"""Writing and prose of the paper's two studies (:mod:`railseat.studies`): their tables
(CSV), figures (PNG) and Markdown. Computes nothing: every function takes a finished
:class:`~railseat.studies.SensitivityStudy` or :class:`~railseat.studies.DesignStudy`
(anything that reads as one by key)."""

from __future__ import annotations

from pathlib import Path

from railseat.io import atomic_write_text
from railseat.study.parameters import SYMBOLS as LABELS

__all__ = ["design_markdown", "sensitivity_markdown", "write_design", "write_sensitivity"]


def _md_table(df, fmt: str = "{:.4g}") -> list[str]:
    cols = [str(df.index.name or "")] + [str(c) for c in df.columns]
    lines = ["| " + " | ".join(cols) + " |", "|---" + "|---:" * len(df.columns) + "|"]
    for idx, row in df.iterrows():
        cells = [fmt.format(v) if isinstance(v, float | int) and not isinstance(v, bool)
                 else str(v) for v in row.to_numpy()]
        lines.append("| " + " | ".join([str(idx), *cells]) + " |")
    return lines


def sensitivity_markdown(res) -> str:
    """A sensitivity study in Markdown: the case, A and B of each condition, the ranked
    sensitivity (eq. 3) and the ranking."""
    t = res["sensitivity"].table.sort_values("rank")
    lines = [f"# Sensitivity of A and B — {res['case']}", "",
             "## A and B of each condition", "", *_md_table(res["coefficients"]), "",
             "## Sensitivity (eq. 3), ranked", "", *_md_table(t), "",
             "Ranking: " + ", ".join(res["sensitivity"].ranking()) + "."]
    if res["failed"]:
        lines += ["", "Failed runs: " + ", ".join(f"{k} ({v})"
                                                  for k, v in res["failed"].items()) + "."]
    return "\n".join(lines) + "\n"


def design_markdown(res) -> str:
    """A design study in Markdown: the factor coding, Table 5, the regressions (coded and
    actual units) and their largest errors."""
    err, cerr = res["errors"], res["curve_errors"]
    lines = ["# Quadratic regression orthogonal test", "",
             "## Factor level coding (Table 4)", "", *_md_table(res["design"].coding_table()),
             "", "## Design and results (Table 5)", "",
             *_md_table(res["table"].drop(columns=["kind", "hash"])), "", "## Regressions", ""]
    for s in res["surfaces"].values():
        lines += [f"- {s.equation()} (R² = {s.r_squared:.3f})",
                  f"  - actual units: {s.to_actual_units().equation()}"]
    lines += ["", "## Errors", "",
              f"- largest relative error of the regression: A "
              f"{100 * err['A']['relative_error'].abs().max():.2f} %, B "
              f"{100 * err['B']['relative_error'].abs().max():.2f} %",
              f"- single-wheel LSR curve: largest |γ_model − γ_sim| "
              f"{100 * cerr['single_wheel_max_abs_error'].max():.2f} % of the wheel load"]
    return "\n".join(lines) + "\n"


def write_sensitivity(res, outdir: str | Path) -> list[Path]:
    """Write the tables (CSV) and figures (Figs. 9, 10a, 10b) of a sensitivity study."""
    from railseat import plots

    outdir = Path(outdir)
    conditions, coeffs, sens, eq2 = (res[k] for k in ("conditions", "coefficients",
                                                      "sensitivity", "lsr_sensitivity"))
    files = []
    outdir.mkdir(parents=True, exist_ok=True)
    for name, df in (("sensitivity_conditions.csv", conditions),
                     ("sensitivity_coefficients.csv", coeffs),
                     ("sensitivity_indices.csv", sens.table),
                     ("sensitivity_lsr_eq2.csv", eq2)):
        atomic_write_text(outdir / name, df.to_csv())
        files.append(outdir / name)
    p = outdir / "fig10b_sensitivity_A_B.png"
    plots.save(sens.plot(labels=LABELS), p)
    files.append(p)
    p = outdir / "fig10a_sensitivity_lsr.png"
    plots.save(plots.lsr_sensitivity_curves(eq2, LABELS), p)
    files.append(p)
    p = outdir / "fig9_sensitivity_curves.png"
    plots.save(plots.sensitivity_curves(res["curves"], "LSR of each condition (Table 3), "
                                        + res["case"]), p)
    files.append(p)
    return files


def write_design(res, outdir: str | Path) -> list[Path]:
    """Write the tables (CSV), the prediction model (JSON) and the figures (response
    surfaces, Figs. 11a–c) of a design study."""
    from railseat import plots

    outdir = Path(outdir)
    d, table, errors, curve_err, example, model = (
        res[k] for k in ("design", "table", "errors", "curve_errors", "example", "model"))
    sA, sB = res["surfaces"]["A"], res["surfaces"]["B"]
    outdir.mkdir(parents=True, exist_ok=True)
    files = []
    for name, df in (("design_table5.csv", table), ("design_curve_errors.csv", curve_err),
                     ("design_coding_table4.csv", d.coding_table()),
                     ("design_errors.csv", errors)):
        atomic_write_text(outdir / name, df.to_csv())
        files.append(outdir / name)
    files.append(model.save(outdir / "prediction_model.json"))
    case = f"run {example['run']} of the design"
    for name, fig in (("design_response_surfaces.png", plots.response_surfaces(sA, sB)),
                      ("fig11a_regression_errors.png", plots.regression_vs_observed(sA, sB)),
                      ("fig11b_predicted_vs_simulated.png", plots.predicted_vs_simulated_curve(
                          example["x"], example["g"], example["A"], example["B"],
                          f"{case}: prediction model against the simulated LSR")),
                      ("fig11c_superposed_vs_simulated.png",
                       plots.superposed_vs_simulated_history(
                           example["t"], example["F"], example["Rd"], example["Rs"],
                           f"{case}, fastening {example['fastening']}: rail seat load"))):
        files.append(plots.save(fig, outdir / name))
    return files
