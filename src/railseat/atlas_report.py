"""Writing and prose of the LSR atlas (:mod:`railseat.atlas`): the comparison table
(CSV), its figure and ``atlas.md``. Computes nothing: each function takes the finished
comparison table."""

from __future__ import annotations

from pathlib import Path

import pandas as pd

from railseat.io import atomic_write_text

__all__ = ["atlas_markdown", "write_atlas"]


def write_atlas(table: pd.DataFrame, outdir: str | Path) -> list[Path]:
    """``comparison.csv``, the figure and ``atlas.md`` (the table, the figure inline, what
    the numbers say, each model's report linked)."""
    from railseat import plots

    outdir = Path(outdir)
    outdir.mkdir(parents=True, exist_ok=True)
    csv = outdir / "comparison.csv"
    atomic_write_text(csv, table.to_csv())
    fig = plots.save(plots.atlas_comparison(table), outdir / "atlas_comparison.png")
    md = outdir / "atlas.md"
    atomic_write_text(md, atlas_markdown(table, figure="atlas_comparison.png",
                                         reports={n: f"{n}/report.md" for n in table.index}))
    return [csv, fig, md]


def atlas_markdown(table: pd.DataFrame, figure: str | None = None,
                   reports: dict[str, str] | None = None) -> str:
    """The comparison as Markdown, with conclusions computed from the table."""
    # two tables, the case and the results: one of eleven columns did not fit a page
    lines = ["| model | vehicle | track | speed [km/h] |", "|---|---|---|---:|"]
    label = {name: f"[{name}]({reports[name]})" if reports else f"`{name}`"
             for name in table.index}
    for name, r in table.iterrows():
        lines.append(f"| {label[name]} | {r['vehicle']} | {r['track']} | "
                     f"{r['speed_km_per_h']:.0f} |")
    lines += ["", "| model | A | B | peak LSR fit / simulated [%] | fastenings > 1 % | "
              "main factors | mean R² of the fits | max curve error [% of P] |",
              "|---|---:|---:|---:|---:|---|---:|---:|"]
    for name, r in table.iterrows():
        lines.append(
            f"| {label[name]} | {r['A']:.3f} | {r['B']:.3f} | "
            f"{r['peak_lsr_fit_percent']:.1f} / {r['peak_lsr_simulated_percent']:.1f} | "
            f"{int(r['fastenings_over_1_percent'])} | "
            f"{r['main_factors'].replace('_', ' ')} | {r['design_mean_r_squared']:.2f} | "
            f"{r['curve_max_error_percent']:.1f} |")
    if figure:
        lines += ["", f"![A, B, peak LSR and sharing across the atlas]({figure})"]
    hi = table["peak_lsr_simulated_percent"].idxmax()
    lo = table["peak_lsr_simulated_percent"].idxmin()
    poor = table.index[table["design_mean_r_squared"] < 0.9].tolist()
    lines += ["", f"- Highest simulated peak LSR: **{hi}** "
              f"({table.loc[hi, 'peak_lsr_simulated_percent']:.1f} %); lowest: **{lo}** "
              f"({table.loc[lo, 'peak_lsr_simulated_percent']:.1f} %).",
              f"- Fastenings sharing one wheel load (> 1 %): "
              f"{int(table['fastenings_over_1_percent'].min())} to "
              f"{int(table['fastenings_over_1_percent'].max())}.",
              "- Main factors chosen by the rule: "
              + "; ".join(f"{n}: {r['main_factors'].replace('_', ' ')}"
                          for n, r in table.iterrows()) + "."]
    if poor:
        lines.append(f"- The Gaussian form γ = exp(A − Bx²)·1 % fits poorly (mean R² < 0.9) "
                     f"for {', '.join(poor)}: there the LSR depends on more than the "
                     "wheel–fastening distance (on a floating slab, on where the fastening "
                     "sits on its segment), and the model's curve is an average.")
    return "\n".join(lines) + "\n"
