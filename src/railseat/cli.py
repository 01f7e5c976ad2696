"""The ``railseat`` command line (typer + rich). Every result-printing command has --json.

Units rule (README, "Reliability"): every dimensional option takes "number unit"
(``--speed "80 km/h"``) or a bare SI number. Errors are one plain-text line on stderr; a
bad input exits with status 2, a failed computation with 1, Ctrl-C with 130 — never a
Python traceback (set ``RAILSEAT_DEBUG=1`` to see one for an unexpected error).
"""

from __future__ import annotations

import functools
import json
import os
import sys
from pathlib import Path
from typing import Annotated

import typer
from rich.console import Console
from rich.table import Table

from railseat.errors import InputError
from railseat.io import check_output, check_output_dir

app = typer.Typer(
    help="railseat: load sharing ratio (LSR) and rail seat loads under moving trains. "
    "SI units throughout; an LSR is a fraction of one wheel's load.",
    no_args_is_help=True,
    pretty_exceptions_enable=False,
    rich_markup_mode=None,  # usage errors as plain text lines, not a box
)
reproduce_app = typer.Typer(help="Reproduce published case studies.", no_args_is_help=True,
                            rich_markup_mode=None)


def _version_callback(value: bool) -> None:
    if value:
        from railseat._version import __version__

        typer.echo(f"railseat {__version__}")
        raise typer.Exit()


@app.callback()
def _main(
    version: Annotated[bool, typer.Option("--version", callback=_version_callback,
                                          is_eager=True, help="Print the version and exit.")]
    = False,
) -> None:
    """railseat: load sharing ratio (LSR) and rail seat loads under moving trains."""
app.add_typer(reproduce_app, name="reproduce")

# markup off: messages and file names with brackets ("[m/s]", "run[1].nc") print as they are
# off a terminal (piped into a log) tables are not cut to 80 columns
console = Console(markup=False, highlight=False, width=None if sys.stdout.isatty() else 250)
err_console = Console(stderr=True, markup=False, highlight=False,
                      width=None if sys.stderr.isatty() else 250)


from railseat._shell import say_kernel_builds  # noqa: E402

say_kernel_builds()


def _error(message: str) -> None:
    """One plain-text error line on stderr."""
    typer.echo(f"error: {message}", err=True)


def _warn(message: str) -> None:
    typer.echo(f"warning: {message}", err=True)


def _cli_speed(text: str, label: str = "--speed") -> float:
    """A speed option [m/s]. On the command line a bare number is refused with both of its
    readings: "100" is 360 km/h as SI m/s but mostly meant as 100 km/h (the commonest slip;
    in run files and Python a bare number stays SI, the units rule)."""
    from railseat.units import quantity

    try:
        v = float(str(text).strip())
    except ValueError:
        return quantity("speed", text, label=label)
    raise InputError(f"{label} {text}: give the speed with its unit — '{text} km/h' "
                     f"({v / 3.6:.4g} m/s) or '{text} m/s' ({v * 3.6:.4g} km/h)?")


def _handled(fn):
    """Run a command with railseat's error-to-exit mapping (errors.exit_code)."""

    @functools.wraps(fn)
    def wrapper(*args, **kwargs):
        from railseat.errors import failure

        try:
            return fn(*args, **kwargs)
        except (typer.Exit, typer.Abort, SystemExit):
            raise
        except KeyboardInterrupt:
            from railseat._shell import INTERRUPTED

            _error(INTERRUPTED)
            raise typer.Exit(130) from None
        except Exception as exc:
            if os.environ.get("RAILSEAT_DEBUG"):
                raise
            code, msg = failure(exc)
            _error(msg)
            raise typer.Exit(code) from None

    return wrapper


def command(typer_app: typer.Typer, name: str):
    """``@typer_app.command(name)`` with the error mapping."""

    def deco(fn):
        return typer_app.command(name)(_handled(fn))

    return deco


def _jsonable(obj):
    from railseat.io import jsonable

    return jsonable(obj)


def _df_table(df, title: str, fmt: str = "{:.4g}") -> Table:
    t = Table(title=title)
    t.add_column(str(df.index.name or ""))
    for c in df.columns:
        t.add_column(str(c), justify="right")
    for idx, row in df.iterrows():
        t.add_row(str(idx), *[fmt.format(v) if isinstance(v, float | int) else str(v)
                              for v in row.to_numpy()])
    return t


class _Progress:
    """Progress of study runs: a rich bar on a terminal (runs done, failed, ETA), plain
    lines off a terminal (a log keeps them). :meth:`stage` names the next stage."""

    def __init__(self, label: str):
        from rich.progress import (
            BarColumn,
            MofNCompleteColumn,
            Progress,
            TextColumn,
            TimeRemainingColumn,
        )

        self.live = err_console.is_terminal
        self.bar = Progress(TextColumn("{task.description}"), BarColumn(),
                            MofNCompleteColumn(), TextColumn("failed: {task.fields[failed]}"),
                            TimeRemainingColumn(), console=err_console, transient=True) \
            if self.live else None
        self.label = label
        self.task = None
        self._last = None

    def __enter__(self):
        if self.bar is not None:
            self.bar.__enter__()
        return self

    def __exit__(self, *exc):
        if self.bar is not None:
            self.bar.__exit__(*exc)

    def stage(self, label: str) -> None:
        """Start a new stage (a new bar, or a new line prefix)."""
        self.label = label
        self.task = None

    def __call__(self, done: int, failed: int, total: int) -> None:
        if self.bar is None:
            if (done, failed, total) != self._last:
                typer.echo(f"{self.label}: {done}/{total} done, {failed} failed", err=True)
                self._last = (done, failed, total)
            return
        if self.task is None:
            self.task = self.bar.add_task(self.label, total=max(total, 1), failed=0)
        self.bar.update(self.task, completed=done, total=max(total, 1), failed=failed)


def _executor_options(workers, dask_local, scheduler) -> dict:
    given = [n for n, v in (("--workers", workers), ("--dask-local", dask_local),
                            ("--scheduler", scheduler)) if v is not None]
    if len(given) > 1:
        raise InputError(f"give one of --workers, --dask-local, --scheduler, not {given}")
    for name, v in (("--workers", workers), ("--dask-local", dask_local)):
        if v is not None and not 1 <= v <= 1024:
            raise InputError(f"{name} {v}: the number of workers must be 1…1024")
    if scheduler:
        return {"kind": "dask", "scheduler": scheduler, "workers": None}
    if dask_local:
        return {"kind": "dask", "workers": dask_local}
    return {"kind": "local", "workers": workers}


Workers = Annotated[int | None, typer.Option("--workers", help="local worker processes "
                                             "(default: one per core)")]
DaskLocal = Annotated[int | None, typer.Option("--dask-local", help="start a dask "
                                               "LocalCluster with N workers")]
Scheduler = Annotated[str | None, typer.Option("--scheduler", help="address of an existing "
                                               "dask scheduler, e.g. tcp://host:8786")]
SetOpt = Annotated[list[str] | None, typer.Option(
    "--set", help="change one key, KEY=VALUE with its unit (repeatable): a run-file key "
    "(speed=\"90 km/h\"), a track table's key (isolator.stiffness=\"10 MN/m\") or a "
    "vehicle key (primary_stiffness=\"1 MN/m\"); validated like the file")]
AllowOverspeed = Annotated[bool, typer.Option(
    "--allow-overspeed", help="simulate above the vehicle's maximum operating speed (its "
    "max_operating_speed) or at the track's critical speed; refused otherwise")]


