"""The LSR atlas: a prediction model for each track × vehicle combination.

The paper's closing question — how do train type and track type change the load sharing
ratio? — answered by building the paper's prediction model (:func:`railseat.model_builder.
build_model`) for each combination listed in ``data/atlas/atlas.toml`` and comparing
them: A, B, the peak LSR, the number of fastenings sharing a wheel load, the main factors
and the model errors.

The shipped models (``data/atlas/<name>.json``) load by name like ``liu2021``
(``PredictionModel.load("b-type-floating-slab")``); :func:`build_atlas` rebuilds them
(parallel, resumable) and :func:`compare_with_shipped` says how far a rebuild is from them.
"""

from __future__ import annotations

import json
import math
import tomllib
from dataclasses import dataclass
from importlib.resources import files
from pathlib import Path

import pandas as pd

from railseat._results import ByKey
from railseat.atlas_report import atlas_markdown, write_atlas  # (their old home)
from railseat.lsr.fit import sharing_count
from railseat.model_builder import ModelBuild, build_models
from railseat.simulation import RunConfig

__all__ = ["REBUILD_RTOL", "Atlas", "AtlasEntry", "atlas_entries", "atlas_markdown",
           "build_atlas", "compare_with_shipped", "comparison_table", "shipped_model_names",
           "write_atlas"]

_DATA = files("railseat") / "data" / "atlas"


@dataclass(frozen=True)
class AtlasEntry:
    """One combination: a name, what it is, and its base run."""

    name: str
    description: str
    run: RunConfig


def atlas_entries(names: list[str] | None = None) -> list[AtlasEntry]:
    """The atlas combinations (all, or those named), from ``data/atlas/atlas.toml``."""
    from railseat.params import validate

    data = tomllib.loads((_DATA / "atlas.toml").read_text(encoding="utf-8"))
    entries = [AtlasEntry(e["name"], e["description"],
                          validate(RunConfig, e["run"], f"atlas entry {e['name']!r}"))
               for e in data["entries"]]
    if names:
        known = {e.name for e in entries}
        unknown = [n for n in names if n not in known]
        if unknown:
            from railseat.errors import InputError

            raise InputError(f"unknown atlas entr{'y' if len(unknown) == 1 else 'ies'} "
                             f"{', '.join(map(repr, unknown))}; known: {sorted(known)}")
        entries = [e for e in entries if e.name in names]
    return entries


def shipped_model_names() -> tuple[str, ...]:
    """Names of the atlas models shipped with the package."""
    return tuple(sorted(p.name.removesuffix(".json") for p in _DATA.iterdir()
                        if p.name.endswith(".json")))


def shipped_model_text(name: str) -> str:
    """JSON text of a shipped atlas model."""
    return (_DATA / f"{name}.json").read_text(encoding="utf-8")


def comparison_row(entry: AtlasEntry, build: ModelBuild) -> dict:
    """One line of the comparison: the base condition's fit and the model's quality."""
    base = build.sensitivity["study"].records["base"]["result"]
    A, B = base["fit_A"], base["fit_B"]
    cerr = build.design["curve_errors"]
    errs = build.design["errors"]
    return {
        "name": entry.name, "vehicle": entry.run.vehicle, "track": entry.run.track,
        "speed_km_per_h": entry.run.speed * 3.6, "A": A, "B": B,
        "fit_r_squared": base["fit_r_squared"],
        "peak_lsr_fit_percent": math.exp(A),
        "peak_lsr_simulated_percent": 100 * base["peak_lsr_mean_curve"],
        "fastenings_over_1_percent": sharing_count(A, B),
        "main_factors": " + ".join(f.name for f in build.factors),
        "design_mean_r_squared": float(build.design["table"]["R2"].mean()),
        "regression_max_error_A_percent": 100 * float(errs["A"]["relative_error"].abs().max()),
        "regression_max_error_B_percent": 100 * float(errs["B"]["relative_error"].abs().max()),
        "curve_max_error_percent": 100 * float(cerr["single_wheel_max_abs_error"].max()),
    }


def comparison_table(rows: list[dict]) -> pd.DataFrame:
    """The comparison as a table indexed by atlas name."""
    return pd.DataFrame(rows).set_index("name")


