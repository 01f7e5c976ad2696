"""The study runner under faults: stale inputs, damaged files, two runners, a killed runner."""

import json
import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest
from typer.testing import CliRunner

from railseat.cli import app
from railseat.simulation import RunConfig
from railseat.study.runner import RunSpec, StudyLocked, run_hash, run_study, study_lock

TRACK = Path(__file__).parent.parent / "src/railseat/params/tracks/bian2014-model-test.toml"


def _tiny(**kw):
    return RunConfig(n_measured=1, margin=4.0, irregularity=(), dt=5e-4, **kw)


def _run(specs, directory):
    """run_study in this process (a thread): these tests are about keys, files and locks,
    not about worker processes, and a spawned pool costs seconds per call."""
    from concurrent.futures import ThreadPoolExecutor

    with ThreadPoolExecutor(1) as ex:
        return run_study(specs, directory, executor_override=ex)


def test_editing_a_referenced_track_file_recomputes(tmp_path):
    track = tmp_path / "mytrack.toml"
    track.write_text(TRACK.read_text(encoding="utf-8"), encoding="utf-8")
    specs = [RunSpec("a", _tiny(track=str(track)))]
    first = _run(specs, tmp_path / "study")
    assert first.computed == 1
    assert _run(specs, tmp_path / "study").reused == 1
    # the same run file, another fastening stiffness in the file it references
    text = track.read_text(encoding="utf-8").replace("28.5 MN/m", "35 MN/m")
    assert "35 MN/m" in text
    track.write_text(text, encoding="utf-8")
    specs = [RunSpec("a", _tiny(track=str(track)))]
    again = _run(specs, tmp_path / "study")
    assert again.computed == 1 and again.reused == 0
    peak = [first.summary("a")["peak_fastening_force_N"],
            again.summary("a")["peak_fastening_force_N"]]
    assert peak[1] > peak[0]  # a stiffer fastening carries more: the new file was used


def test_key_covers_csv_contents_and_version(tmp_path, monkeypatch):
    import numpy as np

    from railseat.irregularity import IrregularityComponent

    p = tmp_path / "prof.csv"
    x = np.arange(0, 200, 0.01)
    p.write_text("x,z\n" + "\n".join(f"{v:.2f},0" for v in x), encoding="utf-8")
    cfg = _tiny().replace(irregularity=(IrregularityComponent(spectrum="csv", file=str(p),
                                                              sign="dip"),))
    h0 = run_hash(cfg)
    p.write_text("x,z\n" + "\n".join(f"{v:.2f},1e-4" for v in x), encoding="utf-8")
    assert run_hash(cfg) != h0
    import railseat._version as rv

    h1 = run_hash(cfg)
    monkeypatch.setattr(rv, "__version__", "9.9.9")
    assert run_hash(cfg) != h1