@command(reproduce_app, "liu2021")
def reproduce_liu2021(
    from_table: Annotated[bool, typer.Option(
        "--from-table", help="Rebuild eqs. (7)-(8) and the error analysis from Table 5 alone "
        "(no simulation).")] = False,
    quick: Annotated[bool, typer.Option("--quick", help="coarse version (about a minute)")] =
    False,
    outdir: Annotated[Path, typer.Option("-o", "--outdir", help="Output directory for "
                                         "figures, tables and report.md.")] = Path("out/liu2021"),
    workers: Workers = None, dask_local: DaskLocal = None, scheduler: Scheduler = None,
    as_json: Annotated[bool, typer.Option("--json", help="Print results as JSON.")] = False,
) -> None:
    """Reproduce Liu et al. (2021), Shock and Vibration 5530474 (Shijiazhuang Metro Line 1).

    By default everything is simulated: the verification of §2.3, the sensitivity study
    (Table 3), the orthogonal test (Table 5), the regressions (eqs. 7–8), the error analysis
    and a Markdown report beside the paper's numbers. Interrupted runs resume.
    """
    from railseat.cases import liu2021

    if not from_table:
        import time

        t0 = time.perf_counter()
        check_output_dir(outdir)
        with _Progress("liu2021 runs") as prog:
            res = liu2021.reproduce(outdir, quick=quick, progress=prog,
                                    **_executor_options(workers, dask_local, scheduler))
        report = res.save()
        wall = time.perf_counter() - t0
        if as_json:
            out = {"report": str(report), "wall_time_s": wall, **res.to_dict()}
            typer.echo(json.dumps(_jsonable(out), indent=2))
            return
        console.print(report.read_text(encoding="utf-8"))
        console.print(f"wrote {report} and, self-contained with its figures, "
                      f"{report.with_suffix('.html')} ({wall:.1f} s)")
        return

    check_output_dir(outdir)
    res = liu2021.reproduce_from_table(outdir)
    if as_json:
        typer.echo(json.dumps(_jsonable(res.to_dict()), indent=2))
        return
    from railseat.cases.liu2021_report import table_reproduction_parts

    parts = table_reproduction_parts(res)
    for line in parts["head"]:
        console.print(line)
    console.print(_df_table(res.coding, "Table 4 — factor level coding (rebuilt)"))
    for line in parts["equations"]:
        console.print(line)
    err = res.errors.xs("relative_error", axis=1, level=1) * 100
    err.columns = [f"δ{c} [%]" for c in err.columns]
    console.print(_df_table(err, "Relative error of the regression at each run (Fig. 11a)",
                            "{:+.2f}"))
    for line in parts["lack_of_fit"]:
        console.print(line)
    for p in res.files:
        console.print(f"wrote {p}")


StudyArg = Annotated[Path | None, typer.Argument(help="Study file (TOML); defaults to the "
                                                 "paper's study on the reference case.")]


def _load_study_or_exit(path, command: str):
    from railseat.studies import load_study

    study = load_study(path)
    study.refuse_unused(command, f"study file {path}")
    return study


def _study_messages(study) -> None:
    for m in study.messages:
        _warn(m)


def _run_study_command(label: str, fn, *args, **kwargs):
    """Run a study with a progress bar (errors and Ctrl-C: see :func:`_handled`)."""
    check_output_dir(args[1])
    with _Progress(label) as prog:
        return fn(*args, progress=prog, **kwargs)


@command(app, "sensitivity")
def sensitivity_cmd(
    study: StudyArg = None,
    outdir: Annotated[Path | None, typer.Option("-o", "--outdir")] = None,
    workers: Workers = None, dask_local: DaskLocal = None, scheduler: Scheduler = None,
    as_json: Annotated[bool, typer.Option("--json", help="Print results as JSON.")] = False,
) -> None:
    """One-at-a-time sensitivity of A and B (Table 3, eqs. 2–3, Fig. 10) from simulations."""
    from railseat.studies import sensitivity_study

    sc = _load_study_or_exit(study, "sensitivity")
    out = outdir or Path(sc.outdir or "out/sensitivity")
    res = _run_study_command("sensitivity runs", sensitivity_study, sc.base, out,
                             change=sc.change, parameters=sc.parameters, method=sc.method,
                             **_executor_options(workers, dask_local, scheduler))
    _study_messages(res.study)
    if as_json:
        typer.echo(json.dumps(_jsonable(res.to_dict()), indent=2))
    else:
        console.print(_df_table(res.coefficients, "A and B of each condition"))
        console.print(_df_table(res.to_frame(), "Sensitivity of A and B (eq. 3), ranked"))
        for p in res.files:
            console.print(f"wrote {p}")
    if res.failed:
        from railseat.study.runner import StudyRunsFailed

        raise StudyRunsFailed("sensitivity study (the tables mark the missing conditions)",
                              res.failed)


@command(app, "design")
def design_cmd(
    study: StudyArg = None,
    outdir: Annotated[Path | None, typer.Option("-o", "--outdir")] = None,
    workers: Workers = None, dask_local: DaskLocal = None, scheduler: Scheduler = None,
    as_json: Annotated[bool, typer.Option("--json", help="Print results as JSON.")] = False,
) -> None:
    """Quadratic regression orthogonal test from simulations → regressions, prediction model."""
    from railseat.studies import design_study

    sc = _load_study_or_exit(study, "design")
    out = outdir or Path(sc.outdir or "out/design")
    res = _run_study_command("design runs", design_study, sc.base, out,
                             factors=list(sc.factors),
                             center_runs=sc.center_runs, fraction=sc.fraction, method=sc.method,
                             **_executor_options(workers, dask_local, scheduler))
    _study_messages(res.study)
    if as_json:
        typer.echo(json.dumps(_jsonable(res.to_dict(out)), indent=2))
        return
    console.print(_df_table(res.design.coding_table(), "factor level coding (Table 4)"))
    console.print(_df_table(res.table.drop(columns=["kind", "hash"]),
                            "design and results (Table 5)"))
    for s in res.surfaces.values():
        console.print(s.equation())
        console.print("   " + s.to_actual_units().equation())
    for p in res.files:
        console.print(f"wrote {p}")


def _model_or_exit(model: str):
    from railseat.prediction import PredictionModel

    return PredictionModel.load(model)


def _factor_values(model, stiffness: str | None, spacing: str | None, extra: list[str] | None,
                   track: str | None) -> dict:
    from railseat.prediction import option_factor_values

    return option_factor_values(model, stiffness, spacing, extra, track)


ModelArg = Annotated[str, typer.Argument(help="prediction model: a JSON file (build-model "
                                         "writes one) or a built-in name, 'liu2021' (the "
                                         "paper's) or an atlas model (`railseat list models`)")]
StiffOpt = Annotated[str | None, typer.Option("--fastening-stiffness", help="k_f: bare SI "
                                              "[N/m] or with unit ('40 MN/m')")]
SpacingOpt = Annotated[str | None, typer.Option("--fastening-spacing", help="a: bare SI [m] "
                                                "or with unit ('600 mm')")]
FactorOpt = Annotated[list[str] | None, typer.Option("--factor", help="other factor of the "
                                                     "model, NAME=VALUE (SI or with unit)")]
ExtrapolateOpt = Annotated[bool, typer.Option(
    "--extrapolate", help="use the prediction model outside its domain (refused otherwise; "
    "even then an LSR above 100 % or a curve that does not decay is refused)")]


def _check_model_use(m, model: str, track: str | None = None,
                     consist: str | None = None) -> None:
    from railseat.prediction import check_model_use

    check_model_use(m, model, track, consist)


TrackOpt = Annotated[str | None, typer.Option("--track", help="track set giving defaults "
                                              "for missing factors (default: the model's "
                                              "own track, else the paper's)")]


