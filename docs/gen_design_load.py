"""The design-load guide page, generated at every docs build: the rule of the recommended
value, the track conditions and their mapping, and the table and figure of the dynamic
factors the simulation implies beside the codes' — computed here, by the same function as
``railseat dynamic-factors`` (fewer samples a case than its default, said on the page)."""

from __future__ import annotations

import tempfile

import mkdocs_gen_files
import pandas as pd

from railseat import plots
from railseat.design_load import CRITICAL_MARGIN, RULE, implied_factor_table, track_conditions
from railseat.extremes import CHOICE_RULE

REPLICATES, N_MEASURED = 6, 10
with tempfile.TemporaryDirectory() as tmp:
    rows = implied_factor_table(replicates=REPLICATES, n_measured=N_MEASURED,
                                directory=f"{tmp}/runs")
fig = plots.dynamic_factor_figure(rows, "shijiazhuang-line1-monolithic, a-type-1car: dynamic "
                                  f"factors at p = 0.997 ({REPLICATES} samples a case)",
                                  stacked=True)  # the page's column is narrow
with mkdocs_gen_files.open("guide/dynamic_factors.png", "wb") as f:
    fig.savefig(f, format="png", dpi=110, bbox_inches="tight")

df = pd.DataFrame(rows)
cols = {"condition": "condition", "speed_km_per_h": "speed [km/h]",
        "implied_wheel_factor": "simulated: wheel 1 + t·σ/Q",
        "implied_eisenmann_n": "simulated n", "eisenmann_n": "Eisenmann n",
        "implied_rail_seat_factor": "simulated: rail seat / static",
        "Eisenmann": "Eisenmann", "German (Schramm)": "German (Schramm)",
        "AREMA (Talbot)": "AREMA (Talbot)",
        "Chinese quasi-static (1 + α + β)": "Chinese 1 + α + β"}
table = df[list(cols)].rename(columns=cols)
table.insert(6, "95 % CI", [f"{lo:.3f}–{hi:.3f}" for lo, hi in df["implied_rail_seat_factor_ci"]])
table["speed [km/h]"] = table["speed [km/h]"].round().astype(int)


def _md(frame) -> str:
    head = "| " + " | ".join(frame.columns) + " |\n|" + "---|" * len(frame.columns) + "\n"
    body = "".join("| " + " | ".join(f"{v:.3f}" if isinstance(v, float) else str(v)
                                     for v in r) + " |\n" for r in frame.itertuples(index=False))
    return head + body


conds = track_conditions()
implied = "; ".join(
    f"{c} {g['implied_eisenmann_n'].min():.3f}–{g['implied_eisenmann_n'].max():.3f} "
    f"(Eisenmann {g['eisenmann_n'].iloc[0]:g})" for c, g in df.groupby("condition", sort=False))
