"""Independent reference for a car running on a track: a modal model solved by scipy's ODE solvers.

A check of railseat's coupled simulation (finite elements in space, HHT-α in time, a moving
window) by a model built another way, the one of Zhai's vehicle–track coupled dynamics:

- **Rail** and **trackbed**: Euler–Bernoulli beams of length L, simply supported, by modal
  superposition on sine modes φ_k(x) = sin(kπx/L) (Zhai, Wang & Cai 2009 §3.2; the rail of
  tests/REFERENCES.md §5.3): for a beam of bending stiffness EI and mass per length
  m the modal mass is mL/2 and the modal stiffness EI(kπ/L)⁴·L/2, the modes orthogonal.
- **Fastenings** (k_f, c_f) between the rail and the trackbed at x_i = i·a, and **subsoil**
  springs (k_s, c_s) under the trackbed at the same points (REFERENCES.md §5.3): a spring k
  between w_r(x_i) = Σ_k φ_k(x_i) q_k and w_t(x_i) adds k·[Φ_r −Φ_t]ᵀ[Φ_r −Φ_t] to the
  modal stiffness (Φ the mode values at the x_i), a damper likewise. The trackbed's own
  damping is Rayleigh, C = αM + βK of its bending, with ζ at two frequencies f₁, f₂:
  α = 2ζω₁ω₂/(ω₁ + ω₂), β = 2ζ/(ω₁ + ω₂) (Chopra, *Dynamics of Structures*, §11.4).
  Without a trackbed (``track.base == "rigid"``) the fastenings hold the rail to the ground.
- **Vehicle**: the vertical 10-DOF car of Zhai (REFERENCES.md §5.1) on one rail: carbody
  bounce and pitch, two bogies' bounce and pitch, four wheels; the masses and inertias
  halved, one primary spring-damper (k₁, c₁) per wheel, one secondary (k₂, c₂) per bogie
  side, the wheel carrying half the wheelset and one axle box (REFERENCES.md §6.3). Written
  here as springs between points: a point at distance s ahead of a body's centre moves by
  Z + s·β.
- **Contact**: Hertz, P = (δ/G)^{3/2} for δ > 0, else 0, δ = Z_w − w_r(x_w) − η(x_w),
  G = 4.57·R^{−0.149}·10⁻⁸ m/N^{2/3} for a conical tread of radius R (REFERENCES.md §5.2).
  Displacements are positive downwards, gravity loads the vehicle only, and the run starts
  from static equilibrium (the wheel loads of the car's statics, the track's static
  deflection under them, the contact's static compression).
- The irregularity η is a function of x, ramped in over the first ``ramp`` metres of
  travel by ½(1 − cos(π s/ramp)) (s = v·t the distance travelled), as railseat ramps it.

The equations M ÿ + C ẏ + K y = F(t, y) are integrated as a first-order system by
:func:`scipy.integrate.solve_ivp` (default LSODA, which switches to its BDF when the system
is stiff; BDF with the exact Jacobian given here agrees with it to 0.04 % of the wheel
load on the tested case and takes 9–20× as long): its error is set by tolerances, not
by a time step, and it shares no code with railseat's solver. What is left out against
railseat's model — the rail's shear and rotary inertia (railseat's ``rail_model="euler"``
drops them too), the free rail ends (simply supported here) — is stated where it is
compared (tests/test_coupled_reference.py).

References
----------
W. Zhai, K. Wang, C. Cai, "Fundamentals of vehicle–track coupled dynamics", Vehicle System
Dynamics 47(11):1349–1376, 2009.
A. K. Chopra, *Dynamics of Structures*, 4th ed., Prentice Hall, 2012, §11.4.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.integrate import solve_ivp

__all__ = ["CoupledReference", "coupled_reference", "hertz_flexibility", "half_car", "sine_modes",
           "rayleigh_coefficients", "static_influence_lines", "static_reactions",
           "track_modal_matrices"]

#: Gravity [m/s²].
G_ACC = 9.81


def hertz_flexibility(radius: float) -> float:
    """Hertz contact constant G = 4.57·R^−0.149·10⁻⁸ [m/N^(2/3)] of a conical tread of radius
    R [m] (REFERENCES.md §5.2; Zhai 2009): δ = G·P^(2/3)."""
    return 4.57 * radius ** -0.149 * 1e-8


def rayleigh_coefficients(zeta: float, f1: float, f2: float) -> tuple[float, float]:
    """(α, β) of C = αM + βK giving the damping ratio ζ at f1 and f2 [Hz]:
    ζ(ω) = α/(2ω) + βω/2 (Chopra §11.4)."""
    w1, w2 = 2 * math.pi * f1, 2 * math.pi * f2
    return 2 * zeta * w1 * w2 / (w1 + w2), 2 * zeta / (w1 + w2)


def half_car(vehicle) -> dict:
    """Mass, damping and stiffness matrices [10 × 10] of one car on one rail, its gravity
    load, the wheels' positions relative to the front wheel and the wheel DOFs.

    DOFs (down +, pitch + when the front goes down): carbody bounce Z_c and pitch β_c, front
    bogie Z_t1, β_t1, rear bogie Z_t2, β_t2, wheels 1–4 front to rear. Secondary springs at
    ±l_c from the carbody centre to the bogie centres, primary springs at ±l_t from a bogie
    centre to its wheels (l_c, l_t half the bogie-centre distance and the wheelbase)."""
    v = vehicle
    lc, lt = v.bogie_centre_distance / 2, v.wheelbase / 2
    m = np.array([v.carbody_mass / 2, v.carbody_pitch_inertia / 2,
                  v.bogie_mass / 2, v.bogie_pitch_inertia / 2,
                  v.bogie_mass / 2, v.bogie_pitch_inertia / 2,
                  *[v.wheelset_mass / 2 + v.axle_box_mass] * 4])
    K, C = np.zeros((10, 10)), np.zeros((10, 10))

    def spring(e, k, c):
        K[:] += k * np.outer(e, e)
        C[:] += c * np.outer(e, e)

    for i, (s_c, Zt, bt) in enumerate(((+lc, 2, 3), (-lc, 4, 5))):
        e = np.zeros(10)  # carbody point over bogie i minus the bogie centre
        e[0], e[1], e[Zt] = 1.0, s_c, -1.0
        spring(e, v.secondary_stiffness, v.secondary_damping)
        for j, s_t in enumerate((+lt, -lt)):
            e = np.zeros(10)  # bogie point over wheel minus the wheel
            e[Zt], e[bt], e[6 + 2 * i + j] = 1.0, s_t, -1.0
            spring(e, v.primary_stiffness, v.primary_damping)
    gravity = np.zeros(10)
    gravity[[0, 2, 4, 6, 7, 8, 9]] = m[[0, 2, 4, 6, 7, 8, 9]] * G_ACC
    offsets = np.array([0.0, -2 * lt, -2 * lc, -2 * lc - 2 * lt])
    return {"M": np.diag(m), "C": C, "K": K, "gravity": gravity, "offsets": offsets,
            "wheels": np.arange(6, 10)}


def sine_modes(L: float, n: int, x) -> np.ndarray:
    """sin(kπx/L), k = 1…n, at x: shape (len(x), n)."""
    return np.sin(np.outer(np.atleast_1d(np.asarray(x, float)), np.arange(1, n + 1)) * np.pi / L)


def track_modal_matrices(track, L: float, n_rail: int, n_bed: int) -> dict:
    """Modal M, C, K of the rail (n_rail modes) and trackbed (n_bed modes) on [0, L] with
    fastenings and subsoil springs at x_i = i·a, 0 ≤ x_i ≤ L (the rail alone on the ground
    where ``track.base == "rigid"``)."""
    a = track.fastening.spacing
    xf = a * np.arange(int(round(L / a)) + 1)
    rail = track.rail
    kr = np.arange(1, n_rail + 1) * np.pi / L
    Mr = np.full(n_rail, rail.mass_per_length * L / 2)
    Kr = rail.bending_stiffness * kr ** 4 * L / 2
    Pr = sine_modes(L, n_rail, xf)
    f = track.fastening
    if track.base == "rigid":
        n_bed = 0
        B = Pr  # fastening elongation = rail deflection
        M, K, C = np.diag(Mr), np.diag(Kr), np.zeros((n_rail, n_rail))
    elif track.base == "trackbed":
        tb, ss = track.trackbed, track.subsoil
        if ss.distribution != "discrete":
            raise ValueError("coupled_reference: a discrete subsoil only")
        kb = np.arange(1, n_bed + 1) * np.pi / L
        Mb = np.full(n_bed, tb.mass_per_length * L / 2)
        Kb = tb.youngs_modulus * tb.second_moment * kb ** 4 * L / 2
        al, be = rayleigh_coefficients(tb.damping_ratio, *tb.rayleigh_frequencies)
        Pb = sine_modes(L, n_bed, xf)
        B = np.hstack([Pr, -Pb])
        M = np.diag(np.concatenate([Mr, Mb]))
        K = np.diag(np.concatenate([Kr, Kb]))
        C = np.diag(np.concatenate([np.zeros(n_rail), al * Mb + be * Kb]))
        S = np.hstack([np.zeros_like(Pr), Pb])  # subsoil spring elongation = bed deflection
        K += ss.stiffness * S.T @ S
        C += ss.damping * S.T @ S
    else:
        raise ValueError(f"coupled_reference: base {track.base!r} not modelled")
    K += f.stiffness * B.T @ B
    C += f.damping * B.T @ B
    return {"M": M, "C": C, "K": K, "fastening_x": xf, "fastening_map": B,
            "n_rail": n_rail, "n_bed": n_bed}


def static_reactions(track, load_x, loads, fastening_x, *, length: float, n_rail: int,
                     n_bed: int | None = None, shear: bool = True) -> np.ndarray:
    """Static fastening reactions [N] (compression +) at ``fastening_x`` under point loads
    ``loads`` [N] at ``load_x`` [m] on the modal track of :func:`track_modal_matrices`.

    ``shear``: a Timoshenko rail in statics, the bending and shear flexibility of each sine
    mode in series, K_k = EI(kπ/L)⁴/(1 + EI(kπ/L)²/κGA)·L/2 (w = w_k sin(kπx/L) under
    q = q_k sin(kπx/L): EI w⁗ = q − (EI/κGA)·q″); else Euler–Bernoulli. The shear part
    of the series converges as 1/n (the bending part as 1/n³)."""
    g = _reaction_influence(track, fastening_x, length, n_rail, n_bed, shear)
    return (sine_modes(length, n_rail, load_x) * np.asarray(loads, float)[:, None]).sum(0) @ g


def static_influence_lines(track, fastening_x, load_x, *, length: float, n_rail: int,
                           n_bed: int | None = None, shear: bool = True) -> np.ndarray:
    """R_i(x) [N per N]: the static reaction of each fastening at ``fastening_x`` under a
    unit load at each ``load_x`` (shape (len(load_x), len(fastening_x))), by Maxwell's
    reciprocity: one solve per fastening (the model as in :func:`static_reactions`)."""
    g = _reaction_influence(track, fastening_x, length, n_rail, n_bed, shear)
    return sine_modes(length, n_rail, load_x) @ g


def _reaction_influence(track, fastening_x, length, n_rail, n_bed, shear):
    """K⁻¹·k_f·B_iᵀ for each fastening i, rail rows (n_rail, n_x): a unit load at x gives
    the reaction φ(x)·this (K symmetric)."""
    n_bed = int(round(length / track.fastening.spacing)) if n_bed is None else n_bed
    tr = track_modal_matrices(track, length, n_rail, n_bed)
    K = tr["K"].copy()
    if shear:
        rail = track.rail
        k = np.arange(1, n_rail + 1) * np.pi / length
        Kb = rail.bending_stiffness * k ** 4 * length / 2
        idx = np.arange(n_rail)
        K[idx, idx] += Kb / (1 + rail.bending_stiffness * k ** 2 / rail.shear_stiffness) - Kb
    rows = np.rint(np.atleast_1d(np.asarray(fastening_x, float)) / track.fastening.spacing)
    B = tr["fastening_map"][rows.astype(int)]
    return np.linalg.solve(K, track.fastening.stiffness * B.T)[:n_rail]


@dataclass(frozen=True)
class CoupledReference:
    """The reference's answer at the requested times: wheel–rail forces P (n_t, 4) [N],
    fastening forces F (n_t, n_x) [N] at ``fastening_x`` (compression +), the static wheel
    loads P0 (4,) [N], the number of track modes kept and the solver's statistics."""

    t: np.ndarray
    P: np.ndarray
    F: np.ndarray
    fastening_x: np.ndarray
    P0: np.ndarray
    n_modes: int
    nfev: int
    njev: int
    nlu: int


