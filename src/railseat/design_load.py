"""The design rail seat load of a track: a characteristic value at a stated probability,
every other route beside it, and refusal instead of a wrong recommendation.

**The design value is a statistic.** The peak force of one fastening while the whole
consist passes (*one fastening passage*) is a random variable over the track's random
irregularity. ``replicates`` simulations, each on an independent irregularity sample
(seeds ``seed``, ``seed + 1``, …: reproducible), measure ``n_measured`` fastenings each;
their per-fastening peaks are pooled and :func:`railseat.extremes.peak_statistics` gives
the characteristic value x_p (the value one fastening passage stays below with
probability p, 0.997 by default: the level of Eisenmann's t = 3) by a Gumbel or GEV fit
(chosen by :data:`railseat.extremes.CHOICE_RULE`) and by the empirical quantile, each
with a bootstrap confidence interval over samples, and a convergence table in the number
of samples. **The recommendation is that characteristic value**, with its interval; the
rule (:data:`RULE`) is stated in every output.

**Refusal.** No design value is given (:class:`DesignRefused`, exit 1) when any run it
rests on lost wheel–rail contact, when any fastening carried more than the static wheel
load (LSR > 100 %), or when the speed comes within ``critical_margin`` of the track's
critical speed (:func:`railseat.support.critical_speed`).

**The other routes** (comparators, each row states its assumptions): the fitted LSR
curve's peak (below the simulated peak: never the design value, the row says by how much);
a prediction model where one was built for this track type and vehicle (it names its
model, what it was built for and its difference from the simulation of the same case);
the static loading method at the worst load position over a period of the support (a
floating slab: the worst fastening of a segment); the classical formulas with the series
support stiffness per rail seat, or labelled "rigid base"; each × the dynamic wheel-load
factors of :mod:`railseat.lsr.dynamic_factors` and × the factor the simulated wheel loads
imply at the same probability.

Track conditions (``very good``, ``good``, ``poor``) name both the irregularity the
simulation draws and Eisenmann's factor n (``data/track_conditions.toml``; the mapping is
railseat's assumption, stated there).
"""

from __future__ import annotations

import tomllib
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from importlib.resources import files
from pathlib import Path

import numpy as np

from railseat.errors import InputError, RuntimeFailure
from railseat.extremes import CHOICE_RULE, PeakStatistics, convergence_table, peak_statistics
from railseat.irregularity import IrregularityComponent
from railseat.lsr.classical import classical_table
from railseat.lsr.dynamic_factors import (
    NOT_IMPLEMENTED,
    DynamicFactor,
    arema_talbot,
    chinese_quasi_static,
    eisenmann,
    eisenmann_speed_factor,
    german_schramm,
)
from railseat.lsr.static import static_worst_position
from railseat.params import load_consist, load_track, validate
from railseat.simulation import RunConfig
from railseat.study.parameters import TRACK_KEYS
from railseat.support import critical_speed, support_stiffness
from railseat.units import axle_load_mass

__all__ = ["RULE", "DesignLoad", "DesignRefused", "Replicates", "TrackCondition",
           "design_load", "eisenmann_t", "fra_irregularity", "run_replicates",
           "save_implied_factors",
           "track_conditions", "track_overrides"]

#: How the recommended design rail seat load is chosen.
RULE = ("recommended = the characteristic peak rail seat load of one fastening passage at "
        "non-exceedance probability p, from the extreme-value fit chosen by the rule "
        f"[{CHOICE_RULE}], fitted to the per-fastening peaks of independent irregularity "
        "samples; its confidence interval bootstraps the whole rule over samples (the choice "
        "of the fit included); the other routes are comparators")

#: The speed must stay below this fraction of the track's critical speed (railseat's
#: default margin: the dynamic amplification of a moving load grows steeply from about
#: 0.5–0.7 of the critical speed, Fryba 1972, Dieterman & Metrikine 1996).
CRITICAL_MARGIN = 0.7


class DesignRefused(RuntimeFailure):
    """A design value is not given: a run it rests on breaks a condition of its physics."""


@dataclass(frozen=True)
class TrackCondition:
    """A named track condition: an irregularity and Eisenmann's n (see the data file)."""

    name: str
    eisenmann_n: float
    description: str
    irregularity: tuple[IrregularityComponent, ...]


def track_conditions() -> dict[str, TrackCondition]:
    """The track conditions of ``railseat/data/track_conditions.toml``."""
    data = tomllib.loads((files("railseat") / "data" / "track_conditions.toml").read_text())
    return {name: TrackCondition(name, float(c["eisenmann_n"]), c["description"],
                                 tuple(IrregularityComponent(**i) for i in c["irregularity"]))
            for name, c in data["conditions"].items()}


def _condition(name: str) -> TrackCondition:
    conds = track_conditions()
    if name not in conds:
        raise InputError(f"track condition must be one of {list(conds)}, got {name!r}")
    return conds[name]


def eisenmann_t(probability: float) -> float:
    """Eisenmann's multiple t of σ at a probability: t = Φ⁻¹((1 + p)/2) — his t = 1, 2, 3
    "cover" 68.3, 95.5, 99.7 % of a normal wheel load (the two-sided statement), so
    p = 0.997 gives t = 2.97."""
    from scipy.stats import norm

    return float(norm.ppf((1.0 + probability) / 2.0))


