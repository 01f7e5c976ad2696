"""Study runner (resume, failures, executors), studies, prediction model, RSL histories."""

import json
import warnings
from pathlib import Path

import numpy as np
import pytest

from railseat.cases import liu2021
from railseat.irregularity import IrregularityComponent
from railseat.lsr.fit import lsr_function
from railseat.prediction import ModelDomainError, PredictionModel, builtin_model
from railseat.rsl import rsl_history
from railseat.simulation import RunConfig
from railseat.studies import design_specs, sensitivity_specs
from railseat.study import parameters as P
from railseat.study.regression import DomainWarning
from railseat.study.runner import RunSpec, run_hash, run_study

TINY = RunConfig(n_measured=1, margin=4.0, irregularity=(), dt=5e-4)


def _specs():
    return [RunSpec(f"v{v}", TINY.model_copy(update={"speed": v})) for v in (15.0, 20.0, 25.0)]


def test_hash_is_the_full_configuration():
    assert run_hash(TINY) == run_hash(RunConfig.model_validate_json(TINY.model_dump_json()))
    assert run_hash(TINY) != run_hash(TINY.model_copy(update={"seed": 1}))


def test_resume_after_interruption_recomputes_nothing_finished(tmp_path):
    calls = []

    def stop_after_first(done, failed, total):
        calls.append(done)
        if done == 1:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        run_study(_specs(), tmp_path, workers=1, progress=stop_after_first)
    manifest = json.loads((tmp_path / "manifest.json").read_text())
    finished = [h for h, r in manifest["runs"].items() if r["status"] == "done"]
    assert len(finished) == 1
    mtime = (tmp_path / "runs" / f"{finished[0]}.nc").stat().st_mtime_ns
    res = run_study(_specs(), tmp_path, workers=2)
    assert res.reused == 1 and res.computed == 2 and not res.failed
    assert (tmp_path / "runs" / f"{finished[0]}.nc").stat().st_mtime_ns == mtime
    again = run_study(_specs(), tmp_path, workers=2)
    assert again.reused == 3 and again.computed == 0
    assert not list(tmp_path.rglob("*.tmp"))


def test_background_studies_queue_every_run_and_leave_them_to_be_read(tmp_path):
    """BackgroundStudies: the runs of two studies computed by one pool from background
    threads while the caller works; the progress counts them together; a run_study of the
    same specs afterwards computes none of them; a thread's exception (a study directory
    in use by another process) is raised by wait()."""
    from railseat.study.runner import BackgroundStudies, StudyLocked, executor, study_lock

    seen = []
    a, b = _specs()[:2], _specs()[2:]
    with executor("local", 2) as ex:
        bg = BackgroundStudies([(a, tmp_path / "a"), (b, tmp_path / "b")], ex,
                               progress=lambda d, f, t: seen.append((d, f, t)))
        first = bg.wait(0)
        both = bg.wait()
    assert first.computed == 2 and both[0] is first and both[1].computed == 1
    # the studies' runs enter the queue in the order given, even when the first takes
    # longer to get ready (more runs to hash and record)
    from concurrent.futures import Executor

    from railseat.study import runner as runner_module

    class Recording(Executor):
        def __init__(self, inner):
            self.inner, self.queued = inner, []

        def submit(self, fn, *args, **kwargs):
            if fn is runner_module._run_one:
                self.queued.append(Path(args[1]).parent.parent.name)
            return self.inner.submit(fn, *args, **kwargs)

    many = [RunSpec(f"m{k}", TINY.model_copy(update={"speed": 10.0 + k})) for k in range(6)]
    with executor("local", 2) as ex:
        rec = Recording(ex)
        BackgroundStudies([(many, tmp_path / "c"), (_specs()[:1], tmp_path / "d")],
                          rec).wait()
    assert rec.queued == ["c"] * 6 + ["d"], rec.queued
    assert seen[-1] == (3, 0, 3) and max(t for _, _, t in seen) == 3
    again = run_study(a, tmp_path / "a", workers=1)
    assert again.computed == 0 and again.reused == 2
    # a run that failed in the background is reported by the study that reads them, not
    # computed a second time; an ordinary rerun computes it again
    bad = TINY.model_copy(update={"irregularity": (
        IrregularityComponent(spectrum="csv", file=str(tmp_path / "missing.csv"),
                              sign="dip"),)})
    with_bad = _specs()[:1] + [RunSpec("bad", bad)]
    with executor("local", 2) as ex:
        first = BackgroundStudies([(with_bad, tmp_path / "e")], ex).wait(0)
        read = run_study(with_bad, tmp_path / "e", executor_override=ex, retry_failed=False)
    assert first.failed == ["bad"] and (read.computed, read.reused) == (0, 1)
    assert read.failed == []  # nothing ran (and failed) in this call
    assert set(read.failures()) == {"bad"} and "missing.csv" in read.failures()["bad"]
    again = run_study(with_bad, tmp_path / "e", workers=1)
    assert again.computed == 0 and again.failed == ["bad"]  # computed again, failed again
    with study_lock(tmp_path / "b"), executor("local", 1) as ex:
        bg = BackgroundStudies([(b, tmp_path / "b")], ex)
        with pytest.raises(StudyLocked, match="in use by another railseat process"):
            bg.wait(0)


