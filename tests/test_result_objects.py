"""The result objects of the studies, the model build, the atlas, the case study and the
design load: ``.to_frame()`` against the files the commands write, ``.save()`` writes the
same files, ``.report()`` holds the key numbers, and the dict access they replaced still
reads."""

import dataclasses
import json

import numpy as np
import pandas as pd
import pytest

from railseat.simulation import RunConfig
from railseat.studies import DesignStudy, SensitivityStudy, design_study, sensitivity_study

TINY = RunConfig(n_measured=1, margin=4.0, irregularity=(), dt=5e-4)
PARAMS = ("fastening_stiffness", "fastening_spacing")


@pytest.fixture(scope="module")
def studies(tmp_path_factory):
    d = tmp_path_factory.mktemp("studies")
    sens = sensitivity_study(TINY, d / "sens", parameters=PARAMS, workers=2)
    des = design_study(TINY, d / "des", workers=2)
    return d, sens, des


def _names(files):
    return sorted(p.name for p in files)


def _same_csv(a, b):
    pd.testing.assert_frame_equal(pd.read_csv(a), pd.read_csv(b))


# ----------------------------------------------------------------------------- studies
def test_sensitivity_study_result(studies, tmp_path):
    d, sens, _ = studies
    assert isinstance(sens, SensitivityStudy)
    with pytest.raises(dataclasses.FrozenInstanceError):
        sens.case = "x"
    # read by key as the dict it was
    assert sens["sensitivity"] is sens.sensitivity and "files" in sens and "x" not in sens
    assert sens.get("x", 1) == 1 and "coefficients" in sens.keys()
    with pytest.raises(KeyError):
        sens["x"]
    # the main table: the ranked indices, as written
    frame = sens.to_frame()
    assert list(frame.index) == sorted(PARAMS, key=lambda n: frame.loc[n, "rank"])
    back = pd.read_csv(d / "sens" / "sensitivity_indices.csv", index_col=0)
    pd.testing.assert_frame_equal(back.loc[frame.index], frame, check_names=False,
                                  check_dtype=False)
    # save writes the same files, with the same tables
    again = sens.save(tmp_path / "again")
    assert _names(again) == _names(sens.files) and all(p.stat().st_size for p in again)
    for name in ("sensitivity_coefficients.csv", "sensitivity_indices.csv",
                 "sensitivity_conditions.csv", "sensitivity_lsr_eq2.csv"):
        _same_csv(d / "sens" / name, tmp_path / "again" / name)
    # the report names the ranking and the numbers
    text = sens.report()
    assert ", ".join(sens.sensitivity.ranking()) in text
    assert f"{sens.coefficients.loc[1, 'A']:.4g}" in text
    info = sens.to_dict()
    assert info["ranking"] == sens.sensitivity.ranking() and info["failed"] == {}
    assert set(info["sensitivity"]) == set(PARAMS)


def test_a_study_not_saved_writes_no_tables(studies, tmp_path):
    _, sens, _ = studies
    quiet = sensitivity_study(TINY, tmp_path, parameters=PARAMS, workers=1, save=False)
    assert quiet.files == [] and not list(tmp_path.glob("*.csv"))
    assert quiet.to_frame().equals(sens.to_frame())


def test_design_study_result(studies, tmp_path):
    d, _, des = studies
    assert isinstance(des, DesignStudy) and des["model"] is des.model
    frame = des.to_frame()
    back = pd.read_csv(d / "des" / "design_table5.csv", index_col=0)
    np.testing.assert_allclose(back["A"], frame["A"])
    np.testing.assert_allclose(back["B"], frame["B"])
    assert list(back.columns) == list(frame.columns)
    again = des.save(tmp_path / "again")
    assert _names(again) == _names(des.files)
    _same_csv(d / "des" / "design_errors.csv", tmp_path / "again" / "design_errors.csv")
    assert json.loads((tmp_path / "again" / "prediction_model.json").read_text()) == \
        json.loads((d / "des" / "prediction_model.json").read_text())
    text = des.report()
    assert des.surfaces["A"].equation() in text and "Table 5" in text
    assert f"{frame['A'].iloc[0]:.4g}" in text
    info = des.to_dict(d / "des")
    assert info["model"] == str(d / "des" / "prediction_model.json")
    assert [r["A"] for r in info["table"]] == pytest.approx(frame["A"].tolist())


# ----------------------------------------------------------------------------- model build
@pytest.fixture(scope="module")
def build(studies):
    from railseat.model_builder import RULE, ModelBuild
    from railseat.studies import DEFAULT_FACTORS

    _, sens, des = studies
    return ModelBuild(case="tiny", candidates=PARAMS, sensitivity=sens,
                      factors=DEFAULT_FACTORS, rule=RULE.format(n=2), design=des,
                      unused_ranges=["speed"])