def _domain_warnings(fn):
    import warnings

    from railseat.study.regression import DomainWarning

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", DomainWarning)
        out = fn()
    msgs = [str(w.message) for w in caught if issubclass(w.category, DomainWarning)]
    for m in msgs:
        _warn(m)
    return out, msgs


@command(app, "predict")
def predict_cmd(
    model: ModelArg,
    fastening_stiffness: StiffOpt = None, fastening_spacing: SpacingOpt = None,
    factor: FactorOpt = None,
    axle_load: Annotated[str | None, typer.Option("--axle-load", help="static axle load: bare "
                                                  "SI [kg], a mass ('14.8 t') or a force "
                                                  "('145 kN')")] = None,
    dynamic_factor: Annotated[float, typer.Option(help="wheel load multiplier, 1…5")] = 1.0,
    track: TrackOpt = None, extrapolate: ExtrapolateOpt = False,
    plot: Annotated[Path | None, typer.Option("--plot", help="figure of γ(x) (.png, .pdf, "
                                              ".svg); with --consist also the rail seat "
                                              "load history of one fastening")] = None,
    consist: Annotated[str | None, typer.Option(help="with --plot: a train whose rail seat "
                                                "load history (static wheel loads) is "
                                                "drawn")] = None,
    speed: Annotated[str, typer.Option(help="with --consist: train speed with its "
                                       "unit ('80 km/h'; a bare number is refused)")] = "80 km/h",
    as_json: Annotated[bool, typer.Option("--json", help="Print results as JSON.")] = False,
) -> None:
    """A, B, the LSR curve, the peak LSR and the maximum rail seat load from a model."""
    if consist is not None and plot is None:
        raise InputError("--consist draws a rail seat load history: give --plot too")
    if speed != "80 km/h" and consist is None:
        raise InputError("--speed is the speed of the --consist history (with --plot): the "
                         "model's own prediction does not use it (a speed factor, if the "
                         "model has one, is --factor speed=…)")
    if plot is not None:
        check_output(plot, _FIGURE_SUFFIXES, "--plot")
    m = _model_or_exit(model)
    _check_model_use(m, model, track, consist)
    vals = _factor_values(m, fastening_stiffness, fastening_spacing, factor, track)
    from railseat.prediction import predict_case

    res, caught = _domain_warnings(lambda: predict_case(
        m, model, vals, axle_load=axle_load, dynamic_factor=dynamic_factor,
        extrapolate=extrapolate, consist=consist,
        speed=None if consist is None else _cli_speed(speed), track=track))
    out = res.summary(caught)
    if plot is not None:
        from railseat import plots

        plots.save(res.figure(), plot)
        out["plot"] = str(plot)
    if as_json:
        typer.echo(json.dumps(_jsonable(out), indent=2))
        return
    for line in res.report().splitlines():
        console.print(line)


@command(app, "rsl")
def rsl_cmd(
    model: ModelArg,
    consist: Annotated[str | None, typer.Option(
        help="consist or vehicle set; default a-type-6car, or the vehicle of the "
        "--wheel-loads run")] = None,
    speed: Annotated[str | None, typer.Option(
        help="train speed with its unit ('80 km/h'; a bare number is refused: m/s or km/h?); "
        "default 80 km/h, or the "
        "speed of the --wheel-loads run")] = None,
    fastening_stiffness: StiffOpt = None, fastening_spacing: SpacingOpt = None,
    factor: FactorOpt = None,
    track: Annotated[str | None, typer.Option(
        "--track", help="track set giving defaults for missing factors and, by default, the "
        "track the wheel loads are simulated on (default: the model's own track)")] = None,
    static_wheel_loads: Annotated[bool, typer.Option(
        "--static-wheel-loads", help="static wheel loads (half the axle load of every axle) "
        "instead of simulated dynamic ones; the history's step is --dt")] = False,
    wheel_loads: Annotated[Path | None, typer.Option(
        "--wheel-loads", help="simulation result (netCDF) whose dynamic wheel–rail forces "
        "are used instead of simulating them")] = None,
    seed: Annotated[int | None, typer.Option(
        help="irregularity seed of the simulated wheel loads (default 0)", min=0)] = None,
    n_fastenings: Annotated[int, typer.Option(help="row of fastenings", min=1, max=1000)] = 1,
    extrapolate: ExtrapolateOpt = False, allow_overspeed: AllowOverspeed = False,
    dt: Annotated[str | None, typer.Option(
        help="time step of a history with --static-wheel-loads: bare SI [s] or with unit "
        "('1 ms'; default); at least 10 steps per fastening spacing travelled (dynamic "
        "wheel loads keep their simulation's step)")] = None,
    output: Annotated[Path, typer.Option("-o", "--output", help="rsl.nc or rsl.csv")] =
    Path("rsl.nc"),
    plot: Annotated[Path | None, typer.Option("--plot", help="PNG of the history")] = None,
    as_json: Annotated[bool, typer.Option("--json", help="Print a summary as JSON.")] = False,
) -> None:
    """Rail seat load time history of a fastening (or a row) for a whole train.

    The wheel loads are the dynamic wheel–rail forces of the consist simulated at the speed
    on the model's track (default irregularity, --seed), or those of a simulation result
    (--wheel-loads), or static (--static-wheel-loads); the attribute (netCDF) or column
    (CSV) wheel_loads says which."""
    from railseat.io import check_distinct_outputs
    from railseat.rsl import from_model, wheel_load_route

    check_output(output, (".nc", ".csv"), "--output")
    if plot is not None:
        check_output(plot, _FIGURE_SUFFIXES, "--plot")
    check_distinct_outputs({"--output": output, "--plot": plot},
                           {"--wheel-loads": wheel_loads})
    route = wheel_load_route(static_wheel_loads, wheel_loads, dt, seed)
    m = _model_or_exit(model)
    _check_model_use(m, model, track, consist)
    vals = _factor_values(m, fastening_stiffness, fastening_spacing, factor, track)
    p, _ = _domain_warnings(lambda: m.predict(**vals, extrapolate=extrapolate))
    res = from_model(m, p.A, p.B, vals, model_name=model, route=route, consist=consist,
                     speed=None if speed is None else _cli_speed(speed), track=track,
                     wheel_loads=wheel_loads, seed=seed, n_fastenings=n_fastenings, dt=dt,
                     allow_overspeed=allow_overspeed, simulate=_run_with_progress, warn=_warn)
    res.save(output)
    if plot is not None:
        from railseat import plots

        plots.save(plots.rsl_figure(res.history), plot)
    _print_summary(res.summary(output), as_json)


def _print_summary(summary: dict, as_json: bool) -> None:
    """A summary as JSON, or one "key: value" line each."""
    if as_json:
        typer.echo(json.dumps(_jsonable(summary), indent=2))
        return
    for k, val in summary.items():
        console.print(f"{k}: {val}")


_FIGURE_SUFFIXES = (".png", ".pdf", ".svg")


TrackArg = Annotated[str, typer.Argument(
    help="Track parameter set: a TOML file or a built-in name (`railseat list tracks` "
    "lists them).")]