def test_failing_run_is_recorded_and_study_completes(tmp_path):
    bad = TINY.model_copy(update={"irregularity": (
        IrregularityComponent(spectrum="csv", file=str(tmp_path / "missing.csv"),
                              sign="dip"),)})
    specs = _specs()[:2] + [RunSpec("bad", bad)]
    res = run_study(specs, tmp_path, workers=2)
    assert res.failed == ["bad"]
    assert res.records["bad"]["status"] == "failed"
    assert "missing.csv" in res.records["bad"]["error"]
    assert all(res.records[s.label]["status"] == "done" for s in specs[:2])


@pytest.mark.slow
def test_dask_and_local_executors_agree(tmp_path):
    pytest.importorskip("distributed")
    specs = _specs()[:2]
    local = run_study(specs, tmp_path / "local", workers=2)
    dask = run_study(specs, tmp_path / "dask", kind="dask", workers=2)
    for s in specs:
        a, b = local.summary(s.label), dask.summary(s.label)
        assert a["fit_A"] == b["fit_A"] and a["fit_B"] == b["fit_B"]
        assert a["peak_fastening_force_N"] == b["peak_fastening_force_N"]


def test_sensitivity_specs_are_table3():
    specs = sensitivity_specs(RunConfig())
    t3 = liu2021.table3()
    assert len(specs) == len(t3) == 8
    # our conditions in the paper's units against the printed Table 3 (2 decimals)
    cols = {"speed": ("speed_kmh", 3.6), "axle_load": ("axle_load_t", 1e-3),
            "fastening_stiffness": ("fastening_stiffness_MN_per_m", 1e-6),
            "fastening_damping": ("fastening_damping_kNs_per_m", 1e-3),
            "fastening_spacing": ("fastening_spacing_m", 1.0),
            "trackbed_modulus": ("trackbed_modulus_MPa", 1e-6),
            "subsoil_stiffness": ("subsoil_stiffness_MN_per_m", 1e-6)}
    for i, s in enumerate(specs, start=1):
        for name, (col, k) in cols.items():
            assert P.value(s.config, name) * k == pytest.approx(t3.loc[i, col], abs=0.006), \
                (i, name)


def test_design_specs_follow_table4():
    d, specs = design_specs(RunConfig())
    kf = [P.value(s.config, "fastening_stiffness") / 1e6 for s in specs]
    a = [P.value(s.config, "fastening_spacing") for s in specs]
    assert min(kf) == pytest.approx(20) and max(kf) == pytest.approx(50)
    assert min(a) == pytest.approx(0.50) and max(a) == pytest.approx(0.65)
    assert np.allclose(d.actual[:, 0], kf) and np.allclose(d.actual[:, 1], a)
    centre = [s for s, k in zip(specs, d.kind, strict=True) if k == "centre"]
    assert len({s.config.seed for s in centre}) == 2  # genuine replicates


def test_parameter_errors():
    with pytest.raises(ValueError, match="unknown study parameter"):
        P.value(RunConfig(), "rail_mass")
    with pytest.raises(ValueError, match="not a unit of"):
        P.to_si_value("fastening_stiffness", 40, "MPa")


