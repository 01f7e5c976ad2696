# %% [markdown]
# # Validation
#
# What railseat is checked against. Every item here is also a test (named in brackets), and
# `benchmarks/physics_mutations.py` shows that changing any physical ingredient — the
# damping of each layer, the masses, gravity, the integrator's parameters, the Hertz law,
# the spectra's coefficients, the unit conversions — makes a test fail. This page is
# executed when the documentation is built.
#
# The independent references are a public module, `railseat.reference` (numpy and scipy
# only: none of it uses railseat's track, vehicle, solver or kernel, so it checks the model
# rather than repeating it). The tests use it, this page uses it, and so can you: see
# [Check your own model](#check-your-own-model) below and the
# [API reference](reference/api/reference.md).
#
# ## Static loading method against an independent solution
# The rail on discrete fastenings against an Euler–Bernoulli flexibility (Green's function)
# solution that shares no code with railseat (`railseat.reference.discrete_support_reactions`),
# and against the Winkler beam (`tests/test_track.py`).

# %%
import matplotlib.pyplot as plt
import numpy as np

import railseat as rs
from railseat.lsr.classical import winkler_rail_seat_lsr
from railseat.lsr.static import static_reactions
from railseat.reference import discrete_support_reactions

track = rs.load_track().rigid()
EI, kf, a = track.rail.bending_stiffness, track.fastening.stiffness, track.fastening.spacing
R = static_reactions(track, [0.0], 1.0, rail_model="euler")
c = len(R) // 2
n = np.arange(-4, 5)
x_ref, R_ref = discrete_support_reactions(EI, kf, a, [0.0], 1.0)
k = len(x_ref) // 2
wink = np.array([winkler_rail_seat_lsr(j * a, EI, kf, a) for j in n])
fig, ax = plt.subplots(figsize=(6, 3))
ax.bar(n - 0.27, R[c - 4:c + 5], 0.27, label="railseat FE (Euler rail, rigid base)")
ax.bar(n, R_ref[k - 4:k + 5], 0.27, label="flexibility method (railseat.reference)")
ax.bar(n + 0.27, wink, 0.27, label="Winkler beam, βa/2·η(βx)")
ax.set(xlabel="fastening n (load over fastening 0)", ylabel="share of the wheel load",
       title="Shijiazhuang track, k_f 40.73 MN/m, a 0.60 m")
ax.set_ylim(top=0.5)  # room for the legend above the bars (it covered the peak)
ax.legend(loc="upper right", fontsize=8)
print("peak share: FE", round(float(R[c]), 4), " flexibility", round(float(R_ref[k]), 4),
      " Winkler", round(float(wink[4]), 4))

# %% [markdown]
# ## A moving load on a damped beam on a Winkler foundation
# Frýba's steady state, w(ξ) = (P/π)∫₀^∞ Re[e^{iqξ}/(EIq⁴ − mv²q² + k − icvq)] dq, against
# railseat's time integration of a constant force on the rail on soft discrete supports
# (βa = 0.18), here at half the critical speed (`tests/test_dynamics_references.py`, at 0.3,
# 0.5 and 0.8 of it, within 2 % of the peak), the reference being
# `railseat.reference.moving_load_steady_state`.

# %%
from railseat.reference import moving_load_steady_state, winkler_critical_speed
from railseat.units import without_plausibility_checks

K_F, C_F, P = 1.3e5, 2 * 0.2 * np.sqrt(1.3e5 / a * 60.64) * a, 10e3
kw, cw, m = K_F / a, C_F / a, 60.64
c_cr = winkler_critical_speed(EI, m, kw)
v = 0.5 * c_cr
with open("soft.toml", "w") as fh:
    fh.write(f'name = "soft"\nrail = "chn60"\nbase = "rigid"\n[fastening]\n'
             f'stiffness = {K_F}\ndamping = {C_F}\nspacing = {a}\n')
with without_plausibility_checks():  # a foundation far softer than any track
    ds = rs.simulate(rs.RunConfig(vehicle="moving-loads", moving_loads=(P,), track="soft.toml",
                                  speed=v, irregularity=(), rail_model="euler", margin=40.0,
                                  ramp_length=80.0, n_measured=1))
xi = ds.wheel_position.values[:, 0] - float(ds.fastening_x.where(ds.in_zone, drop=True)[0])
w = ds.rail_displacement.where(ds.in_zone, drop=True).values[:, 0]
xr = np.linspace(-15, 15, 301)  # load ahead of the fastening: ξ = x − vt = −xr
w_ref = moving_load_steady_state(-xr, v, bending_stiffness=EI, mass_per_length=m,
                                 foundation_stiffness=kw, foundation_damping=cw, load=P)
fig, ax = plt.subplots(figsize=(6, 3))
ax.plot(xr, 1e3 * w_ref, "k-", label="Frýba (closed form)")
sel = np.abs(xi) < 15
ax.plot(xi[sel][::20], 1e3 * w[sel][::20], "o", ms=3, label="railseat")
ax.set(xlabel="load ahead of the fastening [m]", ylabel="rail deflection [mm]",
       title=f"moving load at {v:.0f} m/s = 0.5 c_cr, ζ = 0.2")