def test_model_build_result(build, tmp_path):
    assert build.to_frame().columns.tolist() == ["S_A", "S_B", "importance", "rank"]
    assert build.unused_range_messages() == [
        f"--range speed: not used — the sensitivity step did not choose speed as a main "
        f"factor ({build.rule}); the design varies fastening_stiffness, fastening_spacing"]
    info = build.to_dict("out")
    assert info["model"] == "out/design/prediction_model.json" and info["case"] == "tiny"
    files = build.save(tmp_path)
    names = {p.relative_to(tmp_path).as_posix() for p in files}
    assert {"report.md", "build.json", "report.html", "design/prediction_model.json",
            "sensitivity/sensitivity_indices.csv"} <= names
    assert (tmp_path / "report.md").read_text(encoding="utf-8") == build.report()
    assert json.loads((tmp_path / "build.json").read_text())["ranking"] == info["ranking"]
    assert "speed" in build.report()  # the unused range is stated


def test_atlas_result(build, tmp_path):
    from railseat.atlas import Atlas, AtlasEntry, comparison_row, comparison_table

    entry = AtlasEntry("tiny-entry", "a tiny one", TINY)
    atlas = Atlas(comparison_table([comparison_row(entry, build)]), {"tiny-entry": build})
    table, builds = atlas  # unpacks as the pair build_atlas returned
    assert table is atlas.to_frame() and builds["tiny-entry"] is build
    assert atlas.difference_from_shipped() == {"tiny-entry": None}
    files = atlas.save(tmp_path)
    assert {p.name for p in files} == {"tiny-entry.json", "comparison.csv",
                                       "atlas_comparison.png", "atlas.md"}
    back = pd.read_csv(tmp_path / "comparison.csv", index_col="name")
    assert back.loc["tiny-entry", "A"] == pytest.approx(table.loc["tiny-entry", "A"])
    assert (tmp_path / "atlas.md").read_text(encoding="utf-8") == atlas.report()
    assert f"{table.loc['tiny-entry', 'A']:.3f}" in atlas.report()
    assert atlas.to_dict(tmp_path)["atlas"] == str(tmp_path / "atlas.md")


# ----------------------------------------------------------------------------- case study
def test_table_reproduction_result(tmp_path):
    from railseat.cases import liu2021

    res = liu2021.reproduce_from_table(tmp_path)
    assert isinstance(res, liu2021.TableReproduction) and res["surfaces"] is res.surfaces
    frame = res.to_frame()
    back = pd.read_csv(tmp_path / "design.csv", index_col=0)
    np.testing.assert_allclose(back["A"], frame["A"])
    np.testing.assert_allclose(back["A"], liu2021.table5()["A"])
    assert _names(res.files) == ["design.csv", "regression_errors.csv",
                                 "regression_vs_table.png", "response_surfaces.png",
                                 "table4_coding.csv"]
    assert _names(res.save(tmp_path / "again")) == _names(res.files)
    assert liu2021.reproduce_from_table(None).files == []
    text = res.report()
    assert res.surfaces["A"].equation() in text and "eq. 8b" in text
    assert f"γ = {res.design.gamma:.4f}" in text
    info = res.to_dict()
    assert info["gamma"] == res.design.gamma and len(info["files"]) == 5


def test_verification_result(tmp_path):
    from railseat.cases import liu2021

    res = liu2021.verification(tmp_path)
    assert isinstance(res, liu2021.Verification)
    pd.testing.assert_frame_equal(pd.read_csv(tmp_path / "verification_fig4.csv"),
                                  res.to_frame(), check_dtype=False)
    assert _names(res.save(tmp_path / "again")) == _names(res.files) == [
        "verification_curve.png", "verification_fig4.csv", "verification_fig4.png"]
    assert f"{100 * res.max_relative_difference:.1f} %" in res.report()
    assert res.to_dict()["sharing"] == res["sharing"]
    case = liu2021.CaseStudy(verification=res, sensitivity=None, design=None, base=TINY,
                             quick=True, outdir=tmp_path)
    assert case["verification"] is res and case["quick"]


# ----------------------------------------------------------------------------- design load
def test_design_load_result(tmp_path):
    from railseat.design_load import design_load

    res = design_load(replicates=2, n_measured=4, directory=tmp_path / "runs", workers=2)
    assert res.to_frame().equals(res.table())
    doc = res.to_dict()
    assert doc["recommended_rail_seat_load_N"] == res.recommended_N
    js = res.save(tmp_path / "dl.json")
    assert js == [tmp_path / "dl.json"]
    back = json.loads(js[0].read_text())
    assert back["recommended_rail_seat_load_N"] == pytest.approx(res.recommended_N)
    assert len(back["routes"]) == len(res.rows)
    csv, conv = res.save(tmp_path / "dl.csv")
    assert conv.name == "dl.convergence.csv"
    table = pd.read_csv(csv)
    assert len(table) == len(res.rows) and (table["replicates"] == 2).all()
    assert len(pd.read_csv(conv)) == len(res.convergence)
    text = res.report()
    assert f"RECOMMENDED: {res.recommended_N / 1e3:.2f} kN" in text and res.rule in text
    assert res.headline()[-1] == f"rule: {res.rule}"
    assert all(r["comparator"] is None for r in res.simulation_rows())
    comps = res.comparators()
    assert comps and all(set(v) == {"lsr", "note", "rsl"} for v in comps.values())
    assert any("RECOMMENDED" in r["route"] for r in res.summary_rows())