# --------------------------------------------------------------------------- replicates
@dataclass
class Replicates:
    """The simulated samples of one case.

    Attributes
    ----------
    peaks : list of numpy.ndarray
        Per sample: the peak force of every measured fastening [N].
    wheel_loads : list of numpy.ndarray
        Per sample: the wheel–rail forces of every wheel at every stored step while it is
        over the measured fastenings [N].
    static_wheel_load : float
        Largest static wheel load of the consist [N].
    fit_peaks : list of float
        Per sample: the fitted LSR curve's peak γ(0) [-] (eq. 1, bogie-half).
    lost_contact : list of int
        Per sample: wheel steps without contact.
    seeds : list of int
    """

    peaks: list[np.ndarray]
    wheel_loads: list[np.ndarray]
    static_wheel_load: float
    fit_peaks: list[float]
    lost_contact: list[int]
    seeds: list[int]
    computed: int = 0  # runs computed by this call (the others read back)
    reused: int = 0

    @property
    def n(self) -> int:
        return len(self.peaks)

    def pooled_wheel_loads(self) -> np.ndarray:
        return np.concatenate(self.wheel_loads)


def _read_replicate(path: Path):
    from railseat.io import read_arrays

    ds = read_arrays(path, ["fastening_force", "wheel_rail_force", "wheel_position",
                            "static_wheel_load"])
    zone = np.asarray(ds.values("in_zone"), bool)
    F = np.asarray(ds.values("fastening_force"))[:, zone]
    xf = np.asarray(ds.values("fastening_x"))[zone]
    xw = np.asarray(ds.values("wheel_position"))
    Q = np.asarray(ds.values("wheel_rail_force"))
    over = (xw >= xf.min()) & (xw <= xf.max())
    return (F.max(axis=0), Q[over], float(np.max(ds.values("static_wheel_load"))),
            int(ds.attrs.get("lost_contact_wheel_steps", 0)))


def run_replicates(cases: dict[str, RunConfig], replicates: int, directory: str | Path, *,
                   kind: str = "local", workers: int | None = None,
                   scheduler: str | None = None,
                   progress: Callable[[int, int, int], None] | None = None
                   ) -> dict[str, Replicates]:
    """Simulate every case on ``replicates`` independent irregularity samples (seeds
    ``config.seed + i``) through the study runner (parallel, resumable: a finished run is
    read back, not recomputed) and read back what a design value needs.

    ``directory`` is the study folder (``manifest.json``, ``runs/<hash>.nc``)."""
    from railseat.study.runner import RunSpec, StudyRunsFailed, run_study

    if isinstance(replicates, bool) or not isinstance(replicates, int) \
            or not 2 <= replicates <= 1000:
        raise InputError(f"replicates must be an integer 2…1000 (independent irregularity "
                         f"samples), got {replicates!r}")
    specs = []
    for key, cfg in cases.items():
        for i in range(replicates):
            specs.append(RunSpec(f"{key}/sample-{i:03d}",
                                 cfg.model_copy(update={"seed": cfg.seed + i})))
    res = run_study(specs, directory, kind=kind, workers=workers, scheduler=scheduler,
                    progress=progress)
    if res.failures():
        raise StudyRunsFailed("design-load replicates", res.failures())
    hashes = {sp.label: sp.hash for sp in specs}
    out = {}
    for key, cfg in cases.items():
        peaks, loads, lost, fits, seeds, P0 = [], [], [], [], [], 0.0
        for i in range(replicates):
            label = f"{key}/sample-{i:03d}"
            rec = res.records[label]
            h = hashes[label]
            p, q, P0, nl = _read_replicate(Path(directory) / "runs" / f"{h}.nc")
            peaks.append(p)
            loads.append(q)
            lost.append(nl)
            fits.append(float(np.exp(rec["result"]["fit_A"]) / 100.0))
            seeds.append(cfg.seed + i)
        out[key] = Replicates(peaks, loads, P0, fits, lost, seeds, res.computed, res.reused)
    return out


def _refusals(rep: Replicates, what: str) -> list[str]:
    """Why these samples cannot carry a design value (empty: they can)."""
    why = []
    lost = [s for s, n in zip(rep.seeds, rep.lost_contact, strict=True) if n]
    if lost:
        why.append(f"{what}: wheel–rail contact was lost in {len(lost)} of {rep.n} samples "
                   f"(seeds {lost[:5]}{'…' if len(lost) > 5 else ''}): a wheel left the rail "
                   "(no Hertz force), beyond what a rail seat load design rests on (is the "
                   "speed right?)")
    top = max(float(p.max()) for p in rep.peaks) / rep.static_wheel_load
    if top > 1.0:
        why.append(f"{what}: a fastening carried {100 * top:.0f} % of the static wheel load "
                   "(LSR > 100 %): the run is outside what an LSR describes")
    return why