def test_prediction_model_roundtrip_and_regression(tmp_path):
    m = builtin_model("liu2021")
    path = m.save(tmp_path / "model.json")
    back = PredictionModel.load(path)
    assert back.to_dict() == m.to_dict()
    # reproduces the regression it was built from (Table 5 → our eq. 7)
    res = liu2021.reproduce_from_table(None)
    rng = np.random.default_rng(1)
    kf, a = rng.uniform(20e6, 50e6, 50), rng.uniform(0.5, 0.65, 50)  # SI
    for name in ("A", "B"):
        assert np.allclose(back.coefficient(name, fastening_stiffness=kf, fastening_spacing=a),
                           res["surfaces"][name].predict(fastening_stiffness=kf,
                                                         fastening_spacing=a), atol=1e-12)
    # the shipped file is what the code rebuilds from Table 5 (no drift): the same text
    # and structure, the same numbers to rounding (the least squares' last bits follow
    # the LAPACK build: ≤ 3e-14 between numpy releases)
    _assert_same_to_rounding(liu2021.table5_prediction_model().to_dict(), m.to_dict())


def _assert_same_to_rounding(got, expected, path="model"):
    if isinstance(expected, dict):
        assert isinstance(got, dict) and set(got) == set(expected), path
        for k in expected:
            _assert_same_to_rounding(got[k], expected[k], f"{path}.{k}")
    elif isinstance(expected, (list, tuple)):
        assert isinstance(got, (list, tuple)) and len(got) == len(expected), path
        for i, (g, e) in enumerate(zip(got, expected, strict=True)):
            _assert_same_to_rounding(g, e, f"{path}[{i}]")
    elif isinstance(expected, float):
        assert got == pytest.approx(expected, rel=1e-12, abs=1e-15), path
    else:
        assert got == expected, path


def test_prediction_outputs_and_domain_warning():
    m = builtin_model()
    p = m.predict(fastening_stiffness=40.73e6, fastening_spacing=0.6, axle_load=14800,
                  dynamic_factor=1.5)
    assert float(p.peak_lsr) == pytest.approx(np.exp(float(p.A)) / 100)
    assert float(p.max_rail_seat_load) == pytest.approx(
        float(p.peak_lsr) * 14800 * 9.81 / 2 * 1.5)
    assert p.lsr(1.0) == pytest.approx(lsr_function(1.0, float(p.A), float(p.B)))
    with pytest.raises(ModelDomainError, match="fastening_stiffness = 60 MN/m"):
        m.predict(fastening_stiffness=60e6, fastening_spacing=0.6)  # refused unless asked
    with pytest.warns(DomainWarning, match="fastening_stiffness"):
        m.predict(fastening_stiffness=60e6, fastening_spacing=0.6, extrapolate=True)
    with pytest.raises(ModelDomainError, match="not a load sharing"), \
            pytest.warns(DomainWarning):
        m.predict(fastening_stiffness=400e6, fastening_spacing=0.6, extrapolate=True)
    with pytest.raises(ValueError, match="dynamic_factor"):
        m.predict(fastening_stiffness=40e6, fastening_spacing=0.6, dynamic_factor=0.5)
    with pytest.raises(ValueError, match="format"):
        PredictionModel.from_dict({"factors": []})


def test_rsl_history_single_wheel_and_superposition():
    A, B, a, P0 = 3.6, 0.4, 0.6, 70e3
    ds = rsl_history(A, B, a, [0.0], 20.0, [P0], n_fastenings=2, dt=1e-4)
    R = ds.rail_seat_load.values
    assert R[:, 0].max() == pytest.approx(P0 * np.exp(A) / 100, rel=1e-5)
    # fastening 1 sees the same history a/v later
    lag = int(round(a / 20.0 / 1e-4))
    assert np.allclose(R[lag:, 1], R[:-lag, 0], atol=1e-6 * P0)
    two = rsl_history(A, B, a, [0.0, -2.5], 20.0, [P0, P0], dt=1e-4)
    one = rsl_history(A, B, a, [0.0], 20.0, [P0], dt=1e-4)
    assert two.rail_seat_load.values.max() == pytest.approx(
        one.rail_seat_load.values.max() * (1 + np.exp(-B * (2.5 / a) ** 2)), rel=1e-3)
    with pytest.raises(ValueError, match="wheel loads"):
        rsl_history(A, B, a, [0.0, -2.5], 20.0, [P0])


