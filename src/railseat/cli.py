"""The ``railseat`` command line (typer + rich). Every result-printing command has --json."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Annotated

import numpy as np
import typer
from rich.console import Console
from rich.table import Table

app = typer.Typer(
    help="railseat: load sharing ratio (LSR) and rail seat loads under moving trains. "
    "SI units throughout; an LSR is a fraction of one wheel's load.",
    no_args_is_help=True,
    pretty_exceptions_enable=False,
)
reproduce_app = typer.Typer(help="Reproduce published case studies.", no_args_is_help=True)
app.add_typer(reproduce_app, name="reproduce")

console = Console()
err_console = Console(stderr=True)


def _jsonable(obj):
    if isinstance(obj, dict):
        return {str(k): _jsonable(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [_jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return _jsonable(obj.tolist())
    if isinstance(obj, np.generic):
        return obj.item()
    if isinstance(obj, float) and not np.isfinite(obj):
        return None
    if isinstance(obj, Path):
        return str(obj)
    return obj


def _df_table(df, title: str, fmt: str = "{:.4g}") -> Table:
    t = Table(title=title)
    t.add_column(str(df.index.name or ""))
    for c in df.columns:
        t.add_column(str(c), justify="right")
    for idx, row in df.iterrows():
        t.add_row(str(idx), *[fmt.format(v) if isinstance(v, float | int) else str(v)
                              for v in row.to_numpy()])
    return t


@reproduce_app.command("liu2021")
def reproduce_liu2021(
    from_table: Annotated[bool, typer.Option(
        "--from-table", help="Rebuild eqs. (7)-(8) and the error analysis from Table 5 alone "
        "(no simulation).")] = False,
    outdir: Annotated[Path, typer.Option("-o", "--outdir", help="Output directory for "
                                         "figures and CSV tables.")] = Path("out/liu2021"),
    as_json: Annotated[bool, typer.Option("--json", help="Print results as JSON.")] = False,
) -> None:
    """Reproduce Liu et al. (2021), Shock and Vibration 5530474 (Shijiazhuang Metro Line 1)."""
    if not from_table:
        err_console.print(
            "[red]The simulated reproduction (moving loading method → Table 5) is not "
            "available in this version of railseat; run with --from-table to rebuild the "
            "prediction model from the paper's Table 5.[/red]"
        )
        raise typer.Exit(2)
    from railseat.cases import liu2021

    res = liu2021.reproduce_from_table(outdir)
    surfaces = res["surfaces"]
    if as_json:
        out = {
            "citation": liu2021.CITATION,
            "gamma": res["design"].gamma,
            "coding": json.loads(res["coding"].to_json(orient="index")),
            "regressions": {k: s.summary() for k, s in surfaces.items()},
            "actual_units": {
                k: {"equation": s.to_actual_units().equation(),
                    "terms": {"*".join(map(str, e)): c
                              for e, c in s.to_actual_units().terms.items()}}
                for k, s in surfaces.items()
            },
            "relative_errors": {
                k: res["errors"][k]["relative_error"].tolist() for k in surfaces
            },
            "files": [str(p) for p in res["files"]],
        }
        typer.echo(json.dumps(_jsonable(out), indent=2))
        return
    console.print(f"[bold]Liu et al. 2021[/bold] — {liu2021.CITATION}")
    d = res["design"]
    console.print(f"Orthogonal design: m = {d.m}, m_c = {d.n_runs - 2 * d.m - d.center_runs}, "
                  f"m_0 = {d.center_runs}, N = {d.n_runs}, star arm γ = {d.gamma:.4f} (eq. 5)")
    console.print(_df_table(res["coding"], "Table 4 — factor level coding (rebuilt)"))
    for name, s in surfaces.items():
        console.print(f"[bold]eq. 7{'a' if name == 'A' else 'b'}[/bold]  {s.equation()}"
                      f"  (adj. R² = {s.adj_r_squared:.3f})")
    pub7 = res["published"]["eq7"]
    for name in surfaces:
        console.print(f"   paper: {name}^ = " + ", ".join(
            f"{c}: {pub7.loc[name, c]:g}" for c in pub7.columns))
    for name, s in surfaces.items():
        console.print(f"[bold]eq. 8{'a' if name == 'A' else 'b'}[/bold]  "
                      f"{s.to_actual_units().equation(digits=4)}")
    err = res["errors"].xs("relative_error", axis=1, level=1) * 100
    err.columns = [f"δ{c} [%]" for c in err.columns]
    console.print(_df_table(err, "Relative error of the regression at each run (Fig. 11a)",
                            "{:+.2f}"))
    for name, s in surfaces.items():
        lof = s.lack_of_fit
        if lof:
            console.print(f"lack of fit of {name}: F = {lof['F']:.3g} "
                          f"(df {lof['df_lof']}, {lof['df_pe']}), p = {lof['p']:.3g}")
    for p in res["files"]:
        console.print(f"wrote {p}")


def _load_track_or_exit(track: str):
    from railseat.params import ParameterError, load_track

    try:
        return load_track(track)
    except ParameterError as exc:
        err_console.print(f"[red]{exc}[/red]")
        raise typer.Exit(2) from None


TrackArg = Annotated[str, typer.Argument(
    help="Track parameter set: a TOML file or a built-in name "
    "(shijiazhuang-line1-monolithic, bian2014-model-test).")]


@app.command("static")
def static_cmd(
    track: TrackArg = "shijiazhuang-line1-monolithic",
    position: Annotated[list[float] | None, typer.Option(
        "--position", help="Extra load position(s) relative to a fastening [m]; "
        "repeat for several.")] = None,
    rigid: Annotated[bool, typer.Option("--rigid", help="Fastenings on a rigid base.")] = False,
    as_json: Annotated[bool, typer.Option("--json", help="Print results as JSON.")] = False,
    plot: Annotated[Path | None, typer.Option("--plot", help="Write the static LSR curve "
                                              "and the shares to this PNG file.")] = None,
) -> None:
    """Static loading method: fastening shares under a static wheel load."""
    from railseat.lsr.static import static_curve, static_lsr

    tr = _load_track_or_exit(track)
    if rigid:
        tr = tr.rigid()
    a = tr.fastening.spacing
    positions = [0.0, a / 2] + list(position or [])
    try:
        res = static_lsr(tr, positions)
    except ValueError as exc:
        err_console.print(f"[red]{exc}[/red]")
        raise typer.Exit(2) from None
    labels = ["above a fastening", "mid-span"] + [f"D = {p:g} m" for p in positions[2:]]
    data = []
    for j, lab in enumerate(labels):
        data.append({
            "load_position": lab, "position_m": positions[j],
            "shares": res.shares(j, threshold=1e-4),
            "fastenings_over_1_percent": res.sharing_count(j, 0.01),
            "sum": float(res.total()[j]),
        })
    if plot is not None:
        from railseat import plots

        D, g = static_curve(tr)
        plots.save(plots.static_lsr_figure(D, g, res, labels), plot)
    if as_json:
        typer.echo(json.dumps(_jsonable({"track": tr.name, "base": tr.base,
                                         "spacing_m": a, "cases": data}), indent=2))
        return
    console.print(f"[bold]Static loading method[/bold] — track {tr.name} ({tr.base} base), "
                  f"k_f = {tr.fastening.stiffness / 1e6:g} MN/m, a = {a:g} m")
    for d in data:
        t = Table(title=f"load {d['load_position']}: {d['fastenings_over_1_percent']} "
                  f"fastenings carry > 1 % (Σ = {d['sum']:.4f})")
        t.add_column("fastening")
        t.add_column("LSR [%]", justify="right")
        for k, v in d["shares"].items():
            if abs(v) >= 0.001:
                t.add_row(f"{k:+d}", f"{100 * v:.2f}")
        console.print(t)
    if plot is not None:
        console.print(f"wrote {plot}")


@app.command("classical")
def classical_cmd(
    track: TrackArg = "shijiazhuang-line1-monolithic",
    as_json: Annotated[bool, typer.Option("--json", help="Print results as JSON.")] = False,
) -> None:
    """Classical rail-seat-load methods beside the static FE answer for the same track."""
    from railseat.lsr.classical import classical_table
    from railseat.lsr.static import static_lsr

    tr = _load_track_or_exit(track)
    a = tr.fastening.spacing
    rows = [{"method": r.method, "max_lsr": r.max_lsr, "note": r.note, "source": r.source}
            for r in classical_table(tr.rail.bending_stiffness, tr.fastening.stiffness, a)]
    fe_rows = []
    for base in ("rigid", "trackbed"):
        t = tr.rigid() if base == "rigid" else tr
        if base == "trackbed" and tr.trackbed is None:
            continue
        for model in ("euler", "timoshenko"):
            s = static_lsr(t, [0.0], rail_model=model)
            fe_rows.append({"method": f"static FE ({model} rail, {base} base)",
                            "max_lsr": float(s.ratio[0].max()), "note": "discrete supports",
                            "source": "railseat"})
    rows = fe_rows + rows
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


def _run_with_progress(cfg, label: str):
    from rich.progress import BarColumn, Progress, TextColumn, TimeRemainingColumn

    from railseat.simulation import simulate

    with Progress(TextColumn("[bold]{task.description}"), BarColumn(),
                  TextColumn("{task.percentage:>5.1f} %"), TimeRemainingColumn(),
                  console=err_console, transient=True) as bar:
        task = bar.add_task(label, total=1.0)
        return simulate(cfg, progress=lambda f: bar.update(task, completed=f))


@app.command("simulate")
def simulate_cmd(
    run_file: Annotated[Path | None, typer.Argument(help="Run file (TOML); every field "
                                                    "defaults to the paper's reference case "
                                                    "(one A-type car, 80 km/h).")] = None,
    output: Annotated[Path, typer.Option("-o", "--output", help="netCDF result file.")] =
    Path("run.nc"),
    as_json: Annotated[bool, typer.Option("--json", help="Print a summary as JSON.")] = False,
) -> None:
    """Vertical vehicle–track coupled simulation (moving loading method) → netCDF."""
    import time

    from railseat.params import ParameterError
    from railseat.simulation import load_run, write_netcdf
    from railseat.solver import SimulationDiverged

    try:
        cfg = load_run(run_file)
    except ParameterError as exc:
        err_console.print(f"[red]{exc}[/red]")
        raise typer.Exit(2) from None
    t0 = time.perf_counter()
    try:
        ds = _run_with_progress(cfg, "simulating")
    except KeyboardInterrupt:
        err_console.print("[yellow]interrupted: nothing written[/yellow]")
        raise typer.Exit(130) from None
    except (SimulationDiverged, ParameterError, ValueError) as exc:
        err_console.print(f"[red]{exc}[/red]")
        raise typer.Exit(1) from None
    wall = time.perf_counter() - t0
    write_netcdf(ds, output)
    F = ds.fastening_force.where(ds.in_zone, drop=True)
    summary = {
        "output": str(output), "vehicle": cfg.vehicle, "track": cfg.track,
        "speed_m_per_s": cfg.speed, "speed_km_per_h": cfg.speed * 3.6, "dt_s": cfg.dt,
        "simulated_time_s": float(ds.time[-1]), "wall_time_s": wall,
        "n_dof_track": int(ds.attrs["n_dof_track"]), "n_steps": int(ds.attrs["n_steps"]),
        "static_wheel_load_N": float(ds.static_wheel_load.max()),
        "peak_fastening_force_N": float(F.max()),
        "peak_wheel_rail_force_N": float(ds.wheel_rail_force.max()),
        "min_wheel_rail_force_N": float(ds.wheel_rail_force.min()),
    }
    if as_json:
        typer.echo(json.dumps(_jsonable(summary), indent=2))
        return
    t = Table(title=f"railseat simulate → {output}")
    t.add_column("quantity")
    t.add_column("value", justify="right")
    for k, v in summary.items():
        t.add_row(k, f"{v:.6g}" if isinstance(v, float) else str(v))
    console.print(t)


@app.command("bench")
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


@app.command("lsr")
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
    import xarray as xr

    from railseat.lsr.extract import extract_lsr

    if not result.exists():
        err_console.print(f"[red]no such result file: {result}[/red]")
        raise typer.Exit(2)
    with xr.open_dataset(result, engine="h5netcdf") as ds:
        try:
            curve = extract_lsr(ds.load(), method=method, normalise=normalise, x_max=x_max)
        except ValueError as exc:
            err_console.print(f"[red]{exc}[/red]")
            raise typer.Exit(2) from None
    if output is not None:
        curve.to_dataframe().to_csv(output, index=False)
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


@reproduce_app.command("verification")
def reproduce_verification(
    outdir: Annotated[Path, typer.Option("-o", "--outdir", help="Output directory.")] =
    Path("out/verification"),
    speed: Annotated[float, typer.Option(help="train speed [km/h]")] = 100.0,
    irregularity: Annotated[bool, typer.Option(help="with the default irregularity")] = False,
    as_json: Annotated[bool, typer.Option("--json", help="Print results as JSON.")] = False,
) -> None:
    """Liu et al. 2021 §2.3 (Fig. 4): moving vs static loading method, Bian et al. track."""
    from railseat.cases import liu2021

    res = liu2021.verification(outdir, speed_kmh=speed, irregularity=irregularity)
    if as_json:
        out = {k: res[k] for k in ("max_relative_difference", "max_absolute_difference",
                                   "sharing", "paper")}
        out["table"] = json.loads(res["table"].to_json(orient="records"))
        out["files"] = res["files"]
        out["fit"] = res["curve"].fit.as_dict() if res["curve"].fit else None
        typer.echo(json.dumps(_jsonable(out), indent=2))
        return
    tab = res["table"].copy()
    for c in ("static", "moving", "abs_diff"):
        tab[c] = 100 * tab[c]
    tab["rel_diff"] = 100 * tab["rel_diff"]
    tab = tab.set_index("load")
    tab.index.name = "load"
    console.print(_df_table(tab, "Fig. 4 — LSR [%] per fastening, moving vs static",
                            "{:.2f}"))
    console.print(f"max relative difference {100 * res['max_relative_difference']:.1f} % "
                  f"(paper ≈ 18 %), max absolute difference "
                  f"{100 * res['max_absolute_difference']:.2f} % of the wheel load "
                  "(paper ≈ 1.7 %)")
    for lab, d in res["sharing"].items():
        console.print(f"load {lab}: {d['moving']} fastenings > 1 % (moving), "
                      f"{d['static']} (static); paper: {res['paper']['sharing'][lab]}")
    for p in res["files"]:
        console.print(f"wrote {p}")


def main() -> None:  # console-script entry point
    app()


if __name__ == "__main__":  # pragma: no cover
    main()
