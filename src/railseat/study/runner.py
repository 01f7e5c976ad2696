"""Study runner: many simulation runs → a resumable results directory.

A study is a list of :class:`~railseat.simulation.RunConfig` (each with a label). Its
directory holds

- ``manifest.json`` — every run's label, hash, configuration, status (``done`` or
  ``failed`` with the error) and its LSR summary (A, B, R², peak LSR …);
- ``runs/<hash>.nc`` — each finished run's result (netCDF), written atomically;
- whatever the study writes next to them (CSV tables, PNG figures, ``report.md``).

A run's hash is the SHA-256 of its full configuration (canonical JSON), so a finished run is
never recomputed: an interrupted study (Ctrl-C, a killed process) resumes where it stopped.
Files are written to a temporary name and renamed, so nothing half-written is ever read
back. A failed run is recorded with its error and the others go on.

Executors: local processes (default; ``spawn`` start method, one worker per core) or
dask.distributed (an existing scheduler address, or a LocalCluster of N workers) — both
through the ``concurrent.futures`` interface.
"""

from __future__ import annotations

import hashlib
import json
import os
import time
import traceback
from collections.abc import Callable, Sequence
from concurrent.futures import FIRST_COMPLETED, Executor, wait
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path

from railseat.io import atomic_write_text

__all__ = ["RunSpec", "StudyResult", "run_hash", "run_study", "atomic_write_text",
           "executor"]


