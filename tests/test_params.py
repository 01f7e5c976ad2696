"""Parameter sets: every file loads; every bad-input class gives its specific error."""

import pytest

from railseat.params import ParameterError, available, load_rail, load_track
from railseat.units import UnitError, to_si


@pytest.mark.parametrize("name", available("rails"))
def test_every_rail_loads(name):
    r = load_rail(name)
    assert r.bending_stiffness > 0 and r.shear_stiffness > 0


@pytest.mark.parametrize("name", available("tracks"))
def test_every_track_loads(name):
    t = load_track(name)
    assert t.fastening.spacing > 0 and t.rail.name


def test_paper_values_in_si():
    t = load_track("shijiazhuang-line1-monolithic")
    # paper Tables 2–3, converted from their units to SI
    assert t.fastening.stiffness == pytest.approx(40.73e6)
    assert t.fastening.damping == pytest.approx(9.90e3)
    assert t.fastening.spacing == pytest.approx(0.60)
    assert t.trackbed.youngs_modulus == pytest.approx(3.55e10)
    assert t.trackbed.density == pytest.approx(2500)
    assert t.subsoil.stiffness == pytest.approx(862.11e6)
    assert t.rail.mass_per_length == pytest.approx(60.64)
    assert t.rail.bending_stiffness == pytest.approx(2.059e11 * 3.217e-5)
    b = load_track("bian2014-model-test")
    assert (b.fastening.stiffness, b.fastening.spacing) == (pytest.approx(28.5e6), 0.63)


def test_units():
    assert to_si("80 km/h", "speed") == pytest.approx(80 / 3.6)
    assert to_si("9.90 kN·s/m", "damping") == pytest.approx(9900)
    assert to_si("3217 cm^4", "second moment of area") == pytest.approx(3.217e-5)
    assert to_si(5.0, "stiffness") == 5.0
    with pytest.raises(UnitError, match="is a pressure"):
        to_si("40 MPa", "stiffness", name="k_f")
    with pytest.raises(UnitError, match="unknown unit"):
        to_si("40 furlong", "length")
    with pytest.raises(UnitError, match="cannot read"):
        to_si("forty MN/m", "stiffness")


@pytest.mark.parametrize(
    ("changes", "match"),
    [
        ({"fastening": {"stiffness": -4e7}}, r"fastening\.stiffness = -4e\+07 N/m is outside "
                                             r"the plausible range 1–1000 MN/m"),
        ({"fastening": {"spacing": 0}}, r"fastening\.spacing = 0 m is outside the plausible "
                                         r"range 0\.3–1\.2 m"),
        ({"fastening": {"stiffness": 25}}, r"fastening\.stiffness = 25 N/m is outside the "
                                           r"plausible range 1–1000 MN/m; did you mean 25 MN/m"),
        ({"fastening": {"stiffness": True}}, r"fastening\.stiffness: expected a number"),
        ({"fastening": {"stiffness": "nan MN/m"}}, r"not a finite number"),
        ({"fastening": {"spacing": [0.6]}}, r"fastening\.spacing: expected a number"),
        ({"fastening": {"stifness": 4e7}}, r"fastening\.stifness: unknown key"),
        ({"fastening": {"stiffness": "40 MPa"}}, r"is a pressure, but this field is a stiffness"),
        ({"trackbed": {"damping_ratio": 1.5}}, r"trackbed\.damping_ratio = 1\.5.*< 1"),
        ({"base": "floating"}, r"base = 'floating'"),
    ],
)
def test_bad_values_name_key_value_unit_range(changes, match):
    with pytest.raises(ParameterError, match=match):
        load_track().with_(**changes)


def test_missing_value_and_bad_files(tmp_path):
    p = tmp_path / "t.toml"
    p.write_text('name = "x"\nrail = "chn60"\n[fastening]\nstiffness = "40 MN/m"\n'
                 'spacing = "0.6 m"\n', encoding="utf-8")
    with pytest.raises(ParameterError, match=r"fastening\.damping: missing value .*N\*s/m"):
        load_track(p)
    p.write_text("name = \n", encoding="utf-8")
    with pytest.raises(ParameterError, match="not valid TOML"):
        load_track(p)
    with pytest.raises(ParameterError, match="no track parameter set 'nowhere'"):
        load_track("nowhere")