# --------------------------------------------------------------------------- the result
@dataclass
class DesignLoad:
    """The design rail seat load of one case (see the module docstring).

    Attributes
    ----------
    recommended_N : float
        The characteristic value at ``probability`` [N].
    recommended_ci_N : tuple of float
        Its bootstrap confidence interval (level ``confidence``) [N].
    estimator : str
        The estimator :data:`RULE` took ("gumbel", "gev" or "empirical").
    probability, confidence : float
    rule : str
    statistics : PeakStatistics
        Distribution of the per-fastening peaks [N] and every estimator.
    convergence : list of dict
        The characteristic value from the first n samples.
    converged : bool
        Whether doubling the samples last moved the value by less than its interval's
        relative half-width.
    wheel_load : dict
        The simulated wheel loads: mean, σ, implied Eisenmann n, implied factor.
    rows : list of dict
        Every route: ``route``, ``rail_seat_load_N``, ``ci_low_N``, ``ci_high_N``,
        ``lsr``, ``factor``, ``assumptions``.
    """

    rows: list[dict]
    recommended_N: float
    recommended_ci_N: tuple[float, float]
    estimator: str
    probability: float
    confidence: float
    rule: str
    case: dict
    statistics: PeakStatistics
    convergence: list[dict]
    converged: bool
    wheel_load: dict
    factors: list = field(default_factory=list)
    not_implemented: dict = field(default_factory=dict)
    warnings: list[str] = field(default_factory=list)

    def table(self):
        import pandas as pd

        return pd.DataFrame(self.rows)

    def convergence_frame(self):
        import pandas as pd

        return pd.DataFrame(self.convergence)

    def to_frame(self):
        """The routes (:meth:`table`): one row each."""
        return self.table()

    def to_dict(self) -> dict:
        """Everything as plain data (what ``railseat design-load --json`` prints)."""
        import json

        st = self.statistics
        return {"case": self.case, "recommended_rail_seat_load_N": self.recommended_N,
                "recommended_ci_N": list(self.recommended_ci_N),
                "probability": self.probability, "confidence": self.confidence,
                "rule": self.rule, "converged": self.converged,
                "peak_distribution_N": {"mean": st.mean, "std": st.std, **st.percentiles,
                                        "n_peaks": st.n_peaks, "n_samples": st.n_samples},
                "estimators": {k: vars(e) for k, e in st.estimates.items()},
                "chosen_estimator": st.chosen, "recommended_estimator": self.estimator,
                "gev_deviance": st.deviance,
                "convergence": self.convergence, "wheel_load": self.wheel_load,
                "routes": json.loads(self.table().to_json(orient="records")),
                "dynamic_factors": [vars(f) for f in self.factors],
                "not_implemented": self.not_implemented, "warnings": self.warnings}

    def save(self, path: str | Path) -> list[Path]:
        """Write the result atomically: ``.json`` (:meth:`to_dict`) or ``.csv`` (the routes,
        and the convergence table beside it as ``NAME.convergence.csv``, each row with the
        case's columns). Returns the files written."""
        import json

        from railseat.io import atomic_write_text, jsonable

        path = Path(path)
        if path.suffix.lower() != ".csv":
            atomic_write_text(path, json.dumps(jsonable(self.to_dict()), indent=1))
            return [path]
        c = self.case
        case = {"track": c["track"], "vehicle": c["vehicle"],
                "speed_km_per_h": c["speed_km_per_h"], "axle_load_kg": c["axle_load_kg"],
                "fastening_stiffness_N_per_m": c["fastening_stiffness_N_per_m"],
                "fastening_spacing_m": c["fastening_spacing_m"],
                "track_condition": c["track_condition"], "probability": self.probability,
                "replicates": c["replicates"]}
        conv = path.with_suffix(".convergence.csv")
        atomic_write_text(path, self.table().assign(**case).to_csv(index=False))
        atomic_write_text(conv, self.convergence_frame().assign(**case).to_csv(index=False))
        return [path, conv]

    def headline(self) -> list[str]:
        """The answer in words: the case, the recommended value with its interval and
        the rule."""
        c, st = self.case, self.statistics
        lo, hi = self.recommended_ci_N
        lines = [f"Design rail seat load — {c['track']} ({c['base']}): k_f = "
                 f"{c['fastening_stiffness_N_per_m'] / 1e6:g} MN/m, a = "
                 f"{c['fastening_spacing_m']:g} m; {c['vehicle']}, "
                 f"{c['speed_km_per_h']:.0f} km/h, axle load {c['axle_load_kg'] / 1e3:.2f} t "
                 f"(static wheel load {c['static_wheel_load_N'] / 1e3:.2f} kN); track "
                 f"condition {c['track_condition']!r}, irregularity from "
                 f"{c['irregularity_from']}"]
        if c["track_condition"] == "very good" and \
                c["irregularity_from"] == "the track condition":
            lines.append("  (the track condition 'very good' is the default: the paper's "
                         "irregularity, FRA class 6, the smoothest of the three; "
                         "--track-condition good | poor for rougher track)")
        gev = st.estimates["gev"].params
        lines.append(f"RECOMMENDED: {self.recommended_N / 1e3:.2f} kN "
                     f"({100 * self.confidence:g} % CI {lo / 1e3:.2f}–{hi / 1e3:.2f} kN), the "
                     f"characteristic value at p = {self.probability:g} by the "
                     f"{self.estimator} fit ({st.n_samples} samples × {c['n_measured']} "
                     f"fastenings; GEV ξ = {gev['xi']:+.3f}, deviance {st.deviance:.2f} "
                     "against 3.841); "
                     + ("converged in the number of samples" if self.converged else
                        "NOT converged: give more --replicates"))
        lines.append(f"rule: {self.rule}")
        return lines

    def report(self) -> str:
        """The result as Markdown: :meth:`headline`, the summary routes and the factors."""
        lines = [f"# {self.headline()[0]}", "", *self.headline()[1:], "",
                 "| route | LSR [%] | RSL [kN] | CI [kN] |", "|---|---:|---:|---:|"]
        for r in self.summary_rows():
            ci = "" if r["ci_low_N"] is None else \
                f"{r['ci_low_N'] / 1e3:.2f}–{r['ci_high_N'] / 1e3:.2f}"
            lines.append(f"| {r['route']} | "
                         + ("" if r["lsr"] is None else f"{100 * r['lsr']:.1f}")
                         + f" | {r['rail_seat_load_N'] / 1e3:.2f} | {ci} |")
        lines.append("")
        lines += [f"- {f.name}: φ = {f.value:.3f} = {f.formula} — {f.source}"
                  for f in self.factors]
        lines += [f"- warning: {w}" for w in self.warnings]
        return "\n".join(lines) + "\n"

    def summary_rows(self) -> list[dict]:
        """The short answer's routes: the recommended value, the simulation's mean and
        largest peaks, the prediction model's and the static FE load × each factor."""
        out = []
        for r in self.rows:
            name, comp = r["route"], r["comparator"] or ""
            if r["rail_seat_load_N"] is None or not (
                    "RECOMMENDED" in name or comp.startswith("static loading method")
                    or name.startswith(("simulation: mean of the per-fastening",
                                        "simulation: largest peak", "prediction model"))):
                continue
            out.append(r)
        return out

    def simulation_rows(self) -> list[dict]:
        """The routes that are not a comparator × a dynamic factor."""
        return [r for r in self.rows if r["comparator"] is None]

    def comparators(self) -> dict[str, dict]:
        """Each comparator once: its static ``lsr``, its ``note`` (assumptions) and its
        rail seat load under each dynamic factor (``rsl``: factor name → N or None)."""
        out: dict[str, dict] = {}
        for r in self.rows:
            if r["comparator"] is not None:
                out.setdefault(r["comparator"], {"lsr": r["lsr"], "note": r["assumptions"],
                                                 "rsl": {}})["rsl"][r["factor_name"]] = \
                    r["rail_seat_load_N"]
        return out


