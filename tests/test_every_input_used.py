"""Every input is used or refused, tested by walking the parameter schemas (not a list by
hand): for every key of every layer table of each track base, of the rail and of a vehicle,
setting it to another valid value changes the simulated result, and a key of a table the
base does not use is refused. Metadata keys (name, description, source) and keys used by
another command (design_ranges: build-model) are named below with the reason."""

from __future__ import annotations

import typing

import numpy as np
import pytest
from pydantic import BaseModel

from railseat.params import Track, Vehicle, load_track, load_vehicle
from railseat.simulation import RunConfig, simulate_arrays

#: Keys that do not change a simulation, and why (they are used elsewhere).
NOT_SIMULATED = {"name": "metadata", "description": "metadata", "source": "metadata",
                 "max_operating_speed_source": "metadata",
                 "design_ranges": "build-model's factor ranges",
                 "max_operating_speed": "a limit: the run's speed is checked against it "
                                        "(used: lowering it below the speed is refused)"}
SMOOTH = ()  # no irregularity: a change of any parameter is not hidden by a random profile


def _perturbed(value):
    """Another valid value: × 1.1 for numbers, each element for tuples."""
    if isinstance(value, bool):
        return not value
    if isinstance(value, int | float):
        return value * 1.1 if value else 0.05
    if isinstance(value, tuple | list):
        return type(value)(_perturbed(v) for v in value)
    return None


def _response(track: str, vehicle: str = "a-type-1car", **over) -> np.ndarray:
    arr = simulate_arrays(RunConfig(track=track, vehicle=vehicle, n_measured=2, margin=4.0,
                                    irregularity=SMOOTH, **over))
    return np.concatenate([arr.values("fastening_force").ravel(),
                           arr.values("wheel_rail_force").ravel()])


def _changed(a: np.ndarray, b: np.ndarray) -> bool:
    return a.shape != b.shape or float(np.max(np.abs(a - b))) > 1e-9 * float(np.max(np.abs(a)))


def _keys(model: type[BaseModel]):
    return [k for k in model.model_fields if k not in NOT_SIMULATED]


def _table_model(table: str) -> type[BaseModel]:
    ann = Track.model_fields[table].annotation
    return next(a for a in (ann, *typing.get_args(ann))
                if isinstance(a, type) and issubclass(a, BaseModel))


TRACKS = ["shijiazhuang-line1-monolithic", "zhai-ballasted-main-line", "metro-floating-slab"]
CASES = []
for _name in TRACKS:
    _t = load_track(_name)
    for _table in ("rail", *_t.layers):
        for _key in _keys(_table_model(_table)):
            CASES.append((_name, _table, _key))


@pytest.fixture(scope="module")
def base_responses():
    return {name: _response(name) for name in TRACKS}


@pytest.mark.parametrize("track, table, key", CASES)
def test_every_track_key_changes_the_result(base_responses, track, table, key):
    t = load_track(track)
    value = getattr(getattr(t, table), key)
    if table == "subsoil" and key == "distribution":
        if t.base == "ballasted":  # a ballasted subgrade is discrete only: refused
            with pytest.raises(ValueError, match="distribution"):
                load_track(track, subsoil={"distribution": "continuous"})
            return
        new = "continuous" if value == "discrete" else "discrete"
    elif t.base == "floating-slab" and table == "fastening" and key == "spacing":
        new = t.slab.segment_length / 5  # a segment holds a whole number of spacings
    elif table == "slab" and key == "segment_length":
        new = value * 2  # a whole number of spacings, as the check demands
    elif table == "isolator" and key == "spacing":
        new = t.slab.segment_length / 2  # a divisor of the segment
    else:
        new = _perturbed(value)
    assert new is not None, f"no perturbation for {table}.{key} = {value!r}"
    over = {table: {key: new}}
    assert _changed(base_responses[track], _response(track, track_overrides=over)), \
        f"{track}: {table}.{key} = {new!r} changes nothing: an input silently ignored"


UNUSED = [(name, table) for name in TRACKS
          for table in ("trackbed", "subsoil", "sleeper", "ballast", "slab", "isolator")
          if table not in load_track(name).layers]