ax.legend(fontsize=8)
print(f"peak: railseat {1e3 * w[sel].max():.3f} mm, Frýba {1e3 * w_ref.max():.3f} mm")

# %% [markdown]
# ## Further checks (tests)
#
# The references in `railseat.reference` named in brackets; the checks that run the time
# integration run it with the compiled and with numba's JIT kernel.
#
# | check | reference | result |
# |---|---|---|
# | HHT-α kernel on single-DOF oscillators | amplification matrix of Hilber et al. (1977); trapezoidal period error 2 arctan(Ω/2) (`hht_amplification`, `hht_free_vibration`, `trapezoidal_phase`, `hht_algorithmic_damping`) | to 1e-9 |
# | natural frequencies and damped modes of the half car, wheels held | independent assembly of the published masses and suspension (`half_car_natural_frequencies`, `half_car_damped_eigenvalues`) | to 1e-9, 1e-8 |
# | pinned–pinned frequency of the rail | Euler, Rayleigh and Timoshenko frequency equations for k = π/a (`pinned_pinned_frequency`) | FE error 6e-4 |
# | ballasted and floating-slab static LSR | flexibility method over the ballast's flexibility, transfer-matrix solution of the slab segments (`layered_support_reactions`, `ballast_flexibility`, `segmented_slab_flexibility`) | 2e-4 of the wheel load |
# | ballasted track receptance, 20–1500 Hz | K, C, M assembled independently (`ballasted_track_matrices`, `point_receptance`) | to 1e-6 |
# | moving load on a floating slab at 0.5 and 0.8 c_cr | steady state of the double beam (`double_beam_steady_state`, `double_beam_critical_speed`) | 1 % of the peak, 1.5 % of the fastening force |
# | track masses and dashpots | energy identities of a uniform translation | to 1e-9 |
# | slow vehicle (1 km/h) | static loading method | 0.5 % of the wheel load |
# | compiled kernel | a plain numpy/scipy implementation of the same scheme | 1e-7 of the wheel load |
# | irregularity samples | target PSD (Welch), band variance (exact), FRA class 6 RMS 6.3 mm | 25 % per octave, 1e-4 |
# | time step and rail mesh halving | the default step and mesh | peaks < 0.5 % / 1 % |
# | the paper's §2.3 verification, Tables 3–5, eqs. 7–8 | Liu et al. (2021) | see `railseat reproduce liu2021` and the README |

# %% [markdown]
# ## Check your own model
#
# The references take plain SI numbers (the vehicle ones any object with a `Vehicle`'s
# attributes), so a model of your own — railseat with your parameter files, or another
# program — can be checked against them. Here a track of your own (a softer fastening at
# a wider spacing) and a car of your own (the B-type metro car loaded, every mass 10 % up):
# railseat's static rail seat loads against the flexibility method, and its car's natural
# frequencies against the half-car decomposition. Each comparison would fail this page's
# build if they disagreed.

# %%
import numpy as np

import railseat as rs
from railseat.lsr.static import static_reactions
from railseat.params import load_vehicle
from railseat.reference import discrete_support_reactions, half_car_natural_frequencies
from railseat.vehicle import build_vehicle

my_track = rs.load_track().rigid().with_(fastening={"stiffness": "25 MN/m",
                                                    "spacing": "0.65 m"})
EI = my_track.rail.bending_stiffness
kf, a = my_track.fastening.stiffness, my_track.fastening.spacing
for at in (0.0, a / 2):  # the load over a fastening, then mid-span
    ours = static_reactions(my_track, [at], 1.0, rail_model="euler")
    x_ref, ref = discrete_support_reactions(EI, kf, a, [at], 1.0)
    c, k = len(ours) // 2, len(x_ref) // 2
    err = np.max(np.abs(ours[c - 8:c + 9] - ref[k - 8:k + 9]))
    print(f"load at {at:.3f} m: peak share {ours.max():.4f}, largest difference {err:.1e}")
    assert err < 1e-5

my_car = load_vehicle("b-type-metro").scaled_masses(1.1)  # loaded: 10 % more mass
ours = np.sort(build_vehicle(my_car).natural_frequencies())
ref = np.sort(np.concatenate(list(half_car_natural_frequencies(my_car).values())))
print("car, wheels held [Hz]:", np.round(ours, 3))
print("half-car reference   :", np.round(ref, 3))
assert np.allclose(ours, ref, rtol=1e-9)

# %% [markdown]
# The other references are called the same way: `moving_load_steady_state` and
# `double_beam_steady_state` for a constant force moving on a rail on a soft foundation or
# on a floating slab (compare with a run of `vehicle = "moving-loads"`, as above),
# `layered_support_reactions` with `ballast_flexibility` or `segmented_slab_flexibility`
# for static rail seat loads on a layered track, `pinned_pinned_frequency` for the rail's
# mode between the fastenings, `hht_free_vibration` for an integrator's steps on one
# oscillator. Every function's docstring gives its equation, its source and the units of
# each argument.