def _row(route, rsl=None, lsr=None, factor=None, assumptions="", ci=None,
         comparator=None, factor_name=None) -> dict:
    """One route of the table; a static or classical comparator × a dynamic factor also
    names the two (``comparator``, ``factor_name``)."""
    return {"route": route, "rail_seat_load_N": rsl,
            "ci_low_N": None if ci is None else ci[0],
            "ci_high_N": None if ci is None else ci[1], "lsr": lsr, "factor": factor,
            "assumptions": assumptions, "comparator": comparator, "factor_name": factor_name}


def code_factors(speed: float, wheel_diameter: float, condition: TrackCondition, t: float, *,
                 traction: str = "electric", cant_deficiency: float = 0.0,
                 user_factor: float | None = None) -> tuple[list[DynamicFactor], list[str]]:
    """The codes' dynamic wheel-load factors that apply at this speed, and a note for each
    one refused outside its range of validity (it is then not in the table)."""
    factors, skipped = [], []
    chinese_quasi_static(1.0, traction, cant_deficiency)  # bad options are errors, not skips
    tries = [lambda: eisenmann(speed, condition.name, round(t, 6)),
             lambda: german_schramm(speed), lambda: arema_talbot(speed, wheel_diameter),
             lambda: chinese_quasi_static(speed, traction, cant_deficiency)]
    for f in tries:
        try:
            factors.append(f())
        except InputError as exc:
            skipped.append(str(exc))
    if user_factor is not None:
        factors.append(DynamicFactor("user-given", float(user_factor), "given by the user",
                                     "the user", "an input", validity="the user's"))
    return factors, skipped


def wheel_load_statistics(rep: Replicates, probability: float, speed: float) -> dict:
    """The simulated wheel loads against Eisenmann's model σ_Q = n·η·Q_stat: their mean, σ,
    the implied n = σ_Q/(η·Q_stat) and the implied factor 1 + t·σ_Q/Q_stat at
    t = :func:`eisenmann_t` (p), beside the empirical p-quantile of Q/Q_stat."""
    Q = rep.pooled_wheel_loads()
    P0 = rep.static_wheel_load
    eta = eisenmann_speed_factor(speed)
    t = eisenmann_t(probability)
    sigma = float(Q.std(ddof=1))
    return {"mean_N": float(Q.mean()), "std_N": sigma, "static_N": P0, "eta": eta, "t": t,
            "implied_eisenmann_n": sigma / (eta * P0), "implied_factor": 1 + t * sigma / P0,
            "quantile_factor": float(np.quantile(Q, probability)) / P0,
            "samples": int(Q.size)}


def _converged(rows: list[dict]) -> bool:
    """Converged: the last step of the convergence table (to N samples) moved the
    characteristic value by less than the relative half-width of its interval at N, and
    the rule chose the same estimator in the last two rows. One row (N = 2) is never
    converged."""
    if len(rows) < 2:
        return False
    last, prev = rows[-1], rows[-2]
    half = 0.5 * (last["ci_high"] - last["ci_low"]) / last["value"]
    return abs(last["change"]) <= half and last["estimator"] == prev["estimator"]


