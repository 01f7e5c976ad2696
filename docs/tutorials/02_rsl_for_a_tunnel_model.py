# %% [markdown]
# # Rail seat load histories for a tunnel model
#
# A 2.5D FE/BE model of a tunnel wants the force that the rail puts on the trackbed at each
# rail seat, as a time history and as a spectrum. With the LSR curve γ(x) of a prediction
# model and the wheel loads of a train, the history of fastening i is
# RSL_i(t) = Σ_j P_j(t) γ((x_j(t) − x_i)/a) (Liu et al. 2021, §1).

# %%
import numpy as np
from scipy.signal import welch

import railseat as rs
from railseat.rsl import rsl_history
from railseat.vehicle import build_vehicle

model = rs.PredictionModel.load("liu2021")  # the paper's model, rebuilt from its Table 5
p = model.predict(fastening_stiffness="40.73 MN/m", fastening_spacing="0.60 m")
print(f"A = {float(p.A):.4f}, B = {float(p.B):.4f}, peak LSR {100 * float(p.peak_lsr):.1f} %")

# %% [markdown]
# ## A 6-car train at 80 km/h, static wheel loads

# %%
train = build_vehicle(rs.load_consist("a-type-6car"))
ds = rsl_history(float(p.A), float(p.B), 0.60, train.wheel_offsets, 80 / 3.6,
                 train.static_wheel_loads(), n_fastenings=1, dt=1e-3)
R = ds.rail_seat_load.isel(fastening=0)
print(f"{ds.sizes['wheel']} wheels, {float(ds.time[-1]):.2f} s, peak {float(R.max()) / 1e3:.1f} kN")

import matplotlib.pyplot as plt

fig, ax = plt.subplots(figsize=(8, 3))
ax.plot(ds.time, R / 1e3)
ax.set(xlabel="time [s]", ylabel="rail seat load [kN]",
       title="6-car A-type train, 80 km/h, k_f 40.73 MN/m, a 0.60 m")

# %% [markdown]
# ## As CSV for the tunnel model
# One column per fastening, with its unit in the name.

# %%
df = ds.rail_seat_load.to_pandas()
df.columns = [f"fastening_{c}_N" for c in df.columns]
df.index.name = "time_s"
df.to_csv("rsl.csv")
print(open("rsl.csv").read()[:200])

# %% [markdown]
# ## Spectrum and one-third-octave band levels
# The one-sided PSD by Welch's method, and the band levels (the RMS force in each
# one-third-octave band, from the PSD integrated over the band).

# %%
fs = 1 / float(ds.time[1] - ds.time[0])
f, S = welch(R.values - R.values.mean(), fs=fs, nperseg=2048)
centres = 1000 * 2.0 ** (np.arange(-30, 0) / 3)  # 1 Hz … 500 Hz
bands = []
for fc in centres:
    m = (f >= fc * 2 ** (-1 / 6)) & (f < fc * 2 ** (1 / 6))
    bands.append(np.sqrt(np.trapezoid(S[m], f[m])) if m.sum() > 1 else np.nan)
for fc, b in list(zip(centres, bands, strict=True))[:12]:
    print(f"{fc:7.2f} Hz  {b:9.1f} N")
fig, ax = plt.subplots(figsize=(8, 3))
ax.semilogx(centres, 20 * np.log10(np.array(bands) / 1.0), "o-")
ax.set(xlabel="one-third-octave band centre [Hz]", ylabel="band level [dB re 1 N]",
       title="rail seat load, 6-car train at 80 km/h")
