"""LSR prediction model: A and B as quadratic regressions of the main factors (paper §4.2).

A :class:`PredictionModel` holds the factors (name, unit, range — the valid domain), the
coded regression coefficients of A and B (eq. 6/7), and provenance (vehicle, track, speed,
study hash, railseat version). It predicts

- A, B at actual factor values (eq. 8, computed exactly from the coded form),
- γ(x) = exp(A − Bx²)·1 % (eq. 1), the peak LSR γ(0),
- the maximum rail seat load  RSL_max = γ(0) · P_wheel · φ  for a wheel load P_wheel
  (half the axle load) and a dynamic factor φ.

It is saved as JSON. **Used only where it holds**: outside its factors' ranges a prediction
is refused (:class:`ModelDomainError`, naming the factor) unless ``extrapolate=True`` (then a
:class:`~railseat.study.regression.DomainWarning` names it), and even then an LSR above 100 %
or a curve that does not decay (B ≤ 0) is refused; :meth:`PredictionModel.mismatch` says
why a model built for another track type or vehicle does not answer for a given one.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from importlib.resources import files
from pathlib import Path

import numpy as np

from railseat.errors import InputError
from railseat.lsr.fit import lsr_function
from railseat.study.design import Factor, OrthogonalDesign, orthogonal_design
from railseat.study.regression import ResponseSurface, gather_values, warn_outside_domain
from railseat.vehicle import GRAVITY

__all__ = ["CasePrediction", "ModelDomainError", "Prediction", "PredictionModel",
           "builtin_model", "check_model_use", "default_axle_load", "option_factor_values",
           "predict_case"]


class ModelDomainError(InputError):
    """A prediction asked of a model outside what it was built for."""


def _outside(factors, vals: dict) -> list[str]:
    """The factors whose values leave their ranges, as text."""
    out = []
    for f in factors:
        v = np.asarray(vals[f.name], dtype=float)
        tol = 1e-9 * (f.upper - f.lower)
        if np.any(v < f.lower - tol) or np.any(v > f.upper + tol):
            given = f"{np.min(v):g}" if np.min(v) == np.max(v) else \
                f"{np.min(v):g}…{np.max(v):g}"
            out.append(f"{f.name} = {given} {f.unit} (domain {f.lower:g}…{f.upper:g} "
                       f"{f.unit})")
    return out


@dataclass(frozen=True)
class Prediction:
    """Result of :meth:`PredictionModel.predict` (scalars or arrays)."""

    A: np.ndarray
    B: np.ndarray
    peak_lsr: np.ndarray
    max_rail_seat_load: np.ndarray | None
    wheel_load: float | None
    dynamic_factor: float

    def lsr(self, x) -> np.ndarray:
        """γ(x) [-] at relative distance x = D/a (for scalar A, B)."""
        return lsr_function(x, float(self.A), float(self.B))

    def as_dict(self) -> dict:
        """A, B, peak LSR, dynamic factor (and wheel and rail seat loads [N]) as a dict."""
        out = {"A": self.A, "B": self.B, "peak_lsr": self.peak_lsr,
               "dynamic_factor": self.dynamic_factor}
        if self.max_rail_seat_load is not None:
            out["wheel_load_N"] = self.wheel_load
            out["max_rail_seat_load_N"] = self.max_rail_seat_load
        return {k: (np.asarray(v).tolist() if isinstance(v, np.ndarray | np.generic) else v)
                for k, v in out.items()}


@dataclass(frozen=True)
class PredictionModel:
    """Regression formulas for A and B in coded variables, with their factors and domain."""

    factors: tuple[Factor, ...]
    center_runs: int
    fraction: str
    coefficients: dict[str, dict[str, float]]  # "A"/"B" -> term -> coefficient
    r_squared: dict[str, float]
    provenance: dict = field(default_factory=dict)

    # ------------------------------------------------------------------ build / io
    @classmethod
    def from_surfaces(cls, A: ResponseSurface, B: ResponseSurface,
                      provenance: dict | None = None) -> PredictionModel:
        if A.design is not B.design and not np.array_equal(A.design.coded, B.design.coded):
            raise ValueError("PredictionModel: A and B must come from the same design")
        d = A.design
        return cls(
            factors=d.factors, center_runs=d.center_runs,
            fraction="half" if d.n_runs - 2 * d.m - d.center_runs < 2**d.m else "full",
            coefficients={s.response: {t: float(c) for t, c in s.coefficients["coef"].items()}
                          for s in (A, B)},
            r_squared={A.response: A.r_squared, B.response: B.r_squared},
            provenance=dict(provenance or {}),
        )

    @property
    def design(self) -> OrthogonalDesign:
        """The orthogonal design the model was built on (factors, coding)."""
        return orthogonal_design(self.factors, self.center_runs, self.fraction)

    def to_dict(self) -> dict:
        """The model as JSON-ready data (format railseat-prediction-model/1)."""
        d = self.design
        return {
            "format": "railseat-prediction-model/1",
            "lsr_function": "gamma(x) = exp(A - B x^2) * 1 %, x = D/a, LSR as a fraction of "
                            "one wheel's load",
            "factors": [{"name": f.name, "unit": f.unit, "lower": f.lower, "upper": f.upper,
                         "symbol": f.symbol, "zero_level": f.center, "variation_range": dlt}
                        for f, dlt in zip(self.factors, d.delta, strict=True)],
            "coding": "z_j = (x_j - zero_level_j) / variation_range_j (eq. 4)",
            "star_arm": d.gamma, "center_runs": self.center_runs, "fraction": self.fraction,
            "coefficients": self.coefficients, "r_squared": self.r_squared,
            "provenance": self.provenance,
        }

    def save(self, path: str | Path) -> Path:
        """Write the model as JSON (atomically); returns the path."""
        from railseat.io import atomic_write_text

        atomic_write_text(Path(path), json.dumps(self.to_dict(), indent=2))
        return Path(path)

    @classmethod
    def from_dict(cls, data: dict, where: str = "prediction model") -> PredictionModel:
        if not isinstance(data, dict) or data.get("format") != "railseat-prediction-model/1":
            found = data.get("format") if isinstance(data, dict) else type(data).__name__
            raise InputError(f"{where}: not a railseat prediction model (format "
                             f"'railseat-prediction-model/1' expected, found {found!r})")
        try:
            factors = tuple(Factor(f["name"], f["unit"], f["lower"], f["upper"],
                                   f.get("symbol", "")) for f in data["factors"])
            model = cls(factors, int(data["center_runs"]), data.get("fraction", "full"),
                        {k: {t: float(c) for t, c in v.items()}
                         for k, v in data["coefficients"].items()},
                        {k: float(v) for k, v in data["r_squared"].items()},
                        data.get("provenance", {}))
        except (KeyError, TypeError, ValueError, AttributeError) as exc:
            raise InputError(f"{where}: wrong schema ({type(exc).__name__}: {exc})") from None
        expected = set(model.design.term_names())
        for resp in ("A", "B"):
            coef = model.coefficients.get(resp, {})
            if set(coef) != expected:
                raise InputError(f"{where}: coefficients of {resp} must have the terms "
                                 f"{sorted(expected)}")
            if not all(np.isfinite(v) for v in coef.values()):
                raise InputError(f"{where}: coefficients of {resp} must be finite numbers")
        return model

    @classmethod
    def load(cls, name_or_path: str | Path) -> PredictionModel:
        """A model by built-in name (``"liu2021"``) or from a JSON file it was saved to."""
        from railseat.params import read_text_file

        if str(name_or_path) in BUILTIN_MODELS and not Path(name_or_path).exists():
            return builtin_model(str(name_or_path))
        p = Path(name_or_path)
        if p.suffix.lower() != ".json" and not p.exists():
            raise InputError(f"no prediction model {str(name_or_path)!r}: give a .json file "
                             f"or one of {sorted(BUILTIN_MODELS)}")
        text = read_text_file(p, "prediction model")
        try:
            data = json.loads(text)
        except json.JSONDecodeError as exc:
            raise InputError(f"prediction model {p}: not valid JSON ({exc})") from None
        return cls.from_dict(data, f"prediction model {p}")

    def summary(self, values: dict, prediction: Prediction) -> dict:
        """A prediction as plain data: the factor values (in the model's units and SI),
        A, B, peak LSR and loads, γ at the fastenings x = −3…3 and the number of
        fastenings carrying more than 1 % (:func:`railseat.lsr.fit.sharing_count`)."""
        from railseat.lsr.fit import sharing_count

        x = np.arange(-3, 4)
        return {"factors": {f.name: {"value": values[f.name] / f.si_per_unit, "unit": f.unit,
                                     "value_si": values[f.name]} for f in self.factors},
                **prediction.as_dict(),
                "lsr_at_fastenings": dict(zip(x.tolist(), prediction.lsr(x).tolist(),
                                              strict=True)),
                "fastenings_over_1_percent": sharing_count(float(prediction.A),
                                                           float(prediction.B))}

    def built_for(self) -> dict:
        """The track set, its base, the vehicle set (and its cars) and the speed [m/s] the
        model was built for, where its provenance says (``None`` for what it does not)."""
        from railseat.params import available, load_consist, load_track

        prov = self.provenance
        track = next((t for t in (prov.get("track_set"), prov.get("track"))
                      if isinstance(t, str) and t in available("tracks")), None)
        vehicle = next((v for v in (prov.get("vehicle_set"), prov.get("vehicle"))
                        if isinstance(v, str)
                        and v in available("consists") + available("vehicles")), None)
        speed = prov.get("speed_m_per_s")
        if speed is None and prov.get("speed_km_per_h") is not None:
            speed = prov["speed_km_per_h"] / 3.6
        return {"track": track, "base": load_track(track).base if track else None,
                "vehicle": vehicle,
                "cars": tuple(sorted({c.name for c in load_consist(vehicle).cars}))
                if vehicle else None, "speed_m_per_s": speed}

    def mismatch(self, track=None, consist=None) -> list[str]:
        """Why this model does not answer for ``track`` (a Track) or ``consist`` (a
        Consist): built for another track type, or other cars (empty: it does, or its
        provenance does not say)."""
        bf = self.built_for()
        out = []
        if track is not None and bf["base"] is not None and bf["base"] != track.base:
            out.append(f"built for a {bf['base']} track ({bf['track']}), this is "
                       f"{track.base}")
        if consist is not None and bf["cars"] is not None:
            cars = tuple(sorted({c.name for c in consist.cars}))
            if bf["cars"] != cars:
                out.append(f"built for {', '.join(bf['cars'])}, not {', '.join(cars)}")
        return out

    def factor_values(self, given: dict, track=None) -> dict:
        """Values [SI] of every factor of the model: from ``given`` (name → bare SI number
        or "number unit", checked for unit and plausibility), else from the ``track`` set
        (default: the track the model was built for, else the paper's) — any track
        parameter of :mod:`railseat.study.parameters` — or, for speed, the model's own
        speed. A name the model does not have is an error, not ignored."""
        from railseat.params import load_track
        from railseat.study.parameters import TRACK_KEYS
        from railseat.study.regression import factor_value

        names = [f.name for f in self.factors]
        unknown = sorted(set(given) - set(names))
        if unknown:
            raise InputError(f"this prediction model has the factors {names}; it does not "
                             f"use {unknown} (give only the model's factors)")
        if track is None:
            track = self.built_for()["track"] or "shijiazhuang-line1-monolithic"
        tr = load_track(track) if isinstance(track, str) else track
        out = {}
        for f in self.factors:
            if f.name in given:
                out[f.name] = float(factor_value(f, given[f.name])) * f.si_per_unit
            elif f.name in TRACK_KEYS and getattr(tr, TRACK_KEYS[f.name][0]) is not None:
                table, key = TRACK_KEYS[f.name]
                out[f.name] = float(getattr(getattr(tr, table), key))
            elif f.name == "speed" and "speed_m_per_s" in self.provenance:
                out[f.name] = float(self.provenance["speed_m_per_s"])
            else:
                raise InputError(f"give a value for factor {f.name!r} (--factor "
                                 f"{f.name}=VALUE, SI or with unit)")
        return out

    # ------------------------------------------------------------------ predict
    def coefficient(self, response: str, *args, check_domain: bool = True,
                    extrapolate: bool = False, **kwargs):
        """A or B at actual factor values (keywords by factor name; a bare number is SI,
        ``fastening_stiffness=40.73e6`` or ``"40.73 MN/m"``). Outside the domain: refused
        (:class:`ModelDomainError`), or with ``extrapolate`` a DomainWarning; no check at
        all with ``check_domain=False`` (a caller that checked it)."""
        vals = gather_values(self.factors, args, kwargs)
        if check_domain:
            outside = _outside(self.factors, vals)
            if outside and not extrapolate:
                raise ModelDomainError(
                    "outside the prediction model's domain: " + "; ".join(outside)
                    + " — the regression would be extrapolated (check the unit; or ask for "
                    "it: --extrapolate, extrapolate=True)")
            warn_outside_domain(self.factors, vals)
        d = self.design
        arrays = np.broadcast_arrays(*(vals[f.name] for f in self.factors))
        z = d.encode(np.stack(arrays, axis=-1))
        X = d.model_matrix(z.reshape(-1, d.m))
        c = np.array([self.coefficients[response][t] for t in d.term_names()])
        return (X @ c).reshape(z.shape[:-1])

    def predict(self, *args, axle_load: float | None = None, dynamic_factor: float = 1.0,
                check_domain: bool = True, extrapolate: bool = False,
                **kwargs) -> Prediction:
        """A, B, peak LSR and (with ``axle_load``) the maximum rail seat load.

        Parameters
        ----------
        **kwargs
            Factor values by name: bare numbers SI (N/m, m …), or strings with units.
        axle_load : float or str, optional
            Static axle load: a mass [kg] or with unit (``"16 t"``), or its force
            (``"157 kN"``); the wheel load is axle_load·g/2 [N].
        dynamic_factor : float
            Multiplier of the wheel load (≥ 1), e.g. from a dynamic-factor formula.
        """
        from railseat.units import axle_load_mass

        if isinstance(dynamic_factor, bool) or not isinstance(dynamic_factor, int | float) \
                or not 1.0 <= dynamic_factor <= 5.0:
            raise InputError(f"dynamic_factor must be a number in 1…5, got {dynamic_factor!r}")
        A = self.coefficient("A", *args, check_domain=check_domain, extrapolate=extrapolate,
                             **kwargs)
        B = self.coefficient("B", *args, check_domain=False, **kwargs)
        peak = lsr_function(0.0, A, 0.0)
        if np.any(np.asarray(peak) > 1.0) or np.any(np.asarray(B) <= 0):
            raise ModelDomainError(
                f"the prediction model gives a peak LSR of {100 * float(np.max(peak)):.4g} % "
                f"and B = {float(np.min(B)):.4g} here: not a load sharing (an LSR above "
                "100 % of the wheel load, or a curve that does not decay); not used")
        if axle_load is not None:
            P = axle_load_mass(axle_load) * GRAVITY / 2
            rsl = peak * P * dynamic_factor
        else:
            P, rsl = None, None
        return Prediction(A=A, B=B, peak_lsr=peak, max_rail_seat_load=rsl, wheel_load=P,
                          dynamic_factor=dynamic_factor)


def _builtin_names() -> tuple[str, ...]:
    atlas = files("railseat") / "data" / "atlas"
    return ("liu2021", *sorted(p.name.removesuffix(".json") for p in atlas.iterdir()
                               if p.name.endswith(".json")))


#: Built-in prediction models: the paper's (``liu2021``) and the LSR atlas
#: (:mod:`railseat.atlas`), one per track × vehicle combination.
BUILTIN_MODELS = _builtin_names()


def builtin_catalogue() -> list[dict]:
    """The built-in prediction models, each as ``{"name", "description", "source"}`` (the
    atlas' descriptions from ``data/atlas/atlas.toml``)."""
    import tomllib

    data = files("railseat") / "data"
    cite = tomllib.loads((data / "liu2021" / "citation.toml").read_text(encoding="utf-8"))
    atlas = tomllib.loads((data / "atlas" / "atlas.toml").read_text(encoding="utf-8"))
    desc = {e["name"]: e.get("description", "") for e in atlas.get("entries", [])}
    out = [{"name": "liu2021", "description": "the paper's model: A-type metro car on the "
            "Shijiazhuang monolithic trackbed, 80 km/h, rebuilt from its Table 5",
            "source": f"{cite['authors']} ({cite['year']}), {cite['title']}, "
                      f"{cite['journal']}, doi:{cite['doi']}"}]
    out += [{"name": n, "description": desc.get(n, ""),
             "source": "LSR atlas: built by railseat build-model (railseat atlas rebuilds it)"}
            for n in BUILTIN_MODELS if n != "liu2021"]
    return out


def builtin_model(name: str = "liu2021") -> PredictionModel:
    """A built-in model: the paper's own (rebuilt from its Table 5) or an atlas model."""
    if name not in BUILTIN_MODELS:
        raise InputError(f"unknown built-in prediction model {name!r}; available: "
                         f"{list(BUILTIN_MODELS)}")
    folder = files("railseat") / "data"
    path = folder / "liu2021" / "prediction_model.json" if name == "liu2021" \
        else folder / "atlas" / f"{name}.json"
    return PredictionModel.from_dict(json.loads(path.read_text(encoding="utf-8")),
                                     f"built-in prediction model {name!r}")


# --------------------------------------------------------------------------- using a model
def check_model_use(model: PredictionModel, name: str, track: str | None = None,
                    consist: str | None = None) -> None:
    """Refuse a prediction ``model`` (called ``name``) built for another track type or
    vehicle than the ``track`` or ``consist`` (set names) it is used for."""
    from railseat.params import load_consist, load_track

    why = model.mismatch(load_track(track) if track else None,
                         load_consist(consist) if consist else None)
    if why:
        raise InputError(f"prediction model {name!r} does not answer for this case: "
                         + "; ".join(why) + " (build one for it: railseat build-model)")


def option_factor_values(model: PredictionModel, stiffness: str | None = None,
                         spacing: str | None = None, extra: list[str] | None = None,
                         track: str | None = None) -> dict:
    """Factor values [SI] of ``model`` (:meth:`PredictionModel.factor_values`) from a
    fastening ``stiffness`` and ``spacing`` (SI or "number unit") and ``extra`` factors,
    each "NAME=VALUE"; a factor given twice (by ``stiffness``/``spacing`` and in ``extra``)
    is refused."""
    for opt, fname, v in (("--fastening-stiffness", "fastening_stiffness", stiffness),
                          ("--fastening-spacing", "fastening_spacing", spacing)):
        if v is not None and any(str(e).split("=", 1)[0].strip() == fname
                                 for e in (extra or [])):
            raise InputError(f"{fname} is given twice, by {opt} and by --factor {fname}=…: "
                             "give it once")
    given = {}
    if stiffness is not None:
        given["fastening_stiffness"] = stiffness
    if spacing is not None:
        given["fastening_spacing"] = spacing
    for item in extra or []:
        if "=" not in item:
            raise InputError(f"--factor wants NAME=VALUE, got {item!r}")
        k, v = item.split("=", 1)
        given[k.strip()] = v.strip()
    return model.factor_values(given, track)


def default_axle_load(model: PredictionModel, name: str, axle_load=None,
                      dynamic_factor: float = 1.0) -> tuple[object, str | None]:
    """The axle load of a prediction and where it comes from: ``axle_load`` where given
    (source ``"--axle-load"``), else the first car's of the vehicle the model was built for
    (with a note saying so), else none (source ``None``; refused when a ``dynamic_factor``
    other than 1 asks for a wheel load)."""
    if axle_load is not None:
        return axle_load, "--axle-load"
    vehicle = model.built_for()["vehicle"]
    if vehicle is not None:
        from railseat.params import load_consist

        load = load_consist(vehicle).cars[0].axle_load
        return load, (f"axle load {load / 1e3:.2f} t: the model's vehicle {vehicle} "
                      "(--axle-load to change it)")
    if dynamic_factor != 1.0:
        raise InputError(f"--dynamic-factor {dynamic_factor:g} multiplies a wheel load: "
                         f"model {name!r} does not name its vehicle, so give --axle-load")
    return None, None


@dataclass(frozen=True, eq=False)
class CasePrediction:
    """A prediction of a model for one case (:func:`predict_case`): the factor ``values``
    [SI], the :class:`Prediction`, where the axle load came from and, with a consist, the
    rail seat load ``history`` of one fastening under its static wheel loads."""

    model: PredictionModel
    name: str
    values: dict
    prediction: Prediction
    axle_load_source: str | None
    history: object = None
    consist: str | None = None
    speed: float | None = None

    @property
    def load_note(self) -> str | None:
        """The axle load's statement where the model's vehicle gave it."""
        src = self.axle_load_source
        return None if src in (None, "--axle-load") else src

    def summary(self, warnings: list[str] | None = None) -> dict:
        """The prediction as plain data (:meth:`PredictionModel.summary`), with the
        ``warnings`` heard, the axle load's source and the history's largest load."""
        out = self.model.summary(self.values, self.prediction)
        out["warnings"] = list(warnings or [])
        out["axle_load_source"] = self.axle_load_source
        if self.history is not None:
            out["max_rail_seat_load_history_N"] = float(self.history.rail_seat_load.max())
        return out

    def factor_text(self, sep: str = "  ") -> str:
        """The factor values in the model's units (``k_f = 40 MN/m  a = 0.6 m``)."""
        return sep.join(f"{f.symbol} = {self.values[f.name] / f.si_per_unit:g} {f.unit}"
                        for f in self.model.factors)

    def figure(self):
        """γ(x) and, with a consist, the history beside it
        (:func:`railseat.plots.prediction_figure`)."""
        from railseat import plots

        title = f"prediction model {self.name}: " + self.factor_text(", ")
        htitle = "" if self.history is None else \
            f"{self.consist} at {self.speed * 3.6:.0f} km/h, static wheel loads"
        return plots.prediction_figure(self.prediction, title, self.history, htitle)

    def report(self) -> str:
        """The prediction in words: the factors, A and B, the peak LSR, the LSR at the
        fastenings and the maximum rail seat load."""
        p, out = self.prediction, self.summary()
        lines = [self.factor_text(),
                 f"A = {float(p.A):.4f}, B = {float(p.B):.4f}; peak LSR "
                 f"{100 * float(p.peak_lsr):.2f} % of the wheel load; "
                 f"{out['fastenings_over_1_percent']} fastenings carry > 1 %",
                 "LSR at x = −3…3: " + ", ".join(f"{100 * v:.2f} %"
                                                 for v in out["lsr_at_fastenings"].values())]
        if p.max_rail_seat_load is not None:
            lines.append(f"max rail seat load = {float(p.max_rail_seat_load) / 1e3:.2f} kN "
                         f"(wheel load {p.wheel_load / 1e3:.2f} kN × dynamic factor "
                         f"{p.dynamic_factor:g})"
                         + (f"; {self.load_note}" if self.load_note else ""))
        return "\n".join(lines) + "\n"


def predict_case(model: PredictionModel, name: str, values: dict, *, axle_load=None,
                 dynamic_factor: float = 1.0, extrapolate: bool = False,
                 consist: str | None = None, speed: float | None = None,
                 track: str | None = None) -> CasePrediction:
    """Predict with ``model`` (called ``name``) at its factor ``values`` [SI]: the axle load
    given, else its vehicle's (:func:`default_axle_load`); with a ``consist`` also the rail
    seat load history of one fastening under its static wheel loads at ``speed`` [m/s]
    (:func:`railseat.rsl.consist_history`; the spacing from the values, else the
    ``track`` set's)."""
    axle_load, source = default_axle_load(model, name, axle_load, dynamic_factor)
    p = model.predict(**values, axle_load=axle_load, dynamic_factor=dynamic_factor,
                      extrapolate=extrapolate)
    history = None
    if consist is not None:
        from railseat.params import load_track
        from railseat.rsl import consist_history

        spacing = values.get("fastening_spacing") or load_track(track).fastening.spacing
        history = consist_history(float(p.A), float(p.B), spacing, consist, speed)
    return CasePrediction(model, name, values, p, source, history, consist, speed)