def test_damaged_result_is_detected_and_recomputed(tmp_path):
    specs = [RunSpec("a", _tiny())]
    _run(specs, tmp_path)
    nc = next((tmp_path / "runs").glob("*.nc"))
    data = nc.read_bytes()
    nc.write_bytes(data[: len(data) // 2])  # truncated, as by a full disk
    res = _run(specs, tmp_path)
    assert res.recomputed == ["a"] and res.computed == 1
    assert "damaged" in res.messages[0]
    assert res.summary("a")["result_sha256"]


def test_damaged_manifest_is_set_aside(tmp_path):
    specs = [RunSpec("a", _tiny())]
    _run(specs, tmp_path)
    (tmp_path / "manifest.json").write_text("{ not json", encoding="utf-8")
    res = _run(specs, tmp_path)
    assert res.computed == 1
    assert list(tmp_path.glob("manifest.damaged.*.json"))
    assert "damaged" in res.messages[0]


def test_a_killed_writers_temporaries_are_removed_by_the_next_run(tmp_path):
    """A runner killed mid-write leaves atomic_write's temporary beside the (whole) file it
    was to replace; the next run of the study removes those of dead processes only."""
    d = tmp_path / "study"
    (d / "runs").mkdir(parents=True)
    dead = 2**22 + 12345  # above Linux's default pid_max: no such process
    assert not Path(f"/proc/{dead}").exists()
    stale = [d / f".manifest.{dead}.0123abcd.tmp.json",
             d / "runs" / f".{'f' * 16}.{dead}.89abcdef.tmp.nc"]
    live = d / f".manifest.{os.getpid()}.0123abcd.tmp.json"  # a writer still running
    other = d / ".notes.txt"
    for p in (*stale, live, other):
        p.write_text("x")
    _run([RunSpec("a", _tiny())], d)
    assert not any(p.exists() for p in stale)
    assert live.exists() and other.exists()


def test_second_runner_on_one_directory_is_refused(tmp_path):
    with study_lock(tmp_path), pytest.raises(StudyLocked, match=r"in use by another .*pid"):
        _run([RunSpec("a", _tiny())], tmp_path)
    # and once the first has finished, the directory is free again
    assert _run([RunSpec("a", _tiny())], tmp_path).computed == 1


def test_study_command_exits_nonzero_and_lists_failures(tmp_path):
    study = tmp_path / "study.toml"
    study.write_text(textwrap.dedent("""
        [base]
        n_measured = 1
        [[base.irregularity]]
        spectrum = "csv"
        file = "missing.csv"
        sign = "dip"
    """), encoding="utf-8")
    r = CliRunner().invoke(app, ["design", str(study), "-o", str(tmp_path / "out"),
                                 "--workers", "1"])
    assert r.exit_code == 1, r.output
    err = r.stderr
    assert "design study" in err and "run(s) failed" in err and "run1:" in err
    # the reason, with the path resolved against the study file's folder
    assert f"{tmp_path / 'missing.csv'}: no such file" in err
    assert "Traceback" not in err


def _children(pid: int) -> list[int]:
    out = []
    for d in Path("/proc").iterdir():
        if d.name.isdigit():
            try:
                ppid = int((d / "stat").read_text().rsplit(")", 1)[1].split()[1])
            except (OSError, IndexError, ValueError):
                continue
            if ppid == pid:
                out.append(int(d.name))
    return out


def _alive(pid: int) -> bool:
    try:
        state = (Path("/proc") / str(pid) / "stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return False
    return state != "Z"


#: The first line of a child Python that a test interrupts: a shell that ignores SIGINT
#: (``trap "" INT``, ``nohup``, some CI runners) hands that to its children, and a Python
#: started with SIGINT ignored installs no KeyboardInterrupt handler: the test's Ctrl-C
#: would then do nothing and a test could pass without testing it.
CATCH_CTRL_C = "import signal; signal.signal(signal.SIGINT, signal.default_int_handler)"


def _catches_sigint(pid: int) -> bool:
    """Whether process ``pid`` has a handler for SIGINT and does not ignore it (its
    SigCgt/SigIgn masks in /proc/PID/status)."""
    masks = {}
    for line in (Path("/proc") / str(pid) / "status").read_text().splitlines():
        key, _, value = line.partition(":")
        if key in ("SigIgn", "SigCgt"):
            masks[key] = int(value, 16)
    bit = 1 << (signal.SIGINT - 1)
    return bool(masks["SigCgt"] & bit) and not masks["SigIgn"] & bit


@pytest.mark.slow
@pytest.mark.parametrize("sig", [signal.SIGKILL, signal.SIGINT])
def test_killed_runner_leaves_no_worker_behind(tmp_path, sig):
    # SIGKILL: the workers notice the runner is gone; SIGINT (Ctrl-C) to the runner alone:
    # it terminates its workers before it exits
    script = tmp_path / "run.py"
    script.write_text(CATCH_CTRL_C + textwrap.dedent(f"""
        from railseat.simulation import RunConfig
        from railseat.study.runner import RunSpec, run_study
        if __name__ == "__main__":
            specs = [RunSpec(f"r{{i}}", RunConfig(n_measured=200, seed=i)) for i in range(4)]
            run_study(specs, {str(tmp_path / "study")!r}, workers=2)
    """), encoding="utf-8")
    proc = subprocess.Popen([sys.executable, str(script)])
    try:
        workers = []
        for _ in range(300):
            workers = _children(proc.pid)
            if len(workers) >= 2:
                break
            time.sleep(0.1)
        assert workers, "the runner did not start its workers"
        time.sleep(1.0)
        assert _catches_sigint(proc.pid), "the runner would not see the Ctrl-C"
        assert proc.poll() is None, "the runner ended before it could be stopped"
        os.kill(proc.pid, sig)
        proc.wait(timeout=30)
        # it was stopped by the signal, not at the end of its study (an ignored Ctrl-C
        # would let it finish: the workers would then end without testing anything)
        assert proc.returncode == -sig, proc.returncode
        deadline = time.time() + 15
        while time.time() < deadline and any(_alive(w) for w in workers):
            time.sleep(0.2)
        assert not any(_alive(w) for w in workers), "workers outlived the killed runner"
    finally:
        if proc.poll() is None:
            proc.kill()
    manifest = json.loads((tmp_path / "study" / "manifest.json").read_text())
    assert all(r["status"] in ("pending", "done") for r in manifest["runs"].values())


def _done_runs(manifest: Path) -> dict[str, str]:
    """hash → result checksum of the runs a study's manifest records as done."""
    try:
        runs = json.loads(manifest.read_text())["runs"]
    except (OSError, ValueError, KeyError):  # not written yet
        return {}
    return {h: r["result"]["result_sha256"] for h, r in runs.items() if r["status"] == "done"}


@pytest.mark.slow
def test_reproduce_interrupted_by_ctrl_c_resumes(tmp_path):
    """Ctrl-C (SIGINT, to the command alone) to `railseat reproduce liu2021 --quick` once a
    few study runs are done: exit 130 with the resume message, no worker left behind, no
    half-written file; the same command again finishes and computes only the runs that were
    not done (the finished ones are read, their files untouched). The half-written file
    a missing join of the studies' threads leaves is a race (seen in one of two runs
    without it): this test catches it often, not always."""
    out = tmp_path / "out"
    cmd = [sys.executable, "-c", f"{CATCH_CTRL_C}; from railseat.cli import main; main()",
           "reproduce",
           "liu2021", "--quick", "-o", str(out), "--workers", "2"]
    manifest = out / "design" / "manifest.json"
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        for _ in range(1200):
            if len(_done_runs(manifest)) >= 2 or proc.poll() is not None:
                break
            time.sleep(0.05)
        assert proc.poll() is None, "reproduce ended before it could be interrupted"
        workers = _children(proc.pid)
        assert _catches_sigint(proc.pid), "the command would not see the Ctrl-C"
        os.kill(proc.pid, signal.SIGINT)
        _, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 130, err
    assert "run the same command again to resume" in err and "Traceback" not in err
    deadline = time.time() + 15
    while time.time() < deadline and any(_alive(w) for w in workers):
        time.sleep(0.2)
    assert not any(_alive(w) for w in workers), "workers outlived the interrupted command"
    assert not [p for p in out.rglob("*") if ".tmp" in p.name], "a half-written file is left"
    kept = _done_runs(manifest)
    assert 2 <= len(kept) < 10  # interrupted with design runs still to do
    stamps = {h: (out / "design" / "runs" / f"{h}.nc").stat().st_mtime_ns for h in kept}
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    after = _done_runs(manifest)
    assert len(after) == 10 and all(after[h] == kept[h] for h in kept)
    assert all((out / "design" / "runs" / f"{h}.nc").stat().st_mtime_ns == t
               for h, t in stamps.items())  # read, not computed again
    assert (out / "report.md").stat().st_size > 0


_PROBE = """
import atexit, os, sys, types
class Teardown:
    def __del__(self, os=os, path={teardown!r}):  # runs in the interpreter's teardown only
        os.close(os.open(path, os.O_CREAT | os.O_WRONLY))
probe = types.ModuleType("_teardown_probe")
probe.keep = Teardown()
sys.modules["_teardown_probe"] = probe
atexit.register(lambda: open({handler!r}, "w").close())
"""


def test_pool_workers_end_without_the_teardown(tmp_path):
    """A local pool's workers end without the interpreter's teardown (the pool's shutdown
    waits for it) and with status 0; the exit handlers their runs registered still run. The
    probe is seen to work on a plain spawn pool, whose worker tears down as usual."""
    import multiprocessing as mp
    from concurrent.futures import ProcessPoolExecutor

    from railseat.study.runner import executor

    def probe(ex, name):
        files = {k: tmp_path / f"{name}-{k}" for k in ("teardown", "handler")}
        ex.submit(exec, _PROBE.format(**{k: str(v) for k, v in files.items()})).result()
        procs = list(ex._processes.values())
        ex.shutdown(wait=True)
        return {k: v.exists() for k, v in files.items()}, [p.exitcode for p in procs]

    with executor("local", 1) as ex:
        seen, codes = probe(ex, "railseat")
    assert seen == {"teardown": False, "handler": True} and codes == [0]
    plain = ProcessPoolExecutor(max_workers=1, mp_context=mp.get_context("spawn"))
    seen, codes = probe(plain, "plain")
    assert seen == {"teardown": True, "handler": True} and codes == [0]


def _sigint_disposition() -> bool:
    return signal.getsignal(signal.SIGINT) == signal.SIG_IGN


def test_workers_ignore_ctrl_c_and_the_runner_stops_them():
    """A terminal's Ctrl-C signals the whole process group: a worker that died of it broke
    the pool before the runner saw its KeyboardInterrupt ("unexpected BrokenProcessPool");
    workers ignore SIGINT, and the runner terminates them itself.

    The pools are started while this process catches SIGINT (a spawned worker inherits an
    ignored SIGINT, so under a shell that ignores it every worker would ignore it whatever
    railseat does); a plain spawn pool started so does not ignore it: the check can fail."""
    import multiprocessing as mp
    from concurrent.futures import ProcessPoolExecutor

    from railseat.study.runner import executor

    old = signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        plain = ProcessPoolExecutor(max_workers=1, mp_context=mp.get_context("spawn"))
        with plain:
            assert plain.submit(_sigint_disposition).result(timeout=120) is False
        with executor("local", 1) as ex:
            assert ex.submit(_sigint_disposition).result(timeout=120) is True
    finally:
        signal.signal(signal.SIGINT, old)


def test_own_temporaries_are_removed_once_the_writers_stopped(tmp_path):
    from railseat.io import _temporary_name, remove_stale_temporaries

    tmp = _temporary_name(tmp_path / "manifest.json")
    tmp.write_text("{")
    assert remove_stale_temporaries(tmp_path) == []  # this process is alive: left alone
    assert remove_stale_temporaries(tmp_path, own=True) == [tmp]
    assert not tmp.exists()


def test_background_studies_are_waited_for_even_when_their_thread_looks_stopped(monkeypatch):
    # Thread.join cut short by Ctrl-C marks a running thread stopped on Python ≤ 3.12
    # (CPython gh-90882): join() and is_alive() then no longer wait for it, and `railseat
    # build-model` ended while its design study was writing its manifest (a temporary file
    # left in 2 of 4 interrupts). The studies' own end events must still be waited for.
    import threading
    import time

    from railseat.study import runner as R

    release = threading.Event()

    def blocking_study(*args, **kwargs):
        release.wait(30)
        return "recorded"

    monkeypatch.setattr(R, "run_study", blocking_study)
    studies = R.BackgroundStudies([((), "unused")], executor=None)
    thread = studies._threads[0]
    lock = getattr(thread, "_tstate_lock", None)
    if lock is not None and hasattr(thread, "_stop"):
        # what an interrupted join does on Python ≤ 3.12 (threading._wait_for_tstate_lock)
        lock.release()
        thread._stop()
        assert not thread.is_alive()  # the thread runs on, but looks stopped
    t0 = time.monotonic()
    studies.join(0.5)
    assert time.monotonic() - t0 >= 0.45  # it waited: the study had not ended
    assert not studies.finished
    t0 = time.monotonic()
    R.wait_for_background_studies(0.3)  # the command's exit waits for it too
    assert time.monotonic() - t0 >= 0.25
    release.set()
    assert studies.wait(0) == "recorded" and studies.finished