with mkdocs_gen_files.open("guide/design-load.md", "w") as f:
    f.write(f"""# The design rail seat load

`railseat design-load` answers "what rail seat load do I design for?" with a number a
designer can sign: a **characteristic value at a stated probability**, its **confidence
interval**, the **rule** that chose it, and every other route beside it as a comparator.

```bash
railseat design-load --fastening-stiffness "25 MN/m" --fastening-spacing "0.65 m" \\
    --axle-load "16 t" --speed "100 km/h" --replicates 20 --workers 2 -o design-load.json
```

## What the recommended value is

The peak force of one fastening while the whole consist passes — *one fastening passage* —
is a random variable over the track's random irregularity. `--replicates N` simulations,
each on an independent irregularity sample (seeds `--seed` … `--seed` + N − 1, so a run is
reproducible), measure `--n-measured` fastenings each; their per-fastening peaks are pooled.

- **Probability**: `--probability 0.997` by default, a non-exceedance probability of one
  fastening passage — the level of Eisenmann's t = 3 ("99.7 % of the loads").
- **Estimators**: the Gumbel and the GEV distribution fitted by maximum likelihood, and the
  empirical quantile (Weibull plotting position i/(n + 1); with fewer than 1/(1 − p) − 1
  peaks it is the largest peak, and the row says so).
- **Rule of the estimator**: {CHOICE_RULE}.
- **Interval**: a percentile bootstrap over samples (whole samples are resampled: the peaks
  of one sample share its irregularity and are not independent), level `--confidence`. The
  characteristic value's interval bootstraps **the whole rule**: each resample chooses
  Gumbel or GEV again, so the interval covers the choice of the fit, which can move the
  value more than the fit's own scatter (README case: GEV 34.77 kN, Gumbel 36.90 kN). The
  empirical quantile is a comparator: with 400 peaks, 1.2 are expected above x_0.997, and
  its interval cannot reach above the largest peak.
- **Convergence**: the table of the value (the rule applied to the first 2, 4, 8, … and N
  samples), the fit the rule chose there and its interval; the value is called converged when
  the last step moved it by less than its interval's relative half-width and the rule chose
  the same fit in the last two rows — the command says whether it is, and warns otherwise.
- **The rule of the recommendation**: {RULE}.

The runs are a study (`--runs design-load-runs`): they run on local workers (`--workers`) or
a dask cluster (`--dask-local N`, `--scheduler tcp://…`), a rerun reads finished runs back
instead of computing them again, and an interrupted one resumes.

## When no value is given

A design value is refused (exit status 1, with the reason) when any run it rests on

- lost wheel–rail contact (a metro car at `--speed "100 m/s"`, 360 km/h, does; a bare
  `--speed 100` is refused before any run, with both of its readings),
- had a fastening carry more than the static wheel load (LSR > 100 %), or
- runs faster than {CRITICAL_MARGIN:g} of the track's critical speed (`--critical-margin`):
  the minimum phase velocity of the track's bending waves, layers smeared per metre
  (`railseat.support.critical_speed`; on a floating slab the joints are ignored, an upper
  bound).

## The other routes

- **Fitted LSR curve** γ(0)·P₀: the Gaussian of the paper's eq. (1) smooths the peak; the row
  says how far below the simulated peak it lies, and it is never the design value.
- **Prediction model**: the row names the model (`auto`: the built-in model built for this
  track type and these cars), what it was built for, and its difference from the fitted
  curve of this case's own simulations, with the reason when it is known (the paper's
  `liu2021` is the paper's regression of the paper's simulations).
- **Static loading method** at the worst load position over one period of the support: on a
  floating slab, the worst fastening of a segment (an interior one: 44 % on the shipped set,
  against 15 % next to a joint), and the row says which.
- **Classical formulas** (Winkler/Zimmermann, the Chinese quasi-static beam) on the support
  stiffness per rail seat: on ballasted track pad, ballast and subgrade in series (28.1 MN/m
  on the shipped set, LSR 34.6 %, not 42.7 % on the pad alone); where the rail seats sit on a
  continuous beam (trackbed, slab) the pad alone, labelled "rigid base".
- Each × the codes' dynamic wheel-load factors — Eisenmann (t from p, n from the track
  condition), German/Schramm, AREMA/Talbot (given for heavy haul below 80 km/h: warned
  above, refused above 200 km/h), the Chinese 1 + α + β (`--traction`, `--cant-deficiency`;
  **locomotive** coefficients from three open-source programs — none are published for EMUs
  or metro cars), a user-given one — and × the factor the simulated wheel loads imply at the
  same probability. ORE/Birmann is not implemented: its coefficients were not found.

## Track conditions

`--track-condition` sets both the irregularity the simulation draws and Eisenmann's n, so that
"good track" means the same in both (`railseat/data/track_conditions.toml`). **The mapping is
railseat's assumption**: no published correspondence was found; the FRA classes are ordered by
the speeds they admit (49 CFR 213.9) and their roughness.

| condition | Eisenmann n | irregularity |
|---|---|---|
""")
    for c in conds.values():
        f.write(f"| {c.name} | {c.eisenmann_n:g} | {c.description} |\n")
    f.write(f"""
`--fra-class` simulates another FRA class; the condition then sets Eisenmann's n only (the
case line says so).

## Dynamic factors: the simulation beside the codes

`railseat dynamic-factors -o out/dynamic-factors` runs each track condition × speed and writes
this table and figure (CSV, JSON, PNG). The simulated wheel-load factor is 1 + t·σ_Q/Q_stat
with t = Φ⁻¹((1 + p)/2) (Eisenmann's statement: a normal wheel load of σ_Q = n·η·Q_stat), so
its **implied n** = σ_Q/(η·Q_stat) stands beside Eisenmann's n of the same condition; the rail
seat factor is the characteristic rail seat load at p over the static worst-position rail seat
load. Computed at this build with {REPLICATES} samples of {N_MEASURED} fastenings a case (the
command's default is 10 × 20) on the paper's track and car:

![dynamic factors against speed](dynamic_factors.png)

{_md(table)}
The implied n of each condition at this build (the range over the speeds):
{implied}.
""")
