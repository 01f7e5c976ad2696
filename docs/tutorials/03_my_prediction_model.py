# %% [markdown]
# # Build my own prediction model
#
# The paper's procedure, on a small scale: one-at-a-time sensitivity of A and B to choose
# the main factors (eqs. 2–3), a quadratic regression orthogonal design on them (eqs. 4–5),
# the regression formulas (eq. 6) and the prediction model, then its use. The runs here are
# short (2 measured fastenings, no irregularity) so that the page builds in seconds; a real
# study uses the defaults (`railseat sensitivity`, `railseat design`).

# %%
import railseat as rs
from railseat.studies import design_study, sensitivity_study
from railseat.study.design import Factor

base = rs.RunConfig(n_measured=2, irregularity=(), margin=4.0)

# %% [markdown]
# ## Sensitivity: which parameters matter?

# %%
sens = sensitivity_study(base, "study/sensitivity", workers=2,
                         parameters=("fastening_stiffness", "fastening_spacing", "speed"))
print(sens.to_frame()[["A", "B", "S_A", "S_B", "rank"]])  # ranked, eq. (3)

# %% [markdown]
# Spacing and stiffness rank first, as in the paper (§4.2). They become the design factors.
# `sens` is a `SensitivityStudy`: `.to_frame()` its main table, `.report()` the study in
# Markdown, `.save(folder)` its tables and figures (written into `study/sensitivity` already).

# %%
factors = (Factor("fastening_stiffness", "MN/m", 20.0, 50.0, symbol="k_f"),
           Factor("fastening_spacing", "m", 0.50, 0.65, symbol="a"))
des = design_study(base, "study/design", factors=factors, workers=2)
print(des.to_frame()[["z1", "z2", "A", "B"]])  # our Table 5
print(des.surfaces["A"].equation())
print(des.surfaces["B"].equation())

# %% [markdown]
# (Without an irregularity the two centre runs are identical, so the pure-error estimate is
# zero; with the default irregularity each centre run draws its own profile.)
#
# ## Use the model
# Saved as JSON beside the study (`study/design/prediction_model.json`); any value is given
# with its unit. A point outside the design domain gives a warning.

# %%
model = des.model
p = model.predict(fastening_stiffness="30 MN/m", fastening_spacing="0.6 m", axle_load="14.8 t")
print(f"A = {float(p.A):.3f}, B = {float(p.B):.3f}, max rail seat load "
      f"{float(p.max_rail_seat_load) / 1e3:.1f} kN")

# %% [markdown]
# ## The answer

# %%
print(f"Answer: for 30 MN/m fastenings at 0.6 m this track's own model gives A = "
      f"{float(p.A):.3f}, B = {float(p.B):.3f}: a peak share of {100 * float(p.peak_lsr):.1f} % "
      f"of the wheel load and {float(p.max_rail_seat_load) / 1e3:.1f} kN at a 14.8 t axle "
      "(static wheel load; a dynamic factor multiplies it), valid within its design ranges.")
