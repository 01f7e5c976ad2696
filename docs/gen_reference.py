"""Reference pages generated from the code at every docs build (so they cannot drift):
run-file, study-file and parameter-set keys from the pydantic models, the built-in
parameter sets from their TOML files, every CLI command and option from typer, the API
from the docstrings. A field without a description fails the build."""

from __future__ import annotations

import re
import tomllib
from importlib.resources import files

import mkdocs_gen_files
from pydantic import BaseModel

from railseat import params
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
    q = QUANTITIES.get((info.json_schema_extra or {}).get("quantity", ""))
    if q is not None and isinstance(d, float):  # in the unit a reader writes ("80 km/h")
        return f'`"{d / UNITS[q.display][0]:.6g} {q.display}"`'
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
        rows.append(f"| <code style=\"white-space: nowrap\">{prefix}{name}</code> | "
                    f"{_type(info.annotation)} | {_default(info)} | "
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


#: One example of every command (the build fails on a command without one).
CLI_EXAMPLES = {
    "atlas": "railseat atlas a-type-monolithic b-type-floating-slab -o out/atlas",
    "bench": "railseat bench --json",
    "build-model": 'railseat build-model my-track.toml --range "fastening_stiffness=20 MN/m..'
                   '60 MN/m" -o out/my-model',
    "classical": "railseat classical zhai-ballasted-main-line --json",
    "design": "railseat design examples/study-design.toml -o out/design",
    "design-load": 'railseat design-load --fastening-stiffness "25 MN/m" --fastening-spacing '
                   '"0.65 m" --axle-load "16 t" --speed "100 km/h" -o design-load.json',
    "dynamic-factors": 'railseat dynamic-factors --speeds "40,60,80,100 km/h" '
                       "-o out/dynamic-factors",
    "export": "railseat export run.nc -o histories.csv --psd psd.csv --bands bands.csv",
    "info": "railseat info",
    "kernel": "railseat kernel build",
    "list": "railseat list tracks",
    "lsr": "railseat lsr run.nc --method bogie-half --plot lsr.png -o curve.csv",
    "predict": 'railseat predict liu2021 --fastening-stiffness "35 MN/m" '
               '--fastening-spacing "0.6 m" --axle-load "14.8 t"',
    "reproduce liu2021": "railseat reproduce liu2021 -o out/liu2021",
    "reproduce verification": "railseat reproduce verification -o out/verification",
    "rsl": 'railseat rsl liu2021 --consist a-type-6car --speed "80 km/h" -o rsl.nc '
           "--plot rsl.png",
    "sensitivity": "railseat sensitivity -o out/sensitivity",
    "simulate": "railseat simulate examples/run-6car.toml -o run.nc",
    "static": "railseat static metro-floating-slab --position 0.3 --plot static.png",
    "sweep": 'railseat sweep --factor "fastening_stiffness=20 MN/m..60 MN/m" --points 9 '
             "-o out/sweep",
}


def _cell(text) -> str:
    return str(text).replace("|", "\\|").replace("\n", " ")


def _ptype(p) -> str:
    """A parameter's type as a reader names it (typer's own parameter objects carry a
    type descriptor, not click's ``type``)."""
    if getattr(p, "is_flag", False):
        return "flag"
    ann = getattr(getattr(p, "type_descriptor", None), "annotation", None)
    name = getattr(ann, "__name__", None)
    return {"str": "text", "int": "integer", "float": "number", "Path": "path"}.get(
        name, name or "text")


def _first_sentence(text: str | None) -> str:
    """A command's help up to its first full stop (its summary line may wrap)."""
    flat = " ".join((text or "").split())
    flat = re.sub(r":(?:func|class|meth|mod|data|attr):`~?([^`]+)`", r"`\1`", flat)
    m = re.search(r"(?<!\bal)(?<!\be\.g)(?<!\bi\.e)\.(\s|$)", flat)
    return flat[:m.start() + 1] if m else flat


def cli_commands():
    """(path, click command) of every leaf command of the typer app."""
    from railseat.cli import command_paths

    return command_paths()


def _cli_pages() -> str:
    out = ["# Command line\n\nGenerated from the typer application `railseat.cli.app` at "
           "every docs build: every command, its arguments and options with their defaults, "
           "and an example. Every dimensional option takes \"number unit\" (`\"25 MN/m\"`) "
           "or a bare SI number; a bare number is refused for a speed (m/s or km/h?). "
           "Exit status: 0 done, 1 a run or study failed (or no design value), 2 a bad "
           "input, 130 interrupted.\n"]
    commands = cli_commands()
    missing = [" ".join(p) for p, _ in commands if " ".join(p) not in CLI_EXAMPLES]
    if missing:
        raise RuntimeError(f"docs/gen_reference.py: no CLI_EXAMPLES entry for {missing}")
    out.append("| command | what it does |\n|---|---|\n" + "\n".join(
        f"| [`railseat {' '.join(p)}`](#railseat-{'-'.join(p)}) | "
        f"{_cell(_first_sentence(c.help))} |" for p, c in commands) + "\n")
    for path, cmd in commands:
        name = " ".join(path)
        args = [p for p in cmd.params if p.param_type_name == "argument"]
        usage = " ".join([f"railseat {name}", "[OPTIONS]",
                          *(p.name.upper() if p.required else f"[{p.name.upper()}]"
                            for p in args)])
        out.append(f"\n## `railseat {name}` {{#railseat-{'-'.join(path)}}}\n\n"
                   f"```\n{usage}\n```\n\n{(cmd.help or '').strip()}\n")
        rows = []
        for p in cmd.params:
            if p.param_type_name == "argument":
                rows.append(f"| `{p.name.upper()}` (argument) | {_ptype(p)} | "
                            f"{'' if p.required or p.default is None else f'`{p.default}`'} | "
                            f"{_cell(getattr(p, 'help', '') or '')} |")
            elif p.param_type_name == "option" and p.name != "help":
                if p.is_flag:
                    default = "off"
                elif p.default is None:
                    default = ""
                else:
                    default = f"`{p.default}`"
                rows.append(f"| `{', '.join(p.opts)}` | {_ptype(p)} | {default} | "
                            f"{_cell(p.help or '')} |")
        if rows:
            out.append("| argument / option | type | default | help |\n|---|---|---|---|\n"
                       + "\n".join(rows) + "\n")
        out.append(f"\nExample:\n\n```bash\n{CLI_EXAMPLES[name]}\n```\n")
    return "\n".join(out)


with mkdocs_gen_files.open("reference/cli.md", "w") as f:
    f.write(_cli_pages())

#: The API summary by task: (name as written, module where it is documented).
TASKS = {
    "Describe a track, a vehicle, a run": [
        ("load_track", "railseat.params"), ("load_consist", "railseat.params"),
        ("Track", "railseat.params"), ("Vehicle", "railseat.params"),
        ("RunConfig", "railseat.simulation"), ("load_run", "railseat.simulation"),
        ("to_si", "railseat.units")],
    "Simulate (moving loading method)": [
        ("simulate", "railseat.simulation"), ("simulate_arrays", "railseat.simulation"),
        ("write_netcdf", "railseat.io"), ("open_result", "railseat.io"),
        ("check_simulation_result", "railseat.result_checks")],
    "LSR curves, static and classical methods": [
        ("extract_lsr", "railseat.lsr.extract"), ("LSRCurve", "railseat.lsr.extract"),
        ("fit_lsr", "railseat.lsr.fit"), ("static_lsr", "railseat.lsr.static"),
        ("static_worst_position", "railseat.lsr.static"),
        ("support_stiffness", "railseat.support"), ("critical_speed", "railseat.support")],
    "Studies and the prediction model": [
        ("sensitivity_study", "railseat.studies"), ("SensitivityStudy", "railseat.studies"),
        ("design_study", "railseat.studies"), ("DesignStudy", "railseat.studies"),
        ("build_model", "railseat.model_builder"), ("run_study", "railseat.study.runner"),
        ("PredictionModel", "railseat.prediction"), ("builtin_model", "railseat.prediction")],
    "Rail seat loads, design values, exports": [
        ("rsl_history", "railseat.rsl"), ("design_load", "railseat.design_load"),
        ("DesignLoad", "railseat.design_load"), ("peak_statistics", "railseat.extremes"),
        ("psd", "railseat.spectra"), ("sweep_model", "railseat.sweep"),
        ("sweep_simulations", "railseat.sweep")],
    "Check a model against independent references": [
        ("discrete_support_reactions", "railseat.reference"),
        ("layered_support_reactions", "railseat.reference"),
        ("moving_load_steady_state", "railseat.reference"),
        ("double_beam_steady_state", "railseat.reference"),
        ("pinned_pinned_frequency", "railseat.reference"),
        ("hht_amplification", "railseat.reference"),
        ("half_car_natural_frequencies", "railseat.reference")],
}

#: One reference page per area: the modules on it (each shows its ``__all__`` only).
API = {
    "parameters": ("Parameters and units", ["railseat.units", "railseat.params",
                                            "railseat.errors"]),
    "models": ("Track, vehicle, contact, irregularity",
               ["railseat.track", "railseat.vehicle", "railseat.contact",
                "railseat.irregularity", "railseat.support"]),
    "simulation": ("Simulation and results", ["railseat.simulation", "railseat.io",
                                              "railseat.result_checks"]),
    "lsr": ("LSR: extraction, fit, static and classical methods",
            ["railseat.lsr.extract", "railseat.lsr.fit", "railseat.lsr.static",
             "railseat.lsr.classical", "railseat.lsr.dynamic_factors",
             "railseat.lsr.superpose"]),
    "studies": ("Studies and the prediction model",
                ["railseat.studies", "railseat.model_builder", "railseat.study.design",
                 "railseat.study.regression", "railseat.study.sensitivity",
                 "railseat.study.runner", "railseat.study.parameters", "railseat.prediction",
                 "railseat.atlas", "railseat.studies_report", "railseat.atlas_report"]),
    "design": ("Rail seat loads, design values, exports",
               ["railseat.rsl", "railseat.design_load", "railseat.extremes", "railseat.sweep",
                "railseat.export", "railseat.spectra"]),
    "reference": ("Independent references", ["railseat.reference"]),
    "case-study": ("The paper's case study", ["railseat.cases.liu2021",
                                              "railseat.cases.liu2021_data",
                                              "railseat.cases.liu2021_report"]),
    "internals": ("Internals (for contributors)", ["railseat.solver", "railseat.kernel",
                                                  "railseat.kernel.structs"]),
}


def _public(module: str) -> list[str]:
    import importlib

    m = importlib.import_module(module)
    names = getattr(m, "__all__", None)
    if names is None:
        raise RuntimeError(f"{module} has no __all__: the API reference shows a module's "
                           "public names only")
    return [n for n in names if not n.startswith("_")]


def _summary(module: str, name: str) -> str:
    import importlib

    obj = getattr(importlib.import_module(module), name)
    return _first_sentence((obj.__doc__ or "").strip().split("\n\n")[0])


page_of = {m: slug for slug, (_, mods) in API.items() for m in mods}
with mkdocs_gen_files.open("reference/api/index.md", "w") as f:
    f.write("# Python API\n\nThe public API by task (what `import railseat` offers is in "
            "`railseat.__all__`); each name links to its entry on its area's page. The "
            "docstrings give units in brackets and each formula's source. Quantities follow "
            "the units rule: a bare number is SI, a string may carry its unit.\n")
    for task, entries in TASKS.items():
        f.write(f"\n## {task}\n\n| name | what it is |\n|---|---|\n")
        for name, module in entries:
            if name not in _public(module):
                raise RuntimeError(f"docs TASKS: {module}.{name} is not in its __all__")
            f.write(f"| [`{name}`]({page_of[module]}.md#{module}.{name}) | "
                    f"{_cell(_summary(module, name))} |\n")
    f.write("\n## By area\n\n" + "".join(f"- [{title}]({slug}.md)\n"
                                         for slug, (title, _) in API.items()))
for slug, (title, mods) in API.items():
    with mkdocs_gen_files.open(f"reference/api/{slug}.md", "w") as f:
        f.write(f"# {title}\n")
        for m in mods:
            members = "".join(f"\n        - {n}" for n in _public(m))
            f.write(f"\n::: {m}\n    options:\n      members:{members}\n")