def track_overrides(stiffness=None, spacing=None, settings=None) -> dict:
    """Track overrides from a fastening ``stiffness`` and ``spacing`` (SI or "number unit")
    and ``settings`` (TABLE.KEY=VALUE of the track, as ``--set``): a key that is not the
    track's (the speed, vehicle, axle load …) is refused."""
    over: dict = {}
    if stiffness is not None:
        over.setdefault("fastening", {})["stiffness"] = stiffness
    if spacing is not None:
        over.setdefault("fastening", {})["spacing"] = spacing
    if settings:
        from railseat.params import Track
        from railseat.simulation import apply_settings

        for text in settings:
            if text.partition("=")[0].split(".")[0].strip() not in Track.model_fields:
                raise InputError(f"--set {text!r}: design-load's --set changes the track "
                                 "(TABLE.KEY=VALUE, e.g. isolator.stiffness=\"10 MN/m\"); "
                                 "the speed, vehicle and axle load have their own options")
        over = apply_settings({"track_overrides": over}, settings)["track_overrides"]
    return over


def fra_irregularity(fra_class: int | None):
    """The irregularity of US FRA class ``fra_class`` with the Sato short-wave component
    of the track conditions (``None``: none given, the track condition's)."""
    if fra_class is None:
        return None
    sato = track_conditions()["very good"].irregularity[1]
    return (IrregularityComponent(spectrum="fra", track_class=fra_class), sato)


