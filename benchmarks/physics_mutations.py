"""Change each physical ingredient of railseat in turn and check that a test fails.

    python benchmarks/physics_mutations.py            # every mutation (10–20 minutes)
    python benchmarks/physics_mutations.py fastening_damping hht_beta   # some of them

Each mutation edits one line of a copy of the repository (in a temporary folder, never the
working tree), runs the test suite on that copy with ``pytest -x`` and reports whether a
test failed ("caught") or the suite passed ("MISSED"). A mutation whose line is not found
is reported as "stale" (the code moved: update the mutation). The exit status is 1 when
any mutation is missed or stale.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent

# name: (file, text, replacement, what it changes)
MUTATIONS = {
    "fastening_damping": (
        "src/railseat/track.py", "fast_c = np.full(n_bays + 1, float(f.damping))",
        "fast_c = np.full(n_bays + 1, 0.0 * float(f.damping))",
        "fastening damping removed (every base)"),
    "trackbed_damping": (
        "src/railseat/track.py", "add(r, c, kv, al * mv + be * kv, mv)",
        "add(r, c, kv, 0.0 * (al * mv + be * kv), mv)", "trackbed Rayleigh damping removed"),
    "trackbed_mass": (
        "src/railseat/track.py", "add(r, c, kv, al * mv + be * kv, mv)",
        "add(r, c, kv, al * mv + be * kv, 0.1 * mv)", "trackbed mass × 0.1"),
    "subsoil_damping": (
        "src/railseat/track.py", "add(fast_base, fast_base, ss.stiffness, ss.damping)",
        "add(fast_base, fast_base, ss.stiffness, 0.0 * ss.damping)", "subsoil damping removed"),
    "subsoil_stiffness": (
        "src/railseat/track.py", "add(fast_base, fast_base, ss.stiffness, ss.damping)",
        "add(fast_base, fast_base, 0.5 * ss.stiffness, ss.damping)", "subsoil stiffness / 2"),
    "ballast_shear": (
        "src/railseat/track.py",
        "_kelvin(add, block[:-1], block[1:], bl.shear_stiffness, bl.shear_damping)",
        "_kelvin(add, block[:-1], block[1:], 2 * bl.shear_stiffness, bl.shear_damping)",
        "ballast shear coupling × 2"),
    "ballast_damping": (
        "src/railseat/track.py", "_kelvin(add, sleeper, block, bl.stiffness, bl.damping)",
        "_kelvin(add, sleeper, block, bl.stiffness, 0.5 * bl.damping)", "ballast damping / 2"),
    "ballast_mass": (
        "src/railseat/track.py", "add(block, block, 0.0, 0.0, bl.mass)",
        "add(block, block, 0.0, 0.0, 1.1 * bl.mass)", "ballast mass × 1.1"),
    "isolator_position": (
        "src/railseat/track.py", "iso.spacing * (0.5 + np.arange(n_iso))",
        "iso.spacing * (0.45 + np.arange(n_iso))", "isolators shifted along the slab"),
    "isolator_damping": (
        "src/railseat/track.py", "iso.stiffness, iso.damping)",
        "iso.stiffness, 0.5 * iso.damping)", "isolator damping / 2"),
    "slab_mass": (
        "src/railseat/track.py",
        "EI, rhoA = slab.youngs_modulus * slab.second_moment, slab.mass_per_length",
        "EI, rhoA = slab.youngs_modulus * slab.second_moment, 1.03 * slab.mass_per_length",
        "slab mass × 1.03"),
    "rail_rotary_inertia": (
        "src/railseat/track.py", 'rho_i = 0.0 if rail_model == "euler" else rail.rotary_inertia',
        'rho_i = 0.0', "rail rotary inertia dropped from the Timoshenko rail"),
    "rail_shear": (
        "src/railseat/track.py", "P = 0.0 if euler else 12.0 * EI / (kGA * L * L)",
        "P = 0.0 if euler else 6.0 * EI / (kGA * L * L)",
        "rail shear flexibility halved in the Timoshenko element"),
    "primary_damping": (
        "src/railseat/vehicle.py", "spring(T, v.primary_stiffness, v.primary_damping)",
        "spring(T, v.primary_stiffness, 0.0 * v.primary_damping)", "primary damping removed"),
    "secondary_damping": (
        "src/railseat/vehicle.py", "spring(T, v.secondary_stiffness, v.secondary_damping)",
        "spring(T, v.secondary_stiffness, 0.0 * v.secondary_damping)",
        "secondary damping removed"),
    "carbody_mass": (
        "src/railseat/vehicle.py", "M = np.diag([v.carbody_mass / 2,",
        "M = np.diag([v.carbody_mass / 2 * 1.1,", "carbody mass × 1.1 in the mass matrix"),
    "gravity": (
        "src/railseat/vehicle.py", "GRAVITY = 9.81  # m/s²", "GRAVITY = 9.5  # m/s²",
        "gravity 9.5 m/s²"),
    "hht_beta": (
        "src/railseat/solver.py", "return (1 - alpha) ** 2 / 4, (1 - 2 * alpha) / 2",
        "return (1 - alpha) ** 2 / 3, (1 - 2 * alpha) / 2", "HHT β = (1−α)²/3"),
    "hht_gamma_first_order": (
        "src/railseat/solver.py", "return (1 - alpha) ** 2 / 4, (1 - 2 * alpha) / 2",
        "return (1 - alpha) ** 2 / 4 + 0.25, 1.0 - alpha",
        "heavily damped first-order integrator (γ = 1 − α)"),
    "hht_alpha_force": (
        "src/railseat/kernel/source.py", "rhs[p_prev_dofs[j, q]] -= alpha * p[j] * p_prev_N[j, q]",
        "rhs[p_prev_dofs[j, q]] -= 0.0 * alpha * p[j] * p_prev_N[j, q]",
        "the −αF_n term of the contact force dropped"),
    "newmark_predictor": (
        "src/railseat/kernel/source.py",
        "return u[i] + dt * vi + dt * dt * (0.5 - beta) * ai, vi + dt * (1 - gamma) * ai",
        "return u[i] + dt * vi + dt * dt * (0.6 - beta) * ai, vi + dt * (1 - gamma) * ai",
        "Newmark predictor's Δt²(½ − β) term as Δt²(0.6 − β) in the kernel"),
    "matvec_lower_term": (
        "src/railseat/kernel/source.py",
        "                    Kb[tu, j] * x[j] + Cb[tu, j] * y[j])",
        "                    0.0)",
        "a diagonal's lower term left out of K·x + C·y"),
    "matvec_k_only_lower_term": (
        "src/railseat/kernel/source.py",
        "                out[jd] += Kb[tu, jd] * x[jd + d] + Kb[tu, j] * x[j]",
        "                out[jd] += Kb[tu, jd] * x[jd + d]",
        "a K-only diagonal's lower term left out of K·x"),
    "hertz_exponent": (
        "src/railseat/kernel/source.py", "Pj = r * sq", "Pj = r ** 1.4",
        "Hertz exponent 1.4 in the kernel"),
    "hertz_constant": (
        "src/railseat/contact.py", "return 4.57 * wheel_radius**-0.149 * 1e-8",
        "return 4.57 * wheel_radius**-0.149 * 2e-8", "Hertz constant × 2"),
    "fra_coefficient": (
        "src/railseat/irregularity.py", "FRA_K = 0.25", "FRA_K = 0.3", "FRA k = 0.3"),
    "sato_units": (
        "src/railseat/irregularity.py",
        "fn = lambda f: s * TWO_PI * sato(TWO_PI * f, c.A)",
        "fn = lambda f: s * sato(TWO_PI * f, c.A)", "Sato PSD without the 2π of S_f = 2πS_Ω"),
    "china_coefficient": (
        "src/railseat/irregularity.py", "(1.0544e-5, 3.5588e-3, 1.9784e-2, 3.9488e-4)",
        "(1.0544e-5, 3.5588e-3, 1.9784e-2, 4.9488e-4)", "TB/T 3352 coefficient A4"),
    "kmh_conversion": (
        "src/railseat/units.py", '"m/s": (1.0, "speed"), "km/h": (1 / 3.6, "speed"),',
        '"m/s": (1.0, "speed"), "km/h": (1 / 3.0, "speed"),', "km/h taken as 1/3 m/s"),
    "mn_conversion": (
        "src/railseat/units.py", '"MN/m": (1e6, "stiffness")', '"MN/m": (1e5, "stiffness")',
        "MN/m taken as 1e5 N/m"),
    "ramp_shape": (
        "src/railseat/kernel/source.py", "z *= 0.5 * (1 - np.cos(np.pi * s_travel / ramp))",
        "z *= 1.0", "irregularity ramp-in removed in the kernel"),
    "window_velocity_shift": (
        "src/railseat/kernel/source.py", "            _shift(v, shift_src, tmp)",
        "            pass",
        "moving window: velocities not carried over at a shift"),
    "window_contact_dofs": (
        "src/railseat/kernel/source.py",
        "                    p_prev_dofs[j, q] = shift_dst[p_prev_dofs[j, q]]",
        "                    pass", "moving window: last step's contact DOFs not moved"),
    "contact_block_near_wheels": (
        "src/railseat/kernel/source.py",
        "                    if dlo[j] - dhi[k] <= W and dlo[k] - dhi[j] <= W:",
        "                    if dlo[j] - dhi[k] <= W // 8 and dlo[k] - dhi[j] <= W // 8:",
        "contact flexibility: wheel pairs skipped within the influence window"),
    "influence_update_part": (
        "src/railseat/kernel/source.py", "            lo = max(0, dlo[j] - W)",
        "            lo = max(0, dlo[j] - W) + W // 2",
        "influence update: the first quarter of each window left out"),
    "window_reach": (
        "src/railseat/simulation.py", "WINDOW_REACH_FACTOR = 2.0", "WINDOW_REACH_FACTOR = 1.0",
        "moving window half as long"),
    "window_trigger": (
        "src/railseat/simulation.py", "trigger=margin - start + period,",
        "trigger=margin - start + 2 * period,", "moving window moves a period late"),
    "window_absorbing_layer": (
        "src/railseat/simulation.py", "ABSORBING_RATE = 1500.0", "ABSORBING_RATE = 0.0",
        "no absorbing layer at the window's ends"),
    # the survivors of issue #30 (each killed by a test of its own quantity,
    # tests/test_survivors.py and the tests named)
    "german_av": (
        "src/railseat/irregularity.py",
        'GERMAN = {"low": 4.032e-7, "high": 10.80e-7}',
        'GERMAN = {"low": 2 * 4.032e-7, "high": 2 * 10.80e-7}',
        "German spectrum's A_v doubled"),
    "lsr_dynamic_normalisation": (
        "src/railseat/lsr/extract.py",
        'load = Pd if normalise == "dynamic" else np.broadcast_to(P0, Pd.shape)',
        "load = np.broadcast_to(P0, Pd.shape)",
        'normalise="dynamic" dividing by the static wheel loads'),
    "arema_diameter": (
        "src/railseat/design_load.py",
        "code_factors(cfg.speed, 2 * consist.cars[0].wheel_radius, cond, t,",
        "code_factors(cfg.speed, consist.cars[0].wheel_radius, cond, t,",
        "design-load: AREMA given the wheel radius for its diameter"),
    "arema_diameter_table": (
        "src/railseat/design_load.py",
        "code_factors(v, 2 * consist.cars[0].wheel_radius, c, t)",
        "code_factors(v, consist.cars[0].wheel_radius, c, t)",
        "dynamic-factors: AREMA given the wheel radius for its diameter"),
    "rsl_speed_kmh": (
        "src/railseat/rsl.py",
        'v = quantity("speed", "80 km/h") if speed is None else float(speed)\n'
        '        t, off, P, start, spacing, statement = _simulated_loads(',
        'v = quantity("speed", "80 km/h") if speed is None else 1.609344 * float(speed)\n'
        '        t, off, P, start, spacing, statement = _simulated_loads(',
        "rsl (simulated wheel loads) reading km/h as mph"),
    "rsl_speed_kmh_static": (
        "src/railseat/rsl.py",
        'v = quantity("speed", "80 km/h") if speed is None else float(speed)\n'
        '        step = to_si(',
        'v = quantity("speed", "80 km/h") if speed is None else 1.609344 * float(speed)\n'
        '        step = to_si(',
        "rsl --static-wheel-loads reading km/h as mph"),
    "predict_dynamic_factor": (
        "src/railseat/prediction.py",
        "p = model.predict(**values, axle_load=axle_load, dynamic_factor=dynamic_factor,",
        "p = model.predict(**values, axle_load=axle_load, dynamic_factor=1.0,",
        "predict ignoring a valid --dynamic-factor"),
    "sato_default_roughness": (
        "src/railseat/simulation.py",
        'IrregularityComponent(spectrum="sato", A=4.15e-8, wavelength_min=0.1, '
        'wavelength_max=1.0),\n)',
        'IrregularityComponent(spectrum="sato", A=3 * 4.15e-8, wavelength_min=0.1, '
        'wavelength_max=1.0),\n)',
        "default Sato roughness × 3"),
    "window_shift_map": (
        "src/railseat/solver.py",
        "    step = bays * track_model.elements_per_bay * POSITION_GRID",
        "    step = (bays * track_model.elements_per_bay + 1) * POSITION_GRID",
        "shift maps one element too far"),
}


def run(name: str) -> str:
    path, old, new, _ = MUTATIONS[name]
    with tempfile.TemporaryDirectory(prefix=f"railseat-mut-{name}-") as tmp:
        dst = Path(tmp) / "repo"
        shutil.copytree(ROOT, dst, ignore=shutil.ignore_patterns(
            ".git", ".venv", "out", "__pycache__", "*.egg-info", ".pytest_cache"))
        f = dst / path
        text = f.read_text(encoding="utf-8")
        if text.count(old) != 1:
            return "stale"
        f.write_text(text.replace(old, new), encoding="utf-8")
        env = {**os.environ, "PYTHONPATH": str(dst / "src"), "NUMBA_CACHE_DIR": str(dst / ".nb")}
        # without the test that the mutated lines exist (it fails on every mutation)
        r = subprocess.run([sys.executable, "-m", "pytest", "-x", "-q", "-p", "no:cacheprovider",
                            "-m", "not slow", "--ignore", "tests/test_benchmarks.py"],
                           cwd=dst, env=env, capture_output=True, text=True)
        if r.returncode == 0:
            return "MISSED"
        failed = [ln for ln in r.stdout.splitlines() if ln.startswith("FAILED")]
        return "caught: " + (failed[0].removeprefix("FAILED ")[:90] if failed else
                             f"exit {r.returncode}")


def main(names: list[str]) -> int:
    names = names or list(MUTATIONS)
    bad = 0
    for n in names:
        t0 = time.perf_counter()
        res = run(n)
        bad += not res.startswith("caught")
        print(f"{n:24s} {MUTATIONS[n][3]:55s} {res}  ({time.perf_counter() - t0:.0f} s)",
              flush=True)
    print(f"{len(names) - bad} of {len(names)} mutations caught")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