def run_hash(config) -> str:
    """SHA-256 (first 16 hex digits) of a run configuration's canonical JSON."""
    data = json.loads(config.model_dump_json())
    canon = json.dumps(data, sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(canon.encode()).hexdigest()[:16]


@dataclass(frozen=True)
class RunSpec:
    """One run of a study: a label (for tables) and its configuration."""

    label: str
    config: object  # RunConfig

    @property
    def hash(self) -> str:
        return run_hash(self.config)


@dataclass
class StudyResult:
    """Outcome of :func:`run_study`: per-label records from the manifest."""

    directory: Path
    records: dict[str, dict]  # label -> manifest record
    computed: int = 0
    reused: int = 0
    failed: list[str] = field(default_factory=list)

    def summary(self, label: str) -> dict:
        return self.records[label]["result"]


def _run_one(config_json: str, path: str, method: str) -> dict:
    """Worker task: simulate, write the result, extract and fit the LSR curve."""
    from railseat.lsr.extract import extract_lsr
    from railseat.simulation import RunConfig, simulate, write_netcdf

    t0 = time.perf_counter()
    cfg = RunConfig.model_validate_json(config_json)
    ds = simulate(cfg)
    curve = extract_lsr(ds, method=method)
    summary = curve.summary()
    summary["curve_x"] = curve.grid.tolist()
    summary["curve_mean"] = [None if v != v else float(v) for v in curve.mean]
    summary["wall_time_s"] = time.perf_counter() - t0
    summary["peak_fastening_force_N"] = float(ds.fastening_force.where(ds.in_zone).max())
    summary["static_wheel_load_N"] = float(ds.static_wheel_load.max())
    ds.attrs["lsr_summary"] = json.dumps({k: v for k, v in summary.items()
                                          if not k.startswith("curve_")})
    write_netcdf(ds, path)
    return summary


@contextmanager
def executor(kind: str = "local", workers: int | None = None, scheduler: str | None = None):
    """An Executor: local spawn process pool, or dask.distributed (address or local N)."""
    if kind == "local":
        import multiprocessing as mp
        from concurrent.futures import ProcessPoolExecutor

        n = workers or os.cpu_count() or 1
        ex = ProcessPoolExecutor(max_workers=n, mp_context=mp.get_context("spawn"))
        try:
            yield ex
        finally:
            ex.shutdown(wait=True, cancel_futures=True)
    elif kind == "dask":
        try:
            from distributed import Client, LocalCluster
        except ImportError:  # pragma: no cover - depends on the install
            raise RuntimeError("dask executor needs 'pip install railseat[dask]'") from None
        if scheduler:
            client = Client(scheduler)
            cluster = None
        else:
            cluster = LocalCluster(n_workers=workers or 1, threads_per_worker=1,
                                   processes=True, dashboard_address=None)
            client = Client(cluster)
        try:
            yield client.get_executor()
        finally:
            client.close()
            if cluster is not None:
                cluster.close()
    else:
        raise ValueError(f"executor kind must be 'local' or 'dask', got {kind!r}")


def _load_manifest(path: Path) -> dict:
    if path.exists():
        return json.loads(path.read_text(encoding="utf-8"))
    return {"runs": {}}


def run_study(specs: Sequence[RunSpec], directory: str | Path, *, method: str = "bogie-half",
              kind: str = "local", workers: int | None = None, scheduler: str | None = None,
              progress: Callable[[int, int, int], None] | None = None,
              executor_override: Executor | None = None) -> StudyResult:
    """Run every spec not already done; return the manifest records of all of them.

    Parameters
    ----------
    specs
        The runs (labels must be unique).
    directory
        Study directory (created).
    method
        LSR extraction method of :func:`railseat.lsr.extract.extract_lsr`.
    kind, workers, scheduler
        Executor: ``"local"`` (``workers`` processes, default one per core) or ``"dask"``
        (``scheduler`` address, or a LocalCluster of ``workers``).
    progress
        Called as progress(done, failed, total) after each finished run.
    """
    from railseat import __version__

    directory = Path(directory)
    (directory / "runs").mkdir(parents=True, exist_ok=True)
    labels = [s.label for s in specs]
    if len(set(labels)) != len(labels):
        raise ValueError("run_study: run labels must be unique")
    mpath = directory / "manifest.json"
    manifest = _load_manifest(mpath)
    manifest["railseat_version"] = __version__
    manifest["method"] = method
    runs = manifest["runs"]

    def save():
        atomic_write_text(mpath, json.dumps(manifest, indent=1))

    todo, reused = [], 0
    for s in specs:
        h = s.hash
        rec = runs.get(h)
        if rec and rec.get("status") == "done" and (directory / "runs" / f"{h}.nc").exists() \
                and rec.get("method") == method:
            reused += 1
            rec.setdefault("labels", [])
            if s.label not in rec["labels"]:
                rec["labels"].append(s.label)
            continue
        runs[h] = {"labels": [s.label], "config": json.loads(s.config.model_dump_json()),
                   "status": "pending", "method": method}
        todo.append(s)
    # identical configurations (same hash) are computed once
    unique: dict[str, RunSpec] = {}
    for s in todo:
        unique.setdefault(s.hash, s)
        if s.label not in runs[s.hash]["labels"]:
            runs[s.hash]["labels"].append(s.label)
    save()
    total, done, failed, failed_hashes = len(unique), 0, [], set()
    if progress:
        progress(0, 0, total)
    if unique:
        ctx = executor(kind, workers, scheduler) if executor_override is None else None
        ex = executor_override if ctx is None else ctx.__enter__()
        futures: dict = {}
        try:
            futures = {ex.submit(_run_one, s.config.model_dump_json(),
                                 str(directory / "runs" / f"{h}.nc"), method): h
                       for h, s in unique.items()}
            pending = set(futures)
            while pending:
                finished, pending = wait(pending, return_when=FIRST_COMPLETED)
                for fut in finished:
                    h = futures[fut]
                    try:
                        runs[h]["result"] = fut.result()
                        runs[h]["status"] = "done"
                    except Exception as exc:  # a failed run is recorded, the rest go on
                        runs[h]["status"] = "failed"
                        runs[h]["error"] = f"{type(exc).__name__}: {exc}"
                        runs[h]["traceback"] = "".join(
                            traceback.format_exception(type(exc), exc, exc.__traceback__))[-4000:]
                        failed.extend(runs[h]["labels"])
                        failed_hashes.add(h)
                    done += 1
                    save()
                    if progress:
                        progress(done, len(failed), total)
        except BaseException:
            for fut in futures:
                fut.cancel()
            raise
        finally:
            if ctx is not None:
                ctx.__exit__(None, None, None)
    records = {}
    for s in specs:
        records[s.label] = runs[s.hash]
    return StudyResult(directory, records, computed=done - len(failed_hashes), reused=reused,
                       failed=sorted(set(failed)))