@pytest.mark.slow
def test_reproduce_quick(tmp_path, pools):
    from railseat.cases.liu2021_report import write_report

    res = liu2021.reproduce(tmp_path, quick=True, workers=2)
    assert len(pools) == 1  # one pool (started once) served both studies
    # every run was computed once, queued before the verification; the studies read them
    for name, n in (("sensitivity", 8), ("design", 10)):
        study = res[name]["study"]
        assert (study.computed, study.reused) == (0, n), name
    assert not (tmp_path / "report.md").exists()  # computation writes no report text
    text = write_report(res).read_text()
    assert "Table 5" in text and "eq" in text
    # every figure the report shows exists
    import re

    for link in re.findall(r"!\[[^\]]*\]\(([^)]+)\)", text):
        assert (tmp_path / link).stat().st_size > 0, link
    rank = res["sensitivity"]["sensitivity"].ranking()
    # paper §4.2: fastening spacing and stiffness are the main parameters
    assert set(rank[:2]) == {"fastening_spacing", "fastening_stiffness"}
    A = res["design"]["table"]["A"].to_numpy()
    assert np.all((3.0 < A) & (A < 4.0))
    model = PredictionModel.load(tmp_path / "design" / "prediction_model.json")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        p = model.predict(fastening_stiffness="35 MN/m", fastening_spacing=0.575)
    assert float(p.A) == pytest.approx(res["design"]["table"]["A"].iloc[-2:].mean(), abs=0.02)


def test_vehicle_parameters_are_study_parameters():
    """A vehicle parameter (any car's suspension or unsprung mass) can be studied and swept:
    it goes into vehicle_overrides, changes the run key and the simulated wheel loads, and
    is refused for moving loads."""
    from railseat.errors import InputError
    from railseat.params import ParameterError
    from railseat.simulation import simulate

    base = TINY
    soft = P.apply(base, "primary_stiffness", 0.3e6)
    assert soft.vehicle_overrides == {"primary_stiffness": 0.3e6}
    assert P.value(soft, "primary_stiffness") == 0.3e6
    assert run_hash(soft) != run_hash(base)
    # the unsprung mass changes the axle load: the axle load is total mass / 4, and each of
    # the 4 wheelsets gains 1 t
    heavy = P.apply(base, "wheelset_mass", 2780.0)  # +1 t per wheelset: +1 t per axle
    assert P.value(heavy, "axle_load") == pytest.approx(P.value(base, "axle_load") + 1000.0)
    rough = base.replace(irregularity=RunConfig().irregularity, n_measured=2)
    f0 = float(simulate(rough).wheel_rail_force.max())
    f1 = float(simulate(P.apply(rough, "primary_stiffness", 3e6)).wheel_rail_force.max())
    assert f1 != pytest.approx(f0, rel=1e-4)
    with pytest.raises((ValueError, ParameterError), match="moving-loads"):
        P.value(RunConfig(vehicle="moving-loads"), "primary_stiffness")
    with pytest.raises(ValueError, match="vehicle_overrides"):
        RunConfig(vehicle="moving-loads", vehicle_overrides={"primary_stiffness": 1e6})
    with pytest.raises(ValueError, match="primary_stifness"):  # misspelt: refused
        RunConfig(vehicle_overrides={"primary_stifness": 1e6})
    with pytest.raises(InputError, match="primary_stiffness"):
        P.apply(base, "primary_stiffness", 5e9)  # 5000 MN/m: not a suspension


def test_every_study_parameter_has_a_quantity_with_its_unit():
    """Each study parameter names a plausibility range whose SI unit is the parameter's."""
    from railseat.units import QUANTITIES, UNITS

    for name, (si, _) in P.PARAMETERS.items():
        assert UNITS[si][1] == QUANTITIES[P.quantity_name(name)].dimension, name