def coupled_reference(track, vehicle, *, speed: float, x_front0: float, length: float,
                      t_eval, fastening_x, irregularity=None, ramp: float = 0.0,
                      n_rail: int | None = None, n_bed: int | None = None,
                      f_cut: float = 3500.0, rtol: float = 1e-6,
                      atol_m: float = 1e-11, method: str = "LSODA") -> CoupledReference:
    """A car (:func:`half_car`) running at ``speed`` [m/s] over the track from the front wheel
    at ``x_front0`` [m] at t = 0, on a modal track of ``length`` [m].

    The track's sine-mode matrices (:func:`track_modal_matrices`) are reduced once more to
    the track's own undamped modes below ``f_cut`` [Hz] (``scipy.linalg.eigh`` of K, M; the
    damping projected on them, not diagonal), which keeps the ODE system small (an implicit
    solver factorises its Jacobian).

    Parameters
    ----------
    track, vehicle
        railseat parameter sets (only their values are read).
    t_eval : array_like
        Times of the answer [s] (> 0).
    fastening_x : array_like
        Fastening positions whose forces are returned [m] (multiples of the spacing).
    irregularity : callable, optional
        η(x) [m] (dip +), vectorised; ramped in over ``ramp`` [m] of travel.
    n_rail, n_bed : int, optional
        Sine modes of the rail (default: half-wavelength L/n = a/4) and the trackbed (a).
    f_cut : float
        Highest frequency of the track modes kept [Hz].
    rtol, atol_m, method
        solve_ivp's; the absolute tolerance on displacements [m] (on velocities scaled by
        the highest frequency kept).
    """
    import scipy.linalg as sla

    a = track.fastening.spacing
    n_rail = n_rail or int(round(4 * length / a))
    n_bed = n_bed or int(round(length / a))
    tr = track_modal_matrices(track, length, n_rail, n_bed)
    w2, V = sla.eigh(tr["K"], tr["M"])  # V.T M V = I
    keep = w2 < (2 * math.pi * f_cut) ** 2
    V = V[:, keep]
    m = V.shape[1]
    Ct = V.T @ tr["C"] @ V
    Vr = V[:tr["n_rail"]]  # sine-mode amplitudes of the rail in each track mode
    car = half_car(vehicle)
    n = m + 10
    M = np.ones(n)
    K, C = np.zeros((n, n)), np.zeros((n, n))
    K[:m, :m], C[:m, :m] = np.diag(w2[keep]), Ct
    M[m:], K[m:, m:], C[m:, m:] = np.diag(car["M"]), car["K"], car["C"]
    Minv = 1.0 / M
    wheels = m + car["wheels"]
    x0 = x_front0 + car["offsets"]
    Gh = hertz_flexibility(vehicle.wheel_radius)
    CH = Gh ** -1.5
    eta = (lambda x: np.zeros_like(x)) if irregularity is None else irregularity

    def ramp_of(t):
        s = speed * t
        return 0.5 * (1 - math.cos(math.pi * s / ramp)) if 0 < ramp and s < ramp else 1.0

    def rail_at(x):
        """Rail deflection at x per unit of each track mode: (len(x), m)."""
        return sine_modes(length, n_rail, x) @ Vr

    # statics: the car on its wheels, K_bb z_b + K_bw z_w = g_b for the bodies; a wheel's
    # load is what its equation leaves, P = g_w − K_wb z_b − K_ww z_w, which (a bogie on two
    # wheels, a carbody on two bogies: statically determinate) does not depend on z_w
    Kv, gv = car["K"], car["gravity"]
    body, wdof = np.arange(6), car["wheels"]
    Kbb, Kbw = Kv[np.ix_(body, body)], Kv[np.ix_(body, wdof)]
    P0 = gv[wdof] - Kbw.T @ np.linalg.solve(Kbb, gv[body])
    # the track under the static wheel loads (in the modes kept), the wheels on it through
    # the contacts' static compression, the bodies on the wheels
    phi0 = rail_at(x0)
    r0 = (phi0.T @ P0) / w2[keep]
    zw = phi0 @ r0 + Gh * P0 ** (2 / 3) + ramp_of(0.0) * eta(x0)
    zb = np.linalg.solve(Kbb, gv[body] - Kbw @ zw)
    y0 = np.concatenate([r0, zb, zw, np.zeros(n)])

    def contact(t, u):
        x = x0 + speed * t
        phi = rail_at(x)  # (4, m)
        d = u[wheels] - phi @ u[:m] - ramp_of(t) * eta(x)
        dp = np.maximum(d, 0.0)
        return phi, CH * dp ** 1.5, 1.5 * CH * np.sqrt(dp)

    grav = np.zeros(n)
    grav[m:] = gv

    def rhs(t, y):
        u, v = y[:n], y[n:]
        phi, P, _ = contact(t, u)
        F = grav.copy()
        F[:m] += phi.T @ P
        F[wheels] -= P
        return np.concatenate([v, Minv * (F - C @ v - K @ u)])

    A = np.zeros((2 * n, 2 * n))
    A[:n, n:] = np.eye(n)
    A[n:, :n] = -Minv[:, None] * K
    A[n:, n:] = -Minv[:, None] * C
    idx_t = np.arange(m)

    def jac(t, y):
        phi, _, kc = contact(t, y[:n])
        J = A.copy()
        dF = np.zeros((n, n))  # ∂F/∂u of the contact forces
        dF[:m, :m] = -(phi.T * kc) @ phi
        dF[np.ix_(idx_t, wheels)] = phi.T * kc
        dF[np.ix_(wheels, idx_t)] = kc[:, None] * phi
        dF[wheels, wheels] -= kc
        J[n:, :n] += Minv[:, None] * dF
        return J

    w_max = math.sqrt(float(np.max(np.diag(K) * Minv)))
    # displacement tolerance in modal units: a mode of unit modal mass moves the rail by
    # ≈ √(2/(m_r L)) per unit amplitude
    scale = math.sqrt(2 / (track.rail.mass_per_length * length))
    atol = np.concatenate([np.full(m, atol_m / scale), np.full(10, atol_m),
                           np.full(m, atol_m * w_max / scale), np.full(10, atol_m * w_max)])
    t_eval = np.asarray(t_eval, float)
    sol = solve_ivp(rhs, (0.0, float(t_eval[-1])), y0, method=method, t_eval=t_eval,
                    jac=jac, rtol=rtol, atol=atol)
    if not sol.success:
        raise RuntimeError(f"coupled_reference: solve_ivp failed: {sol.message}")
    U, Vel = sol.y[:n].T, sol.y[n:].T
    P = np.array([contact(t, u)[1] for t, u in zip(sol.t, U, strict=True)])
    xf = np.asarray(fastening_x, float)
    B = tr["fastening_map"][np.rint(xf / a).astype(int)] @ V  # (n_x, m)
    F = (U[:, :m] @ B.T) * track.fastening.stiffness \
        + (Vel[:, :m] @ B.T) * track.fastening.damping
    return CoupledReference(sol.t, P, F, xf, P0, m, sol.nfev, sol.njev, sol.nlu)