def design_load(track: str = "shijiazhuang-line1-monolithic", *, track_overrides=None,
                vehicle: str = "a-type-1car", speed="80 km/h", axle_load=None,
                condition: str = "very good", irregularity=None, replicates: int = 20,
                n_measured: int = 20, seed: int = 0, probability: float = 0.997,
                confidence: float = 0.95, model="auto", user_factor: float | None = None,
                traction: str = "electric", cant_deficiency: float = 0.0,
                critical_margin: float = CRITICAL_MARGIN, allow_overspeed: bool = False,
                directory: str | Path = "design-load-runs", kind: str = "local",
                workers: int | None = None, scheduler: str | None = None,
                progress=None) -> DesignLoad:
    """The design rail seat load by every route (see the module docstring).

    Parameters
    ----------
    track, track_overrides
        Track set (name or file) and nested changes (``{"fastening": {"stiffness":
        "25 MN/m"}}``).
    vehicle
        Consist or vehicle set: the whole consist passes every measured fastening.
    speed
        Train speed (SI [m/s] or with unit).
    axle_load
        Static axle load, a mass (``"16 t"``) or its weight (``"157 kN"``); default: the
        vehicle's own. Every rigid-body mass of the vehicle is scaled to it.
    condition
        Track condition (:func:`track_conditions`): the irregularity and Eisenmann's n.
    irregularity
        Irregularity components (run-file form) in place of the condition's own; the
        condition then names Eisenmann's n only (the case says so).
    replicates, n_measured, seed
        Independent irregularity samples (seeds seed … seed + replicates − 1) and measured
        fastenings a sample.
    probability, confidence
        Non-exceedance probability of the characteristic value and the level of its
        confidence interval.
    model
        A :class:`~railseat.prediction.PredictionModel`, None, or ``"auto"``: the built-in
        model built for this track type and these cars (none: the row says so).
    user_factor
        A dynamic wheel-load factor given by the user (1…5).
    traction, cant_deficiency
        Of the Chinese factor 1 + α + β: ``"electric"``/``"diesel"``, Δh [m].
    critical_margin
        Refuse when the speed exceeds this fraction of the track's critical speed.
    allow_overspeed
        Run above the vehicle's ``max_operating_speed`` (refused otherwise).
    directory, kind, workers, scheduler, progress
        Study folder of the replicate runs (resumable) and the executor
        (:func:`railseat.study.runner.run_study`).
    """
    if user_factor is not None and (isinstance(user_factor, bool)
                                    or not 1.0 <= float(user_factor) <= 5.0):
        raise InputError(f"dynamic factor must be a number in 1…5, got {user_factor!r}")
    if not 0.1 <= critical_margin <= 1.0:
        raise InputError(f"critical_margin must be a fraction 0.1…1 of the critical speed, "
                         f"got {critical_margin!r}")
    cond = _condition(condition)
    overrides = dict(track_overrides or {})
    tr = load_track(track, **overrides) if overrides else load_track(track)
    consist = load_consist(vehicle)
    ma = consist.cars[0].axle_load if axle_load is None else axle_load_mass(axle_load)
    irr = cond.irregularity if irregularity is None else tuple(irregularity)
    cfg = validate(RunConfig, {"vehicle": vehicle, "track": track, "track_overrides": overrides,
                               "speed": speed, "axle_load": ma, "n_measured": n_measured,
                               "seed": seed, "irregularity": irr,
                               "allow_overspeed": allow_overspeed}, "design-load")
    t = eisenmann_t(probability) if 0.5 <= probability < 1 else float("nan")
    # checked before any simulation: a bad option fails fast
    factors, skipped = code_factors(cfg.speed, 2 * consist.cars[0].wheel_radius, cond, t,
                                    traction=traction, cant_deficiency=cant_deficiency,
                                    user_factor=user_factor)
    vcr = critical_speed(tr)
    if cfg.speed > critical_margin * vcr.speed:
        raise DesignRefused(
            f"no design value: {cfg.speed * 3.6:.0f} km/h is above {critical_margin:g} of "
            f"this track's critical speed {vcr.speed * 3.6:.0f} km/h ({vcr.method}); near it "
            "a moving load's deflection grows without the bound a design rests on")
    rep = run_replicates({"case": cfg}, replicates, directory, kind=kind, workers=workers,
                         scheduler=scheduler, progress=progress)["case"]
    why = _refusals(rep, f"{tr.name}, {vehicle}, {cfg.speed * 3.6:.0f} km/h")
    if why:
        raise DesignRefused("no design value: " + "; ".join(why))
    P0 = rep.static_wheel_load
    st = peak_statistics(rep.peaks, probability, confidence=confidence, seed=seed)
    ch = st.characteristic
    conv = convergence_table(rep.peaks, probability, confidence=confidence, seed=seed,
                             final=st)
    converged = _converged(conv)
    wl = wheel_load_statistics(rep, probability, cfg.speed)
    warnings = [f"factor refused outside its range: {s}" for s in skipped]
    warnings += [f.warning for f in factors if f.warning]
    if not converged:
        last = conv[-1]
        why = ("one row only: 2 samples" if len(conv) < 2 else
               f"the last step ({conv[-2]['n_samples']} → {last['n_samples']} samples) moved "
               f"it {100 * abs(last['change']):.1f} % against an interval half-width of "
               f"{50 * (last['ci_high'] - last['ci_low']) / last['value']:.1f} %"
               + ("" if last["estimator"] == conv[-2]["estimator"] else
                  f", and the rule's choice changed ({conv[-2]['estimator']} → "
                  f"{last['estimator']})"))
        warnings.append(f"the characteristic value is not converged in the number of samples "
                        f"({why}): give more --replicates")
    pop = (f"one fastening passage of {vehicle} (peak force of one fastening as the whole "
           f"consist passes); {st.n_peaks} peaks = {rep.n} samples × {n_measured} fastenings")
    rows = [_row(f"simulation: characteristic value at p = {probability:g} ({ch.estimator}) "
                 "— RECOMMENDED", ch.value, ch.value / P0, None,
                 f"{pop}; {ch.note}", ch.ci)]
    for name, e in st.estimates.items():
        if name == ch.estimator:
            continue
        rows.append(_row(f"simulation: characteristic value at p = {probability:g} ({name})",
                         e.value, e.value / P0, None, e.note or "comparator estimator", e.ci))
    top = max(float(p.max()) for p in rep.peaks)
    rows.append(_row("simulation: mean of the per-fastening peaks", st.mean, st.mean / P0,
                     None, f"σ = {st.std / 1e3:.2f} kN; 5/50/95/99 % percentiles "
                     + ", ".join(f"{v / 1e3:.2f}" for v in st.percentiles.values()) + " kN"))
    rows.append(_row("simulation: largest peak of all samples", top, top / P0, None,
                     f"the largest of {st.n_peaks} peaks (a statistic of N: grows with it)"))
    gamma0 = float(np.mean(rep.fit_peaks))
    sim_peak_lsr = st.mean / P0
    rows.append(_row("simulation: fitted LSR curve, γ(0)·P₀ (not a design value)",
                     gamma0 * P0, gamma0, None,
                     f"eq. (1) fitted to each sample, mean γ(0); "
                     f"{100 * (1 - gamma0 / sim_peak_lsr):.1f} % below the mean simulated "
                     "peak (the Gaussian smooths the peak)"))
    rows.append(_row(f"simulation: dynamic wheel load at p = {probability:g}", None, None,
                     wl["implied_factor"],
                     f"1 + t·σ_Q/Q_stat, t = {t:.3f}, σ_Q = {wl['std_N'] / 1e3:.2f} kN over "
                     f"Q_stat = {P0 / 1e3:.2f} kN ({wl['samples']} wheel-load samples): implied "
                     f"Eisenmann n = {wl['implied_eisenmann_n']:.3f} (η = {wl['eta']:.3f}); "
                     f"empirical quantile {wl['quantile_factor']:.3f}"))
    implied = ("simulation-implied", wl["implied_factor"])
    rows += _model_rows(model, tr, consist, vehicle, cfg, ma, gamma0, P0, implied, warnings)
    # static and classical routes
    worst = static_worst_position(tr)
    comparators = [("static loading method (FE)", worst.lsr,
                    f"this track at rest, {worst.describe()}")]
    sup = support_stiffness(tr)
    for r in classical_table(tr.rail.bending_stiffness, sup.value, tr.fastening.spacing):
        name = ("Chinese quasi-static beam (its static part)"
                if r.method.startswith("Chinese") else r.method)
        if r.max_lsr is None:
            rows.append(_row(f"classical: {name}", assumptions=f"not applicable: {r.note} "
                             f"({r.source})"))
            continue
        note = f"{r.note} ({r.source})"
        if r.method.startswith(("Winkler", "Chinese")):
            note += f"; support k = {sup.label}"
        elif r.method.startswith("Jiang"):
            note += "; a fixed curve: the same on every track"
        elif tr.base != "ballasted":
            note += f"; a rule for sleepers on ballast, here on a {tr.base} track"
        comparators.append((f"classical: {name}", r.max_lsr, note))
    for name, lsr, note in comparators:
        for fname, phi in [*((fc.name, fc.value) for fc in factors), implied]:
            rows.append(_row(f"{name} × {fname}", lsr * P0 * phi, lsr, phi, note,
                             comparator=name, factor_name=fname))
    case = {"track": tr.name, "base": tr.base,
            "fastening_stiffness_N_per_m": tr.fastening.stiffness,
            "fastening_spacing_m": tr.fastening.spacing, "vehicle": vehicle,
            "speed_m_per_s": cfg.speed, "speed_km_per_h": cfg.speed * 3.6,
            "axle_load_kg": ma, "static_wheel_load_N": P0, "track_condition": cond.name,
            "irregularity_from": ("the track condition" if irregularity is None
                                  else "given (the condition sets Eisenmann's n only)"),
            "irregularity": [c.model_dump(exclude_none=True) for c in irr],
            "replicates": rep.n, "seeds": rep.seeds, "n_measured": n_measured,
            "runs_computed": rep.computed, "runs_reused": rep.reused,
            "critical_speed_m_per_s": vcr.speed, "critical_margin": critical_margin,
            "support_stiffness_N_per_m": sup.value, "support_stiffness": sup.label,
            "static_worst_position": worst.describe()}
    return DesignLoad(rows, ch.value, ch.ci, ch.estimator, probability, confidence,
                      f"{RULE}; p = {probability:g}, population: {pop}", case, st, conv,
                      converged, wl, factors=factors, not_implemented=dict(NOT_IMPLEMENTED),
                      warnings=warnings)