@command(app, "static")
def static_cmd(
    track: TrackArg = "shijiazhuang-line1-monolithic",
    position: Annotated[list[str] | None, typer.Option(
        "--position", help="Extra load position(s) relative to a fastening: bare SI [m] or "
        "with unit ('300 mm'); repeat for several.")] = None,
    rigid: Annotated[bool, typer.Option("--rigid", help="Fastenings on a rigid base.")] = False,
    as_json: Annotated[bool, typer.Option("--json", help="Print results as JSON.")] = False,
    plot: Annotated[Path | None, typer.Option("--plot", help="Write the static LSR curve "
                                              "and the shares to this PNG file.")] = None,
) -> None:
    """Static loading method: fastening shares under a static wheel load."""
    from railseat.lsr.static import load_cases, static_curve
    from railseat.params import load_track
    from railseat.units import to_si

    if plot is not None:
        check_output(plot, _FIGURE_SUFFIXES, "--plot")
    tr = load_track(track)
    if rigid:
        tr = tr.rigid()
    a = tr.fastening.spacing
    labels, res, data = load_cases(tr, [to_si(p, "length", name="--position")
                                        for p in position or []])
    if plot is not None:
        from railseat import plots

        D, g = static_curve(tr)
        plots.save(plots.static_lsr_figure(D, g, res, labels), plot)
    if as_json:
        typer.echo(json.dumps(_jsonable({"track": tr.name, "base": tr.base,
                                         "spacing_m": a, "cases": data}), indent=2))
        return
    console.print(f"Static loading method — track {tr.name} ({tr.base} base), "
                  f"k_f = {tr.fastening.stiffness / 1e6:g} MN/m, a = {a:g} m")
    for d in data:
        console.print(f"load {d['load_position']}: {d['fastenings_over_1_percent']} "
                      f"fastenings carry > 1 % (Σ = {d['sum']:.4f})")
        t = Table()
        t.add_column("fastening")
        t.add_column("LSR [%]", justify="right")
        for k, v in d["shares"].items():
            if abs(v) >= 0.001:
                t.add_row(f"{k:+d}", f"{100 * v:.2f}")
        console.print(t)
    if plot is not None:
        console.print(f"wrote {plot}")


@command(app, "classical")
def classical_cmd(
    track: TrackArg = "shijiazhuang-line1-monolithic",
    as_json: Annotated[bool, typer.Option("--json", help="Print results as JSON.")] = False,
) -> None:
    """Classical rail-seat-load methods beside the static FE answer for the same track."""
    from railseat.lsr.classical import methods_beside_fe
    from railseat.params import load_track

    tr = load_track(track)
    a = tr.fastening.spacing
    rows = methods_beside_fe(tr)
    if as_json:
        typer.echo(json.dumps(_jsonable({"track": tr.name, "spacing_m": a,
                                         "fastening_stiffness_N_per_m": tr.fastening.stiffness,
                                         "methods": rows}), indent=2))
        return
    t = Table(title=f"Maximum rail seat load / wheel load — {tr.name} "
              f"(k_f = {tr.fastening.stiffness / 1e6:g} MN/m, a = {a:g} m)")
    for c in ("method", "max LSR [%]", "note", "source"):
        t.add_column(c, justify="right" if c.startswith("max") else "left")
    for r in rows:
        v = "n/a" if r["max_lsr"] is None else f"{100 * r['max_lsr']:.1f}"
        t.add_row(r["method"], v, r["note"], r["source"])
    console.print(t)


def _simulation_progress(label: str):
    """A progress bar for one simulation: a context giving the callback
    (:func:`railseat._shell.simulation_progress`)."""
    from railseat._shell import simulation_progress

    return simulation_progress(label)


def _run_with_progress(cfg, label: str, arrays: bool = False):
    """simulate (or, ``arrays``, simulate_arrays) with a progress bar."""
    from railseat.simulation import simulate, simulate_arrays

    with _simulation_progress(label) as progress:
        return (simulate_arrays if arrays else simulate)(cfg, progress=progress)


@command(app, "simulate")
def simulate_cmd(
    run_file: Annotated[Path | None, typer.Argument(help="Run file (TOML); every field "
                                                    "defaults to the paper's reference case "
                                                    "(one A-type car, 80 km/h).")] = None,
    output: Annotated[Path, typer.Option("-o", "--output", help="netCDF result file (.nc).")] =
    Path("run.nc"),
    settings: SetOpt = None,
    as_json: Annotated[bool, typer.Option("--json", help="Print a summary as JSON.")] = False,
) -> None:
    """Vertical vehicle–track coupled simulation (moving loading method) → netCDF."""
    from railseat._shell import render_simulate, simulation_progress
    from railseat.simulation import simulate_file

    with simulation_progress("simulating") as progress:
        summary = simulate_file(run_file, output, settings or (), progress=progress)
    render_simulate(summary, output, as_json)


@command(app, "bench")
def bench_cmd(
    as_json: Annotated[bool, typer.Option("--json", help="Print results as JSON.")] = False,
) -> None:
    """Benchmark the coupled simulation (one car and the 6-car train at 80 km/h)."""
    from railseat.bench import run_benchmarks

    res = run_benchmarks()
    if as_json:
        typer.echo(json.dumps(_jsonable(res), indent=2))
        return
    t = Table(title="railseat bench (one process per case, compile excluded)")
    t.add_column("quantity")
    for name in res:
        t.add_column(name, justify="right")
    for key in next(iter(res.values())):
        t.add_row(key, *[f"{r[key]:.4g}" if isinstance(r[key], float) else str(r[key])
                         for r in res.values()])
    console.print(t)


@command(app, "kernel")
def kernel_cmd(
    build_now: Annotated[bool, typer.Option("--build", help="Build the compiled kernel now "
                                            "(again, if it is there: repairs a damaged "
                                            "one).")] = False,
    as_json: Annotated[bool, typer.Option("--json", help="Print the status as JSON.")] = False,
) -> None:
    """Which time-stepping kernel runs (compiled ahead of time, or numba's JIT) and where
    the compiled one is cached (set by RAILSEAT_KERNEL and RAILSEAT_CACHE_DIR)."""
    from railseat import kernel

    if build_now:
        kernel.build()
    info = {**kernel.status(), "loaded": kernel.entry_points().origin}
    if as_json:
        typer.echo(json.dumps(info, indent=2))
        return
    t = Table(title="railseat kernel")
    t.add_column("quantity")
    t.add_column("value")
    for k, v in info.items():
        t.add_row(k, str(v))
    console.print(t)


@command(app, "lsr")
def lsr_cmd(
    result: Annotated[Path, typer.Argument(help="Simulation result (netCDF from "
                                           "'railseat simulate').")],
    method: Annotated[str, typer.Option(help="single | bogie-half | deconvolve")] =
    "bogie-half",
    normalise: Annotated[str, typer.Option(help="static (P0) | dynamic (wheel-rail force)")] =
    "static",
    x_max: Annotated[float, typer.Option(help="half-range of the curve in x = D/a")] = 3.0,
    as_json: Annotated[bool, typer.Option("--json", help="Print results as JSON.")] = False,
    plot: Annotated[Path | None, typer.Option("--plot", help="PNG of points, bands and "
                                              "fit.")] = None,
    output: Annotated[Path | None, typer.Option("-o", "--output", help="CSV of the mean "
                                                "curve, bands and fit.")] = None,
) -> None:
    """LSR curve of a simulation by the moving loading method, fitted by eq. (1)."""
    from railseat.lsr.extract import lsr_of_result

    if output is not None:
        check_output(output, (".csv",), "--output")
    if plot is not None:
        check_output(plot, _FIGURE_SUFFIXES, "--plot")
    curve = lsr_of_result(result, method, normalise, x_max)
    for w in curve.warnings:
        _warn(w)
    if output is not None:
        curve.save(output)
    if plot is not None:
        from railseat import plots

        plots.save(curve.plot(), plot)
    summary = curve.summary()
    if as_json:
        typer.echo(json.dumps(_jsonable(summary), indent=2))
        return
    t = Table(title=f"LSR by the moving loading method ({method}, {normalise}) — {result}")
    t.add_column("quantity")
    t.add_column("value", justify="right")
    for k, v in summary.items():
        t.add_row(k, "—" if v is None else (f"{v:.5g}" if isinstance(v, float) else str(v)))
    console.print(t)
    for p in (output, plot):
        if p is not None:
            console.print(f"wrote {p}")