@dataclass(frozen=True, eq=False)
class Atlas(ByKey):
    """The rebuilt atlas (:func:`build_atlas`): the comparison ``table`` (one row per
    entry, :func:`comparison_row`) and the ``builds`` (name → :class:`ModelBuild`).

    Unpacks as the pair it was, ``table, builds = build_atlas(...)``."""

    table: pd.DataFrame
    builds: dict

    def __iter__(self):
        return iter((self.table, self.builds))

    def to_frame(self) -> pd.DataFrame:
        """The comparison table, indexed by atlas name."""
        return self.table

    def difference_from_shipped(self) -> dict:
        """:func:`compare_with_shipped` of the builds."""
        return compare_with_shipped(self.builds)

    def to_dict(self, directory: str | Path | None = None) -> dict:
        """The comparison as plain data (``railseat atlas --json``)."""
        return {"comparison": json.loads(self.table.to_json(orient="index")),
                "difference_from_shipped": self.difference_from_shipped(),
                "atlas": None if directory is None else str(Path(directory) / "atlas.md")}

    def save(self, directory: str | Path) -> list[Path]:
        """Write each entry's model (``<name>/<name>.json``), ``comparison.csv``, the
        figure and ``atlas.md`` into ``directory`` (:func:`railseat.atlas_report.
        write_atlas`); returns the files."""
        directory = Path(directory)
        files = [b.model.save(directory / n / f"{n}.json") for n, b in self.builds.items()]
        return files + write_atlas(self.table, directory)

    def report(self) -> str:
        """The comparison in Markdown (:func:`railseat.atlas_report.atlas_markdown`), each
        entry's report linked as ``<name>/report.md``."""
        return atlas_markdown(self.table, figure="atlas_comparison.png",
                              reports={n: f"{n}/report.md" for n in self.table.index})


def build_atlas(outdir: str | Path, names: list[str] | None = None, progress=None,
                save: bool = True, **runner) -> Atlas:
    """Build every (or the named) atlas model under ``outdir/<name>`` and compare them.

    Returns an :class:`Atlas` (the comparison table and the builds; ``table, builds =
    build_atlas(...)`` unpacks it); with ``save`` writes each model's JSON,
    ``comparison.csv``, ``atlas.md`` and ``atlas_comparison.png`` (:meth:`Atlas.save`).
    """
    outdir = Path(outdir)
    entries = atlas_entries(names)
    # one pool for every entry's runs, kept busy while the finished studies are analysed
    builds = build_models({e.name: e.run for e in entries}, outdir, progress=progress,
                          **runner)
    rows = []
    for e in entries:
        b = builds[e.name]
        b.model.provenance.update({"atlas_entry": e.name, "description": e.description})
        rows.append(comparison_row(e, b))
    atlas = Atlas(comparison_table(rows), builds)
    if save:
        atlas.save(outdir)
    return atlas


#: A rebuilt model matches the shipped one where its coefficients are within this of them
#: (relative; a small term against a thousandth of the constant). Rounding-level changes
#: — a numpy or scipy release, the kernel's order of sums — move the floating slab's
#: coefficients by up to 7e-6 (its LSR is the least Gaussian of the atlas, R² 0.43), the
#: others' by up to 1e-6; a change of the physics moves them by 1e-4 and more.
REBUILD_RTOL = 2e-5


def compare_with_shipped(builds: dict[str, ModelBuild]) -> dict:
    """Largest relative difference of each rebuilt model's coefficients from the shipped
    one (``None`` where no model is shipped); the rebuild matches where it is ≤
    :data:`REBUILD_RTOL`."""
    out = {}
    for name, b in builds.items():
        if name not in shipped_model_names():
            out[name] = None
            continue
        ship = json.loads(shipped_model_text(name))["coefficients"]
        new = b.model.coefficients
        worst = 0.0
        for resp in ("A", "B"):
            for term, v in ship[resp].items():
                scale = max(abs(v), abs(ship[resp]["1"]) * 1e-3)
                worst = max(worst, abs(new[resp][term] - v) / scale)
        out[name] = worst
    return out