def _model_rows(model, tr, consist, vehicle, cfg, ma, gamma0, P0, implied,
                warnings: list[str]) -> list[dict]:
    """The prediction-model route: named, checked for what it was built for, compared with
    the simulation of the same case."""
    from railseat.prediction import PredictionModel

    if model is None or model == "none":
        return []
    if isinstance(model, str) and model == "auto":
        model, label = _matching_model(tr, consist)
        if model is None:
            return [_row("prediction model", assumptions="not used: no built-in model for a "
                         f"{tr.base} track with {vehicle} (build one: railseat build-model)")]
    elif isinstance(model, str | Path):
        model, label = PredictionModel.load(model), str(model)
    else:
        label = model.provenance.get("atlas_entry") or "the given model"
    names = [f.name for f in model.factors]
    vals = {"speed": cfg.speed, "axle_load": ma}
    for n, (table, key) in TRACK_KEYS.items():
        if getattr(tr, table) is not None:
            vals[n] = float(getattr(getattr(tr, table), key))
    missing = [n for n in names if n not in vals]
    outside = [f"{f.name} = {vals[f.name] / f.si_per_unit:g} {f.unit} (domain "
               f"{f.lower:g}…{f.upper:g})" for f in model.factors
               if f.name in vals and not f.lower - 1e-9 <= vals[f.name] / f.si_per_unit
               <= f.upper + 1e-9]
    other = model.mismatch(tr, consist)
    if missing or outside or other:
        return [_row(f"prediction model ({label})", assumptions="not used: " + "; ".join(
            ([f"needs {missing}"] if missing else []) + outside + other))]
    from railseat.prediction import ModelDomainError

    try:
        p = model.predict(**{n: vals[n] for n in names}, check_domain=False)
    except ModelDomainError as exc:
        return [_row(f"prediction model ({label})", assumptions=f"not used: {exc}")]
    bf = model.built_for()
    diff = float(p.peak_lsr) / gamma0 - 1.0
    built = (f"built for {bf['track']} ({bf['base']}) with {', '.join(bf['cars'])}: this "
             "track type and vehicle" if bf["track"] and bf["cars"] else
             f"built for {model.provenance.get('track', '?')} with "
             f"{model.provenance.get('vehicle', '?')} (not checkable against this case)")
    notes = [f"model {label}, {built}",
             f"A = {float(p.A):.4f}, B = {float(p.B):.4f}; peak of its curve "
             f"{100 * diff:+.1f} % against the fitted curve of this case's simulations "
             f"({100 * gamma0:.1f} %)"]
    z = model.design.encode(np.array([[vals[n] / f.si_per_unit for n, f in
                                       zip(names, model.factors, strict=True)]]))[0]
    if abs(diff) > 0.05:
        why = ("the paper's own regression (Liu et al. 2021, Table 5) of the paper's "
               "simulations, not railseat's" if label == "liu2021" else
               "the regression's error at this point")
        if np.all(np.abs(z) >= 0.8):
            why += (f"; this point is at a corner of the model's domain (coded "
                    f"{', '.join(f'{v:+.2f}' for v in z)}), where the quadratic's "
                    "interaction term (k_f × a in the paper's model) weighs most")
        notes.append(f"reason: {why}")
        warnings.append(f"prediction model {label} differs from the simulation of this case "
                        f"by {100 * diff:+.1f} % ({why})")
    v_built = bf["speed_m_per_s"]
    if "speed" not in names and v_built and abs(cfg.speed / v_built - 1) > 0.05:
        note = (f"the model was built at {v_built * 3.6:.0f} km/h and has no speed "
                f"factor, this case runs at {cfg.speed * 3.6:.0f} km/h")
        notes.append(note)
        warnings.append(f"prediction model route: {note}")
    notes.append("the peak of a fitted curve, like the simulation's own fitted curve: a "
                 "comparator, not a design value")
    return [_row(f"prediction model ({label}) × {fname} factor (curve peak)",
                 float(p.peak_lsr) * P0 * phi, float(p.peak_lsr), phi, "; ".join(notes))
            for fname, phi in (("static", 1.0), implied)]