@command(reproduce_app, "verification")
def reproduce_verification(
    outdir: Annotated[Path, typer.Option("-o", "--outdir", help="Output directory.")] =
    Path("out/verification"),
    speed: Annotated[str, typer.Option(help="train speed with its unit ('100 km/h'; a bare "
                                       "number is refused: m/s or km/h?)")] = "100 km/h",
    irregularity: Annotated[bool, typer.Option(help="with the default irregularity")] = False,
    as_json: Annotated[bool, typer.Option("--json", help="Print results as JSON.")] = False,
) -> None:
    """Liu et al. 2021 §2.3 (Fig. 4): moving vs static loading method, Bian et al. track."""
    from railseat.cases import liu2021

    v = _cli_speed(speed)
    check_output_dir(outdir)
    res = liu2021.verification(outdir, speed=v, irregularity=irregularity)
    if as_json:
        typer.echo(json.dumps(_jsonable(res.to_dict()), indent=2))
        return
    tab = res.table.copy()
    for c in ("static", "moving", "abs_diff", "rel_diff"):
        tab[c] = 100 * tab[c]
    tab = tab.set_index("load")
    console.print(_df_table(tab, "Fig. 4 — LSR [%] per fastening, moving vs static",
                            "{:.2f}"))
    for line in res.report().splitlines():
        console.print(line)
    for p in res.files:
        console.print(f"wrote {p}")


@command(app, "export")
def export_cmd(
    result: Annotated[Path, typer.Argument(help="a simulation result (railseat simulate) or "
                                           "a rail seat load history (railseat rsl), netCDF")],
    output: Annotated[Path | None, typer.Option("-o", "--output", help="histories as CSV "
                                                "(time_s and one column per channel)")] = None,
    quantity: Annotated[str | None, typer.Option(
        help="fastening_force (rail seat load, default for a simulation), wheel_rail_force, "
        "or rail_seat_load (an rsl history)")] = None,
    channel: Annotated[list[int] | None, typer.Option(
        "--fastening", "--wheel", help="fastening (or wheel) index to export, as the result "
        "numbers it along the model (e.g. 249…258: `railseat lsr` and the CSV column names "
        "show them); repeat for several (default: the measured fastenings, or all)")] = None,
    zone_index: Annotated[list[int] | None, typer.Option(
        "--zone-index", help="a fastening by its place in the measured zone, 0 the first; "
        "repeatable")] = None,
    at: Annotated[list[str] | None, typer.Option(
        "--at", help="a fastening by its position, bare SI [m] or with unit ('150.6 m'): "
        "the nearest, within half a spacing; repeatable")] = None,
    psd_out: Annotated[Path | None, typer.Option("--psd", help="PSD [N²/Hz] as .csv or "
                                                 ".nc, of the whole stored record (a "
                                                 "power density: a fastening's passage "
                                                 "in a longer record, from a run storing "
                                                 "more fastenings, has lower levels; "
                                                 "compare records of equal length)")] = None,
    bands_out: Annotated[Path | None, typer.Option("--bands", help="one-third-octave band "
                                                   "levels as .csv or .nc")] = None,
    segment: Annotated[str | None, typer.Option(help="Welch segment length: bare SI [s] or "
                                                "with unit; sets the PSD resolution")] = None,
    as_json: Annotated[bool, typer.Option("--json", help="Print a summary as JSON.")] = False,
) -> None:
    """Force histories and their spectra (PSD, one-third-octave bands) for a tunnel model."""
    from railseat.export import export_result
    from railseat.io import check_distinct_outputs
    from railseat.units import to_si

    if output is None and psd_out is None and bands_out is None:
        raise InputError("give at least one of -o HISTORIES.csv, --psd FILE, --bands FILE")
    for path, opt, kinds in ((output, "--output", (".csv",)),
                             (psd_out, "--psd", (".csv", ".nc")),
                             (bands_out, "--bands", (".csv", ".nc"))):
        if path is not None:
            check_output(path, kinds, opt)
    check_distinct_outputs({"--output": output, "--psd": psd_out, "--bands": bands_out},
                           {"RESULT": result})
    if segment is not None and psd_out is None and bands_out is None:
        raise InputError("--segment is the Welch segment of the spectra: give --psd or "
                         "--bands too (the histories do not use it)")
    seg = None if segment is None else to_si(segment, "time", name="--segment")
    res = export_result(result, quantity, channel, zone_index,
                        [to_si(v, "length", name="--at") for v in at] if at else None,
                        with_spectra=psd_out is not None or bands_out is not None,
                        segment_s=seg)
    _print_summary(res.summary(res.save(output, psd_out, bands_out)), as_json)


@command(app, "build-model")
def build_model_cmd(
    run_file: Annotated[Path | None, typer.Argument(help="Base run (TOML): the track, "
                                                    "vehicle, speed and irregularity of "
                                                    "the model; default: the paper's "
                                                    "reference case.")] = None,
    n_factors: Annotated[int, typer.Option("--factors", help="number of main factors of "
                                           "the design (2 or 3)")] = 2,
    ranges: Annotated[list[str] | None, typer.Option(
        "--range", help="design range of a factor, NAME=FROM..TO with units, e.g. "
        "'fastening_stiffness=20 MN/m..60 MN/m' (default: base value ± 25 %)")] = None,
    center_runs: Annotated[int, typer.Option(help="centre-point replicates m₀")] = 2,
    method: Annotated[str, typer.Option(help="LSR extraction of every run: bogie-half (the "
                                        "paper's), single (one wheel or load alone, e.g. "
                                        "moving loads) or deconvolve")] = "bogie-half",
    outdir: Annotated[Path, typer.Option("-o", "--outdir", help="study folder (resumable): "
                                         "sensitivity/, design/, report.md, build.json")
                      ] = Path("out/model"),
    workers: Workers = None, dask_local: DaskLocal = None, scheduler: Scheduler = None,
    as_json: Annotated[bool, typer.Option("--json", help="Print results as JSON.")] = False,
) -> None:
    """The paper's whole procedure for any track × vehicle → a prediction model and report.

    Sensitivity of A and B to speed, axle load and the track's own layer parameters, the
    main factors by a stated rule, the orthogonal design on them, the regressions, the
    prediction model JSON and a report with its errors.
    """
    from railseat.model_builder import (
        build_model,
        check_build_options,
        check_ranges,
        parse_ranges,
    )
    from railseat.simulation import load_run

    check_build_options(n_factors, center_runs, method)
    given = parse_ranges(ranges)
    base = load_run(run_file)
    check_ranges(base, given)  # before the folder is made
    check_output_dir(outdir)
    with _Progress("model build runs") as prog:
        b = build_model(base, outdir, n_factors=n_factors, ranges=given,
                        center_runs=center_runs, method=method, progress=prog,
                        **_executor_options(workers, dask_local, scheduler))
    for message in b.unused_range_messages():
        _warn(message)
    if as_json:
        typer.echo(json.dumps(_jsonable(b.to_dict(outdir)), indent=2))
        return
    console.print(f"LSR prediction model — {b.case}")
    console.print(_df_table(b.to_frame(), "sensitivity of A and B (eq. 3), ranked"))
    console.print(f"main factors ({b.rule}): " + ", ".join(
        f"{f.name} {f.lower:g}–{f.upper:g} {f.unit}" for f in b.factors))
    for s_ in b.design["surfaces"].values():
        console.print(s_.to_actual_units().equation())
    console.print(f"wrote {outdir / 'report.md'} (and report.html, self-contained) and "
                  f"{outdir / 'design' / 'prediction_model.json'}")