@pytest.mark.parametrize("track, table", UNUSED)
def test_a_table_of_another_base_is_refused(track, table):
    donor = next(load_track(n) for n in TRACKS if table in load_track(n).layers)
    with pytest.raises(ValueError, match=f"does not use the table\\(s\\) \\[{table}\\]"):
        load_track(track, **{table: getattr(donor, table).model_dump()})


VEHICLE_KEYS = _keys(Vehicle)


@pytest.mark.parametrize("key", VEHICLE_KEYS)
def test_every_vehicle_key_changes_the_result(tmp_path, key):
    # two cars, so that the car length (the coupling) matters too
    consist = tmp_path / "two.toml"
    consist.write_text('name = "two"\ncars = ["a-type-metro", "a-type-metro"]\n')
    v = load_vehicle("a-type-metro")
    value = getattr(v, key)
    new = _perturbed(value)
    if key == "axle_box_mass" and value == 0:
        new = 50.0
    base = _response("shijiazhuang-line1-monolithic", str(consist))
    changed = _response("shijiazhuang-line1-monolithic", str(consist),
                        vehicle_overrides={key: new})
    assert _changed(base, changed), f"vehicle {key} = {new!r} changes nothing"


def test_the_vehicles_speed_limit_is_used():
    # the one vehicle key that is a limit, not a model input: used by refusing
    with pytest.raises(ValueError, match="above the maximum operating speed"):
        RunConfig(vehicle_overrides={"max_operating_speed": "70 km/h"})  # run: 80 km/h
    assert RunConfig(vehicle_overrides={"max_operating_speed": "90 km/h"})


#: Run-file keys that do not change the result, each with the test that shows its use.
RUN_NOT_RESULT = {
    "chunk_steps": "progress granularity only: the result is the same to the bit (below)",
    "allow_overspeed": "a permission: test_speed_limits",
}
#: Another valid value for keys a number × 1.1 cannot perturb.
RUN_ALTERNATIVES = {
    "vehicle": "b-type-metro", "track": "zhai-ballasted-main-line", "axle_load": "16 t",
    "dt": "0.4 ms", "elements_per_bay": 8,
    "vehicle_overrides": {"primary_stiffness": "1 MN/m"},
    "track_overrides": {"fastening": {"stiffness": "30 MN/m"}},
    "irregularity": [{"spectrum": "fra", "track_class": 5}],
    "moving_loads": ["80 kN"], "moving_load_offsets": [0.0, -2.5],
}
RUN_BASE = {"n_measured": 2, "margin": 4.0}  # with the default irregularity: seed matters


def _run_value(key):
    if key in RUN_ALTERNATIVES:
        return RUN_ALTERNATIVES[key]
    field = RunConfig.model_fields[key]
    value = getattr(RunConfig(**RUN_BASE), key)
    literal = typing.get_args(field.annotation)
    if literal and all(isinstance(x, str) for x in literal):
        return next(x for x in literal if x != value)
    if isinstance(value, bool):
        return not value
    if isinstance(value, int):
        return value + 1
    return _perturbed(value)


def _run_response(**over):
    arr = simulate_arrays(RunConfig(**{**RUN_BASE, **over}))
    return np.concatenate([arr.values("fastening_force").ravel(),
                           arr.values("wheel_rail_force").ravel(), arr.values("time")])


@pytest.fixture(scope="module")
def run_base_response():
    return _run_response()


@pytest.mark.parametrize("key", [k for k in RunConfig.model_fields if k not in RUN_NOT_RESULT])
def test_every_run_key_changes_the_result_or_is_refused(run_base_response, key):
    new = _run_value(key)
    assert new is not None, f"no other value for run key {key!r}"
    try:
        cfg = RunConfig(**{**RUN_BASE, key: new})
    except ValueError as e:  # refused: it must say which key
        assert key in str(e), f"{key} = {new!r} refused without naming it: {e}"
        return
    assert getattr(cfg, key) != getattr(RunConfig(**RUN_BASE), key)
    assert _changed(run_base_response, _run_response(**{key: new})), \
        f"run key {key} = {new!r} changes nothing: an input silently ignored"