@pytest.mark.parametrize("content, match", [
    (b"", "the file is empty"),
    (b"  \n\n", "the file is empty"),
    (b"\x89HDF\r\n\x1a\n\x00\x00", "a binary file"),
    ("name = 'k\u00f6ln'".encode("latin-1"), "not UTF-8"),
    (b"[fastening\nstiffness = 1", "not valid TOML"),
])
def test_bad_track_files_are_named(tmp_path, content, match):
    p = tmp_path / "bad.toml"
    p.write_bytes(content)
    with pytest.raises(ParameterError, match=rf"track file .*bad\.toml: {match}"):
        load_track(p)


def test_missing_and_directory_files(tmp_path):
    with pytest.raises(ParameterError, match=r"track file .*nope\.toml: no such file"):
        load_track(tmp_path / "nope.toml")
    d = tmp_path / "dir.toml"
    d.mkdir()
    with pytest.raises(ParameterError, match="not a regular file"):
        load_track(d)


def test_relative_rail_resolves_against_the_track_file(tmp_path, monkeypatch):
    sub = tmp_path / "sets"
    sub.mkdir()
    (sub / "myrail.toml").write_text(
        'name = "r"\nmass_per_length = "60 kg/m"\nyoungs_modulus = "206 GPa"\n'
        'second_moment = "3217 cm^4"\narea = "77 cm^2"\nshear_modulus = "79 GPa"\n'
        'shear_coefficient = 0.4\n', encoding="utf-8")
    (sub / "t.toml").write_text(
        'name = "x"\nrail = "myrail.toml"\nbase = "rigid"\n[fastening]\n'
        'stiffness = "40 MN/m"\ndamping = 0\nspacing = "0.6 m"\n', encoding="utf-8")
    monkeypatch.chdir(tmp_path)  # the rail file is not in the working directory
    t = load_track("sets/t.toml")
    assert t.rail.second_moment == pytest.approx(3217e-8)


def test_rigid_and_with():
    t = load_track()
    assert t.rigid().base == "rigid"
    t2 = t.with_(fastening={"stiffness": "30 MN/m"})
    assert t2.fastening.stiffness == 30e6 and t2.fastening.spacing == t.fastening.spacing


def test_example_files_load():
    from pathlib import Path

    from railseat.simulation import load_run
    from railseat.studies import design_specs, load_study

    ex = Path(__file__).parent.parent / "examples"
    run = load_run(ex / "run-6car.toml")
    assert run.vehicle == "a-type-6car" and run.track_overrides["fastening"]["stiffness"]
    assert load_run(ex / "moving-load.toml").moving_loads == (70e3, 70e3)
    study = load_study(ex / "study-design.toml")
    d, specs = design_specs(study.base, list(study.factors), study.center_runs)
    assert d.m == 3 and len(specs) == 8 + 6 + 2
    assert load_study(ex / "study-sensitivity.toml").change == 0.05


def test_a_parameter_file_is_loaded_once_per_content(tmp_path):
    """Loading the same file twice in a process gives the same (frozen) track, parsed and
    validated once; an edited file, or an edited rail file it names, is loaded anew."""
    rail = ('name = "r"\nmass_per_length = "60 kg/m"\nyoungs_modulus = "206 GPa"\n'
            'second_moment = "3217 cm^4"\narea = "77 cm^2"\nshear_modulus = "79 GPa"\n'
            'shear_coefficient = 0.4\n')
    track = ('name = "x"\nrail = "rail.toml"\nbase = "rigid"\n[fastening]\n'
             'stiffness = "40 MN/m"\ndamping = 0\nspacing = "0.6 m"\n')
    (tmp_path / "rail.toml").write_text(rail, encoding="utf-8")
    (tmp_path / "t.toml").write_text(track, encoding="utf-8")
    first = load_track(tmp_path / "t.toml")
    assert load_track(tmp_path / "t.toml") is first
    (tmp_path / "t.toml").write_text(track.replace("0.6 m", "0.65 m"), encoding="utf-8")
    edited = load_track(tmp_path / "t.toml")
    assert edited.fastening.spacing == pytest.approx(0.65)
    assert first.fastening.spacing == pytest.approx(0.6)  # what was loaded is unchanged
    (tmp_path / "rail.toml").write_text(rail.replace("60 kg/m", "61 kg/m"), encoding="utf-8")
    assert load_track(tmp_path / "t.toml").rail.mass_per_length == pytest.approx(61.0)
    assert edited.rail.mass_per_length == pytest.approx(60.0)