@command(app, "atlas")
def atlas_cmd(
    names: Annotated[list[str] | None, typer.Argument(
        help="atlas entries to build (default: all; see data/atlas/atlas.toml)")] = None,
    outdir: Annotated[Path, typer.Option("-o", "--outdir", help="folder (resumable): one "
                                         "build per entry, comparison.csv, atlas.md, the "
                                         "figure")] = Path("out/atlas"),
    workers: Workers = None, dask_local: DaskLocal = None, scheduler: Scheduler = None,
    as_json: Annotated[bool, typer.Option("--json", help="Print the comparison as JSON.")
                       ] = False,
) -> None:
    """Rebuild the LSR atlas (a prediction model per track × vehicle) and compare them.

    Each entry is built by the procedure of `railseat build-model`; the rebuild is compared
    with the models shipped in the package (loadable by name, e.g. `railseat predict
    b-type-floating-slab`; `railseat list models` names them).
    """
    from railseat.atlas import build_atlas

    check_output_dir(outdir)
    with _Progress("atlas runs") as prog:
        atlas = build_atlas(outdir, names or None, progress=prog,
                            **_executor_options(workers, dask_local, scheduler))
    if as_json:
        typer.echo(json.dumps(_jsonable(atlas.to_dict(outdir)), indent=2))
        return
    cols = ["vehicle", "track", "A", "B", "peak_lsr_simulated_percent",
            "fastenings_over_1_percent", "main_factors", "design_mean_r_squared"]
    console.print(_df_table(atlas.table[cols], "LSR atlas"))
    for n, d in atlas.difference_from_shipped().items():
        console.print(f"{n}: " + ("no shipped model" if d is None else
                                  f"largest relative difference from the shipped model "
                                  f"{d:.2g}"))
    console.print(f"wrote {outdir / 'atlas.md'}")


@command(app, "sweep")
def sweep_cmd(
    ranges: Annotated[list[str], typer.Option(
        "--factor", help="NAME=FROM..TO with units, e.g. 'fastening_stiffness=20 MN/m..60 "
        "MN/m'; repeat for a two-factor grid")],
    points: Annotated[int, typer.Option(help="points per range")] = 5,
    model: Annotated[str | None, typer.Option(
        "--model", help="sweep a prediction model (JSON or 'liu2021') instead of "
        "simulating")] = None,
    run_file: Annotated[Path | None, typer.Option(
        "--run-file", help="base run (TOML) of the simulations; default: the paper's "
        "reference case")] = None,
    settings: SetOpt = None,
    axle_load: Annotated[str, typer.Option("--axle-load", help="model route: static axle "
                                           "load (mass or force)")] = "14.8 t",
    dynamic_factor: Annotated[float, typer.Option(help="model route: wheel load "
                                                  "multiplier, 1…5")] = 1.0,
    extrapolate: ExtrapolateOpt = False,
    outdir: Annotated[Path, typer.Option("-o", "--outdir", help="folder for the table "
                                         "(sweep.csv, sweep.json), the figure and the "
                                         "runs")] = Path("out/sweep"),
    workers: Workers = None, dask_local: DaskLocal = None, scheduler: Scheduler = None,
    as_json: Annotated[bool, typer.Option("--json", help="Print the table as JSON.")] = False,
) -> None:
    """Peak LSR, A, B and maximum rail seat load against one or two factors."""
    from railseat.sweep import model_sweep, parse_range, simulation_sweep

    rs_ = [parse_range(r, points) for r in ranges]
    if outdir.exists() and not outdir.is_dir():
        check_output_dir(outdir)  # refused before any work
    if model is not None:
        if run_file is not None or settings or any(v is not None for v in (
                workers, dask_local, scheduler)):
            raise InputError("--model sweeps a prediction model: --run-file, --set, "
                             "--workers, --dask-local and --scheduler do not apply")
        m = _model_or_exit(model)
        res, _ = _domain_warnings(lambda: model_sweep(m, model, rs_, axle_load, dynamic_factor,
                                                      extrapolate=extrapolate))
    else:
        from railseat.simulation import load_run

        if axle_load != "14.8 t" or dynamic_factor != 1.0 or extrapolate:
            raise InputError("--axle-load, --dynamic-factor and --extrapolate belong to the "
                             "--model route; a simulated sweep takes the axle load from the "
                             "run file")
        base = load_run(run_file, settings or ())
        check_output_dir(outdir)
        with _Progress("sweep runs") as prog:
            res = simulation_sweep(base, rs_, outdir / "runs", progress=prog,
                                   **_executor_options(workers, dask_local, scheduler))
    check_output_dir(outdir)  # made once the inputs were accepted
    files = res.save(outdir)
    df = res.table
    if as_json:
        typer.echo(json.dumps(_jsonable({"table": json.loads(df.to_json(orient="records")),
                                         "files": [str(f) for f in files]}), indent=2))
    else:
        console.print(_df_table(df.set_index(df.columns[0]), f"sweep — {res.title}"))
        for f in files:
            console.print(f"wrote {f}")
    if res.failures:
        from railseat.study.runner import StudyRunsFailed

        raise StudyRunsFailed("sweep (the table marks the missing points)", res.failures)