def test_progress_granularity_does_not_change_the_result(run_base_response):
    assert not _changed(run_base_response, _run_response(chunk_steps=7))


# --- irregularity components and study files ---------------------------------------------
from railseat.irregularity import _SPECTRUM_KEYS, IrregularityComponent, generate_profile  # noqa: E402

SPECTRA = {"fra": {"track_class": 5}, "german": {"level": "low"}, "sato": {"A": 4.15e-8},
           "china-ballastless": {}, "fitted7": {"coefficients": (1.0, 0.5, 0.1, 0.01, 0.1,
                                                                0.2, 0.05)}}
IRR_ALTERNATIVES = {"track_class": 4, "level": "high", "A": 5e-7, "wavelength_min": None,
                    "wavelength_max": None, "scale": 2.0,
                    "coefficients": (2.0, 0.5, 0.1, 0.01, 0.1, 0.2, 0.05)}
IRR_CASES = [(s, k) for s in SPECTRA for k in IrregularityComponent.model_fields
             if k not in ("spectrum", "file", "sign")]  # csv: tested with its file below


def _profile(comp: IrregularityComponent) -> np.ndarray:
    return generate_profile([comp], 320.0, dx=0.02, seed=3).z


@pytest.mark.parametrize("spectrum, key", IRR_CASES)
def test_every_irregularity_key_changes_the_profile_or_is_refused(spectrum, key):
    base = IrregularityComponent(spectrum=spectrum, **SPECTRA[spectrum])
    lo, hi = base.band()
    value = {"wavelength_min": lo * 1.5, "wavelength_max": hi / 1.5}.get(
        key, IRR_ALTERNATIVES.get(key))
    if key in _SPECTRUM_KEYS and spectrum not in _SPECTRUM_KEYS[key]:
        with pytest.raises(ValueError, match=f"'{key}' is not used by spectrum"):
            IrregularityComponent(**{**base.model_dump(exclude_none=True), key: value})
        return
    changed = IrregularityComponent(**{**base.model_dump(exclude_none=True), key: value})
    assert _changed(_profile(base), _profile(changed)), \
        f"{spectrum}: {key} = {value!r} changes nothing"


def test_a_csv_profile_refuses_the_spectra_keys(tmp_path):
    for key, value in (("track_class", 5), ("A", 1e-8), ("level", "low")):
        with pytest.raises(ValueError, match=f"'{key}' is not used by spectrum 'csv'"):
            IrregularityComponent(spectrum="csv", file=str(tmp_path / "p.csv"), sign="dip",
                                  **{key: value})
    with pytest.raises(ValueError, match="'sign' is not used by spectrum 'fra'"):
        IrregularityComponent(spectrum="fra", track_class=5, sign="dip")


def test_every_study_file_key_is_used_by_its_command_or_refused(tmp_path):
    from railseat.cli import app
    from railseat.studies import StudyConfig

    both = {"outdir", "method", "base"}  # used by sensitivity and design alike
    only = {k for keys in StudyConfig.USED_ONLY_BY.values() for k in keys}
    assert both | only == set(StudyConfig.model_fields), "a study key with no stated use"
    from typer.testing import CliRunner

    values = {"change": 0.2, "parameters": '["speed"]', "center_runs": 3,
              "fraction": '"half"', "factors": '[{name = "fastening_stiffness", unit = '
              '"MN/m", lower = 20, upper = 50}]'}
    for command, keys in StudyConfig.USED_ONLY_BY.items():
        other = next(c for c in StudyConfig.USED_ONLY_BY if c != command)
        for key in keys:
            f = tmp_path / f"{key}.toml"
            f.write_text(f"{key} = {values[key]}\n")
            r = CliRunner().invoke(app, [other, str(f), "-o", str(tmp_path / "out")])
            assert r.exit_code == 2, (key, r.output)
            assert f"{key} is used only by `railseat {command}`, not by `railseat {other}`" \
                in r.stderr
    assert not (tmp_path / "out").exists()  # refused before any work
