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
                 "design_ranges": "build-model's factor ranges"}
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
