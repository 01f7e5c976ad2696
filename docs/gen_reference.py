"""Reference pages generated from the code at every docs build (so they cannot drift):
run-file, study-file and parameter-set keys from the pydantic models, the built-in
parameter sets from their TOML files, every CLI command and option from typer, the API
from the docstrings. A field without a description fails the build."""

from __future__ import annotations

import tomllib
from importlib.resources import files

import mkdocs_gen_files
import typer
from pydantic import BaseModel

from railseat import params
from railseat.cli import app
from railseat.irregularity import IrregularityComponent
from railseat.simulation import RUN_PARTS, RunConfig
from railseat.studies import StudyConfig
from railseat.units import QUANTITIES, UNITS


def _constraints(info) -> str:
    out = params.constraint_texts(info)
    plausible = (info.json_schema_extra or {}).get("plausible")
    if plausible:
        out.append(f"plausible {plausible[0]:g}…{plausible[1]:g} (SI)")
    return ", ".join(out)


def _type(ann) -> str:
    s = getattr(ann, "__name__", None) or str(ann)
    return s.replace("typing.", "").replace("railseat.", "").replace("|", "or")


def _default(info) -> str:
    if info.is_required():
        return "required"
    d = info.default if info.default_factory is None else info.default_factory()
    if isinstance(d, BaseModel):
        return "(paper's reference case)"
    if isinstance(d, tuple) and d and isinstance(d[0], BaseModel):
        return "; ".join(f"`{x.model_dump(exclude_none=True)}`" for x in d)
    return f"`{d!r}`"


def field_table(model: type[BaseModel], prefix: str = "", only=None) -> str:
    rows = ["| key | type | default | description | allowed |", "|---|---|---|---|---|"]
    for name, info in model.model_fields.items():
        if only is not None and name not in only:
            continue
        if not info.description:
            raise RuntimeError(f"{model.__name__}.{name} has no description: give every "
                               "field one (the docs reference is built from them)")
        desc = info.description.replace("|", "\\|").replace("\n", " ")
        rows.append(f"| `{prefix}{name}` | {_type(info.annotation)} | {_default(info)} | "
                    f"{desc} | {_constraints(info)} |")
    return "\n".join(rows) + "\n"


with mkdocs_gen_files.open("reference/run-file.md", "w") as f:
    f.write("# Run-file keys\n\nA run file (TOML) may set any of these keys; a missing key "
            "takes the paper's reference case (Liu et al. 2021, Table 3 condition 1). A bare "
            "number is SI; a string may carry its unit. Generated from "
            "`railseat.simulation.RunConfig`. The file is flat; in Python the run is also "
            "seen in four parts (`cfg.scenario`, `cfg.track_model`, `cfg.solver`, "
            "`cfg.outputs`; `RunConfig.from_parts(...)` puts them together), the keys below "
            "grouped by part.\n\n")
    for part, keys in RUN_PARTS.items():
        f.write(f"## {part.replace('_', ' ').capitalize()} (`cfg.{part}`)\n\n")
        f.write(field_table(RunConfig, only=keys))
        f.write("\n")
    f.write("\n## `[[irregularity]]` components\n\n")
    f.write(field_table(IrregularityComponent))

with mkdocs_gen_files.open("reference/study-file.md", "w") as f:
    f.write("# Study-file keys\n\nA study file (TOML) holds a `[base]` table (any run-file "
            "key) and these keys. Generated from `railseat.studies.StudyConfig`.\n\n")
    f.write(field_table(StudyConfig))
    f.write("\nA factor of a design (`[[factors]]`) has `name` (a study parameter), `unit`, "
            "`lower`, `upper` and optionally `symbol`. Study parameters:\n\n")
    from railseat.study.parameters import PARAMETERS

    f.write("| name | SI unit | meaning |\n|---|---|---|\n")
    for k, (u, d) in PARAMETERS.items():
        f.write(f"| `{k}` | {u} | {d} |\n")