@command(app, "design-load")
def design_load_cmd(
    track: TrackArg = "shijiazhuang-line1-monolithic",
    fastening_stiffness: StiffOpt = None, fastening_spacing: SpacingOpt = None,
    vehicle: Annotated[str, typer.Option(help="consist or vehicle set (`railseat list "
                                         "consists`; the whole consist "
                                         "passes every measured fastening)")] = "a-type-1car",
    speed: Annotated[str, typer.Option(help="train speed with its unit ('80 km/h'; a bare "
                                       "number is refused: m/s or km/h?)")] = "80 km/h",
    axle_load: Annotated[str | None, typer.Option(
        "--axle-load", help="static axle load: a mass ('16 t') or its weight ('157 kN'); "
        "default: the vehicle's own")] = None,
    track_condition: Annotated[str, typer.Option(
        help="very good | good | poor: the irregularity simulated (FRA class 6 / 5 / 4 + "
        "Sato) and Eisenmann's n (0.1 / 0.2 / 0.3)")] = "very good",
    fra_class: Annotated[int | None, typer.Option(
        "--fra-class", help="simulate this US FRA class 1–6 (+ Sato) instead of the track "
        "condition's; the condition then sets Eisenmann's n only", min=1, max=6)] = None,
    replicates: Annotated[int, typer.Option(help="independent irregularity samples (seeds "
                                            "SEED…SEED+N−1)", min=2, max=1000)] = 20,
    n_measured: Annotated[int, typer.Option(help="measured fastenings per sample", min=2,
                                            max=400)] = 20,
    seed: Annotated[int, typer.Option(help="first irregularity seed", min=0)] = 0,
    probability: Annotated[float, typer.Option(
        help="non-exceedance probability of the characteristic value (0.997: Eisenmann's "
        "t = 3)")] = 0.997,
    confidence: Annotated[float, typer.Option(help="level of the bootstrap confidence "
                                              "intervals")] = 0.95,
    model: Annotated[str, typer.Option(help="prediction model for the model route: 'auto' "
                                       "(the built-in model for this track type and "
                                       "vehicle), 'none', a built-in name or a JSON "
                                       "file")] = "auto",
    dynamic_factor: Annotated[float | None, typer.Option(
        help="a user-given dynamic wheel-load factor, 1…5, applied to the static and "
        "classical routes beside the others")] = None,
    traction: Annotated[str, typer.Option(help="Chinese factor 1 + α + β: electric | "
                                          "diesel")] = "electric",
    cant_deficiency: Annotated[str, typer.Option(
        help="Chinese factor: cant deficiency Δh, bare SI [m] or with unit ('75 mm'); 0 on "
        "tangent track")] = "0 m",
    critical_margin: Annotated[float, typer.Option(
        help="refuse when the speed exceeds this fraction of the track's critical "
        "speed")] = 0.7,
    allow_overspeed: AllowOverspeed = False,
    settings: Annotated[list[str] | None, typer.Option(
        "--set", help="change one key of the track, TABLE.KEY=VALUE with its unit "
        "(isolator.stiffness=\"10 MN/m\"; repeatable), validated like the track file")] = None,
    runs: Annotated[Path, typer.Option("--runs", help="study folder of the replicate runs "
                                       "(kept: a rerun resumes, a finished run is not "
                                       "computed again)")] = Path("design-load-runs"),
    workers: Workers = None, dask_local: DaskLocal = None, scheduler: Scheduler = None,
    output: Annotated[Path | None, typer.Option(
        "-o", "--output", help="the result as .json (everything) or .csv (the routes; the "
        "convergence table beside it as NAME.convergence.csv)")] = None,
    show_all: Annotated[bool, typer.Option(
        "--all", help="print every table: the convergence in N, every route with its "
        "assumptions, every comparator × every dynamic factor and the factors' statements "
        "(default: a summary)")] = False,
    as_json: Annotated[bool, typer.Option("--json", help="Print as JSON.")] = False,
) -> None:
    """The design rail seat load of a track: the characteristic value at a stated
    probability from replicate simulations (its confidence interval, the convergence in
    the number of samples and the rule that chose it), and every other route beside it.
    Refuses (exit 1) when a run lost contact, an LSR exceeds 100 % or the speed nears the
    track's critical speed."""
    from railseat.design_load import design_load, fra_irregularity, track_overrides
    from railseat.units import to_si

    if output is not None:
        check_output(output, (".csv", ".json"), "--output")
        o, r = output.resolve(), runs.resolve()
        if o == r or r in o.parents:
            raise InputError(f"--output {output} is inside --runs {runs} (the replicate "
                             "runs' study folder, which railseat owns): write it elsewhere")
    check_output_dir(runs, "--runs")
    speed = _cli_speed(speed)
    over = track_overrides(fastening_stiffness, fastening_spacing, settings)
    dh = to_si(cant_deficiency, "length", name="--cant-deficiency")
    with _Progress("design-load: replicate runs to compute") as progress:
        res = design_load(track, track_overrides=over, vehicle=vehicle,
                          speed=f"{speed!r} m/s",  # with its unit: not a bare number's slip
                          axle_load=axle_load, condition=track_condition,
                          irregularity=fra_irregularity(fra_class),
                          replicates=replicates, n_measured=n_measured, seed=seed,
                          probability=probability, confidence=confidence,
                          model=model, user_factor=dynamic_factor, traction=traction,
                          cant_deficiency=dh, critical_margin=critical_margin,
                          allow_overspeed=allow_overspeed, directory=runs, progress=progress,
                          **_executor_options(workers, dask_local, scheduler))
    if output is not None:
        res.save(output)
    typer.echo(f"design-load: {res.case['runs_computed']} run(s) computed, "
               f"{res.case['runs_reused']} read back from {runs}", err=True)
    for w in res.warnings:
        _warn(w)
    if as_json:
        typer.echo(json.dumps(_jsonable(res.to_dict()), indent=2))
        return
    for line in res.headline():
        console.print(line)
    if not show_all:
        _design_load_summary(res)
        return
    _design_load_tables(res, output)


def _design_load_tables(res, output) -> None:
    """design-load --all: the convergence, the simulation's routes, the comparators × the
    dynamic factors, the factors' statements."""
    t = Table(title=f"convergence in the number of samples: x_p at p = {res.probability:g} "
                    "by the rule, its interval, and every estimator")
    for col in ("samples", "peaks", "x_p [kN]", "fit", "CI [kN]", "change", "Gumbel [kN]",
                "GEV [kN]", "empirical [kN]"):
        t.add_column(col, justify="right")
    for r in res.convergence:
        t.add_row(str(r["n_samples"]), str(r["n_peaks"]), f"{r['value'] / 1e3:.2f}",
                  r["estimator"], f"{r['ci_low'] / 1e3:.2f}–{r['ci_high'] / 1e3:.2f}",
                  "" if r["change"] is None else f"{100 * r['change']:+.1f} %",
                  f"{r['gumbel'] / 1e3:.2f}", f"{r['gev'] / 1e3:.2f}",
                  "—" if r["empirical"] is None else f"{r['empirical'] / 1e3:.2f}")
    console.print(t)
    console.print("empirical: — where the peaks do not reach p (fewer than 1/(1 − p) − 1)")
    # the simulation's own routes, then each comparator once with a column a factor
    t = Table(title="the simulation's routes")
    for col in ("route", "LSR [%]", "RSL [kN]", "CI [kN]", "assumptions"):
        t.add_column(col, justify="left" if col in ("route", "assumptions") else "right")
    comparators = res.comparators()
    for r in res.simulation_rows():
        ci = "" if r["ci_low_N"] is None else \
            f"{r['ci_low_N'] / 1e3:.2f}–{r['ci_high_N'] / 1e3:.2f}"
        val = r["rail_seat_load_N"]
        t.add_row(r["route"], "" if r["lsr"] is None else f"{100 * r['lsr']:.1f}",
                  "" if val is None else f"{val / 1e3:.2f}", ci,
                  r["assumptions"] + ("" if r["factor"] is None
                                      else f" [factor {r['factor']:.3f}]"))
    console.print(t)
    fnames = list(dict.fromkeys(f for v in comparators.values() for f in v["rsl"]))
    t = Table(title="comparators: static LSR × dynamic factor → rail seat load [kN]")
    for col in ("route", "LSR [%]", *fnames):
        t.add_column(col, justify="left" if col == "route" else "right")
    for name, v in comparators.items():
        t.add_row(name, f"{100 * v['lsr']:.1f}",
                  *("" if v["rsl"].get(f) is None else f"{v['rsl'][f] / 1e3:.2f}"
                    for f in fnames))
    console.print(t)
    for name, v in comparators.items():
        console.print(f"{name}: {v['note']}")
    for f in res.factors:
        console.print(f"{f.name}: φ = {f.value:.3f} = {f.formula} — {f.source}; valid: "
                      f"{f.validity}; {f.status}")
    for k, why in res.not_implemented.items():
        console.print(f"not implemented: {k} — {why}")
    if output is not None:
        console.print(f"wrote {output}")


def _design_load_summary(res) -> None:
    """design-load's short answer: the simulation's figures, the prediction model's, and the
    static FE load × each dynamic factor, one row each (``--all`` prints every table)."""
    t = Table(title="summary (--all: every route with its assumptions, every classical "
                    "method × every factor, the convergence in N)")
    for col in ("route", "LSR [%]", "RSL [kN]", "CI [kN]"):
        t.add_column(col, justify="left" if col == "route" else "right")
    for r in res.summary_rows():
        name = r["route"]
        ci = "" if r["ci_low_N"] is None else \
            f"{r['ci_low_N'] / 1e3:.2f}–{r['ci_high_N'] / 1e3:.2f}"
        t.add_row(name, "" if r["lsr"] is None else f"{100 * r['lsr']:.1f}",
                  f"{r['rail_seat_load_N'] / 1e3:.2f}", ci)
    console.print(t)