def _matching_model(track, consist):
    """The built-in model for this track type and these cars and its name: the one built
    on this very track set if there is one, else one on the same base; (None, None) if
    there is none."""
    from railseat.prediction import BUILTIN_MODELS, PredictionModel

    fits = [(n, m, m.built_for()) for n, m in ((n, PredictionModel.load(n))
                                                for n in BUILTIN_MODELS)]
    fits = [(n, m, bf) for n, m, bf in fits if not m.mismatch(track, consist)]
    same = [(m, n) for n, m, bf in fits if bf["track"] == track.name]
    return (same or [(m, n) for n, m, _ in fits] or [(None, None)])[0]


def implied_factor_table(track: str = "shijiazhuang-line1-monolithic", *,
                         vehicle: str = "a-type-1car",
                         conditions: Sequence[str] = ("very good", "good", "poor"),
                         speeds: Sequence = ("40 km/h", "60 km/h", "80 km/h", "100 km/h"),
                         replicates: int = 10, n_measured: int = 20, seed: int = 0,
                         probability: float = 0.997, track_overrides=None,
                         allow_overspeed: bool = False,
                         directory: str | Path = "dynamic-factor-runs", kind: str = "local",
                         workers: int | None = None, scheduler: str | None = None,
                         progress=None) -> list[dict]:
    """The dynamic factors the simulation implies, beside the codes', for each track
    condition × speed (one row each).

    Each case runs ``replicates`` samples (one study, resumable). Columns: ``condition``,
    ``speed_km_per_h``, ``implied_wheel_factor`` (1 + t·σ_Q/Q_stat at p),
    ``implied_eisenmann_n`` (σ_Q/(η·Q_stat)), ``implied_rail_seat_factor`` (the
    characteristic rail seat load at p over the static worst-position rail seat load) with
    its bootstrap interval ``implied_rail_seat_factor_ci`` and the ``estimator`` the rule chose,
    and each code's factor (None where refused outside its range)."""
    overrides = dict(track_overrides or {})
    tr = load_track(track, **overrides) if overrides else load_track(track)
    consist = load_consist(vehicle)
    conds = [_condition(c) for c in conditions]
    cases, meta = {}, {}
    for c in conds:
        for s in speeds:
            cfg = validate(RunConfig, {"vehicle": vehicle, "track": track,
                                       "track_overrides": overrides, "speed": s,
                                       "n_measured": n_measured, "seed": seed,
                                       "irregularity": c.irregularity,
                                       "allow_overspeed": allow_overspeed}, "dynamic-factors")
            key = f"{c.name}@{cfg.speed * 3.6:.6g}kmh"
            cases[key], meta[key] = cfg, (c, cfg.speed)
    reps = run_replicates(cases, replicates, directory, kind=kind, workers=workers,
                          scheduler=scheduler, progress=progress)
    static = static_worst_position(tr).lsr
    t = eisenmann_t(probability)
    rows = []
    for key, rep in reps.items():
        c, v = meta[key]
        why = _refusals(rep, key)
        wl = wheel_load_statistics(rep, probability, v)
        st = peak_statistics(rep.peaks, probability, n_resamples=99, n_resamples_rule=49,
                             seed=seed)
        static_rsl = static * rep.static_wheel_load
        factors, _ = code_factors(v, 2 * consist.cars[0].wheel_radius, c, t)
        row = {"condition": c.name, "speed_km_per_h": v * 3.6, "track": tr.name,
               "vehicle": vehicle, "replicates": rep.n, "probability": probability,
               "eisenmann_t": t, "implied_wheel_factor": wl["implied_factor"],
               "implied_eisenmann_n": wl["implied_eisenmann_n"],
               "eisenmann_n": c.eisenmann_n,
               "implied_rail_seat_factor": st.characteristic.value / static_rsl,
               "implied_rail_seat_factor_ci": [v / static_rsl for v in st.characteristic.ci],
               "estimator": st.chosen, "refused": "; ".join(why) or None}
        for name in ("Eisenmann", "German (Schramm)", "AREMA (Talbot)",
                     "Chinese quasi-static (1 + α + β)"):
            row[name] = next((f.value for f in factors if f.name == name), None)
        rows.append(row)
    return rows


#: The files :func:`save_implied_factors` writes, in its folder.
FACTOR_FILES = ("factors.csv", "factors.json", "factors.png")


def save_implied_factors(rows: list[dict], outdir: str | Path, title: str) -> list[Path]:
    """Write the rows of :func:`implied_factor_table` as ``factors.csv``, ``factors.json``
    and a figure of the factors against speed (``factors.png``, titled ``title``) into
    ``outdir``, atomically."""
    import json

    import pandas as pd

    from railseat import plots
    from railseat.io import atomic_write_text, jsonable

    outdir = Path(outdir)
    csv, js, png = (outdir / n for n in FACTOR_FILES)
    atomic_write_text(csv, pd.DataFrame(rows).to_csv(index=False))
    atomic_write_text(js, json.dumps(jsonable(rows), indent=1))
    plots.save(plots.dynamic_factor_figure(rows, title), png)
    return [csv, js, png]