with mkdocs_gen_files.open("reference/parameter-set-keys.md", "w") as f:
    f.write("# Parameter-set keys\n\nTrack, rail and vehicle parameter sets are TOML files; "
            "every quantity may carry its unit. Generated from the models in "
            "`railseat.params`.\n\n")
    for model, prefix in ((params.Track, ""), (params.RailSection, "rail."),
                          (params.Fastening, "fastening."), (params.Trackbed, "trackbed."),
                          (params.Subsoil, "subsoil."), (params.Sleeper, "sleeper."),
                          (params.Ballast, "ballast."), (params.Slab, "slab."),
                          (params.Isolator, "isolator."), (params.Vehicle, ""),
                          (params.Consist, "")):
        f.write(f"## {model.__name__}\n\n{(model.__doc__ or '').strip()}\n\n")
        f.write(field_table(model, prefix))
        f.write("\n")
    f.write("## Plausibility ranges\n\nA value outside its range is refused with the unit "
            "probably meant (`railseat.units.QUANTITIES`).\n\n| quantity | range |\n|---|---|\n")
    for k, q in QUANTITIES.items():
        f.write(f"| `{k}` | {q.describe()} |\n")
    f.write("\n## Units\n\n| unit | SI factor | kind |\n|---|---|---|\n")
    for u, (fac, dim) in UNITS.items():
        f.write(f"| `{u}` | {fac:g} | {dim} |\n")

with mkdocs_gen_files.open("reference/parameter-sets.md", "w") as f:
    f.write("# Built-in parameter sets\n\nThe TOML files shipped in `railseat/params`, with "
            "their values (as written, with units) and sources.\n\n")
    root = files("railseat") / "params"
    for kind in ("tracks", "rails", "vehicles", "consists"):
        f.write(f"## {kind.capitalize()}\n\n")
        for name in params.available(kind):
            data = tomllib.loads((root / kind / f"{name}.toml").read_text(encoding="utf-8"))
            f.write(f"### `{name}`\n\n{data.get('description', '')}\n\n"
                    f"Source: {data.get('source', '—')}\n\n| key | value |\n|---|---|\n")

            def rows(d, pre=""):
                for k, v in d.items():
                    if k in ("name", "description", "source"):
                        continue
                    if isinstance(v, dict):
                        yield from rows(v, f"{pre}{k}.")
                    else:
                        yield f"| `{pre}{k}` | {v} |\n"

            f.writelines(rows(data))
            f.write("\n")


def _cli_pages() -> str:
    import click

    root = typer.main.get_command(app)
    out = ["# Command line\n\nGenerated from the typer application `railseat.cli.app`. "
           "Every dimensional option takes \"number unit\" or a bare SI number.\n"]

    def walk(cmd, path):
        if isinstance(cmd, click.Group):
            for name in sorted(cmd.commands):
                yield from walk(cmd.commands[name], [*path, name])
        else:
            yield path, cmd

    for path, cmd in walk(root, []):
        out.append(f"\n## `railseat {' '.join(path)}`\n\n{(cmd.help or '').strip()}\n")
        rows = []
        for p in cmd.params:
            if isinstance(p, click.Argument):
                rows.append(f"| `{p.name.upper()}` (argument) | {p.type.name} | "
                            f"{'' if p.required else repr(p.default)} | "
                            f"{getattr(p, 'help', '') or ''} |")
            elif isinstance(p, click.Option) and p.name != "help":
                default = "" if p.is_flag or p.default is None else f"`{p.default}`"
                rows.append(f"| `{', '.join(p.opts)}` | {p.type.name} | {default} | "
                            f"{(p.help or '').replace('|', '/')} |")
        if rows:
            out.append("| option | type | default | help |\n|---|---|---|---|\n"
                       + "\n".join(rows) + "\n")
    return "\n".join(out)


with mkdocs_gen_files.open("reference/cli.md", "w") as f:
    f.write(_cli_pages())

API = {
    "Parameters and units": ["railseat.units", "railseat.errors", "railseat.params",
                             "railseat.io"],
    "Models": ["railseat.track", "railseat.vehicle", "railseat.contact",
               "railseat.irregularity"],
    "Simulation": ["railseat.simulation", "railseat.solver", "railseat.kernel"],
    "LSR": ["railseat.lsr.fit", "railseat.lsr.static", "railseat.lsr.classical",
            "railseat.lsr.dynamic_factors", "railseat.lsr.extract", "railseat.lsr.superpose"],
    "Studies and prediction": ["railseat.study.design", "railseat.study.regression",
                               "railseat.study.sensitivity", "railseat.study.runner",
                               "railseat.study.parameters", "railseat.studies",
                               "railseat.prediction", "railseat.rsl"],
    "Design answers and exports": ["railseat.design_load", "railseat.sweep", "railseat.export",
                                   "railseat.spectra"],
    "Case study": ["railseat.cases.liu2021", "railseat.cases.liu2021_report"],
}
with mkdocs_gen_files.open("reference/api.md", "w") as f:
    f.write("# Python API\n\nGenerated from the docstrings (numpy style; units in "
            "brackets, sources in each docstring).\n")
    for section, mods in API.items():
        f.write(f"\n# {section}\n")
        for m in mods:
            f.write(f"\n::: {m}\n")