@command(app, "dynamic-factors")
def dynamic_factors_cmd(
    track: TrackArg = "shijiazhuang-line1-monolithic",
    vehicle: Annotated[str, typer.Option(help="consist or vehicle set (`railseat list "
                                         "consists`, `railseat list vehicles`)")] =
    "a-type-1car",
    conditions: Annotated[str, typer.Option(help="track conditions, comma-separated (very "
                                            "good, good, poor)")] = "very good,good,poor",
    speeds: Annotated[str, typer.Option(help="speeds, comma-separated, each with its unit; "
                                        "a unit at the end applies to all "
                                        "('40,60,80,100 km/h')")] =
    "40,60,80,100 km/h",
    replicates: Annotated[int, typer.Option(help="independent irregularity samples per "
                                            "case", min=2, max=1000)] = 10,
    n_measured: Annotated[int, typer.Option(help="measured fastenings per sample", min=2,
                                            max=400)] = 20,
    seed: Annotated[int, typer.Option(help="first irregularity seed", min=0)] = 0,
    probability: Annotated[float, typer.Option(help="non-exceedance probability")] = 0.997,
    allow_overspeed: AllowOverspeed = False,
    outdir: Annotated[Path, typer.Option("-o", "--outdir", help="output folder: "
                                         "factors.csv, factors.json, factors.png, runs/")] =
    Path("out/dynamic-factors"),
    workers: Workers = None, dask_local: DaskLocal = None, scheduler: Scheduler = None,
    as_json: Annotated[bool, typer.Option("--json", help="Print as JSON.")] = False,
) -> None:
    """The dynamic factor the simulation implies at a stated probability, for each track
    condition × speed, beside Eisenmann, German/Schramm, AREMA/Talbot and the Chinese
    1 + α + β: a table (CSV, JSON) and a figure (factor against speed)."""
    import pandas as pd

    from railseat.design_load import implied_factor_table, save_implied_factors

    outdir = check_output_dir(outdir, "--outdir")
    conds = [c.strip() for c in conditions.split(",") if c.strip()]
    parts = [p.strip() for p in speeds.split(",") if p.strip()]
    unit = parts[-1].split(maxsplit=1)[1] if parts and " " in parts[-1] else None
    vs = [p if (" " in p or unit is None) else f"{p} {unit}" for p in parts]
    if not conds or not vs:
        raise InputError("give at least one --conditions and one --speeds value")
    vs = [f"{_cli_speed(v, '--speeds')!r} m/s" for v in vs]  # with the unit they were given
    with _Progress("dynamic-factors runs") as progress:
        rows = implied_factor_table(track, vehicle=vehicle, conditions=conds, speeds=vs,
                                    replicates=replicates, n_measured=n_measured, seed=seed,
                                    probability=probability, directory=outdir / "runs",
                                    allow_overspeed=allow_overspeed,
                                    progress=progress,
                                    **_executor_options(workers, dask_local, scheduler))
    files = save_implied_factors(rows, outdir, f"{track}, {vehicle}: dynamic factors at "
                                 f"p = {probability:g} ({replicates} samples a case)")
    refused = [r for r in rows if r["refused"]]
    for r in refused:
        _warn(f"{r['condition']} at {r['speed_km_per_h']:.0f} km/h: {r['refused']}")
    if as_json:
        typer.echo(json.dumps(_jsonable({"rows": rows, "files": [str(f) for f in files]}),
                              indent=2))
        return
    cols = ["condition", "speed_km_per_h", "implied_wheel_factor", "implied_eisenmann_n",
            "eisenmann_n", "implied_rail_seat_factor", "Eisenmann", "German (Schramm)",
            "AREMA (Talbot)", "Chinese quasi-static (1 + α + β)"]
    console.print(_df_table(pd.DataFrame(rows)[cols].set_index("condition"),
                            f"dynamic factors at p = {probability:g}: simulation-implied "
                            "beside the codes'"))
    for f in files:
        console.print(f"wrote {f}")


@command(app, "info")
def info_cmd(
    as_json: Annotated[bool, typer.Option("--json", help="Print as JSON.")] = False,
) -> None:
    """Versions of railseat and its key dependencies (paste them into a bug report)."""
    import contextlib
    import io as _io

    import railseat

    with contextlib.redirect_stdout(_io.StringIO()) as buf:
        versions = railseat.show_versions()
    if as_json:
        typer.echo(json.dumps(versions, indent=2))
    else:
        typer.echo(buf.getvalue().rstrip())


def command_paths() -> list[tuple[list[str], object]]:
    """(words, click command) of every leaf command of :data:`app`, sorted (typer carries
    its own click, so groups are told by their ``commands``, not by isinstance): what the
    docs' CLI reference and its check walk."""
    def walk(cmd, path):
        sub = getattr(cmd, "commands", None)
        if sub:
            for name in sorted(sub):
                yield from walk(sub[name], [*path, name])
        else:
            yield path, cmd

    return list(walk(typer.main.get_command(app), []))


_LIST_KINDS = ("tracks", "vehicles", "consists", "rails", "models")


@command(app, "list")
def list_cmd(
    kind: Annotated[str | None, typer.Argument(
        help="tracks | vehicles | consists | rails | models (default: all)")] = None,
    as_json: Annotated[bool, typer.Option("--json", help="Print as JSON.")] = False,
) -> None:
    """The built-in parameter sets and prediction models, each with its one-line description
    and source: the names a TRACK, --vehicle, --consist or MODEL argument takes."""
    from railseat.params import catalogue
    from railseat.prediction import builtin_catalogue

    if kind is not None and kind not in _LIST_KINDS:
        raise InputError(f"list {kind!r}: one of {', '.join(_LIST_KINDS)}")
    kinds = _LIST_KINDS if kind is None else (kind,)
    found = {k: builtin_catalogue() if k == "models" else catalogue(k) for k in kinds}
    if as_json:
        typer.echo(json.dumps(found, indent=2))
        return
    for k, rows in found.items():
        table = Table(title=f"built-in {k}", title_justify="left", show_lines=False)
        table.add_column("name", no_wrap=True)
        table.add_column("description")
        table.add_column("source", overflow="fold", max_width=60)
        for r in rows:
            src = r["source"]
            table.add_row(r["name"], r["description"],
                          src if len(src) <= 120 else src[:117] + "…")
        console.print(table)


def main() -> None:
    """The command line in this process: runs the command given in ``sys.argv`` and ends
    with :class:`SystemExit` carrying its exit status (for a caller that goes on after it;
    the ``railseat`` command itself is :func:`entry_point`)."""
    from railseat.threads import limit_blas_threads

    limit_blas_threads()  # small matrices only: threads spin, they do not help
    app()


def entry_point() -> None:  # the console script `railseat`
    """The ``railseat`` command: :func:`main`, then the process ends with the command's exit
    status, skipping the interpreter's teardown.

    A finished command has written its results (atomically: closed and synced, see
    :func:`railseat.io.atomic_write`) and printed what it prints. The teardown that would
    follow — every module's objects freed, numpy's, h5py's and pydantic's among them —
    changes nothing a user sees and took ≈ 0.1 s (≈ 12 %) of a one-car ``railseat simulate``
    here (benchmarks/bench_whole_process.py). So, as Python's own exit would, the exit
    handlers run (:mod:`atexit`: logging's flush, multiprocessing's children, temporary
    folders) and the standard streams are flushed; then :func:`os._exit` ends the process.
    While another non-daemon thread is alive the ordinary exit is taken (it waits for the
    thread); an exception other than SystemExit propagates as usual."""
    from railseat._shell import finish

    try:
        main()
        code = 0
    except SystemExit as e:
        code = e.code
    finish(code)


if __name__ == "__main__":  # pragma: no cover
    entry_point()
