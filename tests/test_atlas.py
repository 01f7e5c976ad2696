"""The LSR atlas: shipped models per track × vehicle, loadable by name, rebuilt in CI."""

import json
import math

import pandas as pd
import pytest
from typer.testing import CliRunner

from railseat.atlas import (
    REBUILD_RTOL,
    atlas_entries,
    build_atlas,
    compare_with_shipped,
    shipped_model_names,
)
from railseat.cli import app
from railseat.lsr.fit import lsr_function, sharing_count
from railseat.prediction import BUILTIN_MODELS, PredictionModel

runner = CliRunner()


def test_every_entry_ships_a_model_that_loads_by_name():
    names = [e.name for e in atlas_entries()]
    assert len(names) >= 6 and "freight-ballasted" in names
    assert sorted(names) == list(shipped_model_names())
    for n in names:
        assert n in BUILTIN_MODELS
        m = PredictionModel.load(n)
        assert m.provenance["atlas_entry"] == n
        entry = next(e for e in atlas_entries() if e.name == n)
        assert m.provenance["track"] == entry.run.track
        assert m.provenance["vehicle"] == entry.run.vehicle


def test_shipped_comparison_matches_the_shipped_models():
    """comparison.csv (the README's table) and the model JSONs come from the same build:
    each model's prediction at the base condition (the design centre) is within its own
    regression error of the base run's A and B in the table."""
    from importlib.resources import files

    table = pd.read_csv(files("railseat") / "data" / "atlas" / "comparison.csv",
                        index_col="name")
    for name, r in table.iterrows():
        m = PredictionModel.load(name)
        p = m.predict(**m.factor_values({}))
        assert float(p.A) == pytest.approx(r["A"], rel=0.02)
        assert float(p.B) == pytest.approx(r["B"], rel=0.10)
        assert r["fastenings_over_1_percent"] == sharing_count(r["A"], r["B"])


def test_sharing_count_by_hand():
    # γ(n) = exp(A − B n²) % > 1 %  ⇔  n² < A/B
    assert sharing_count(3.607, 0.4051) == 5      # A/B = 8.90: n = 0, ±1, ±2
    assert sharing_count(math.log(30), 0.2) == 9  # A/B = 17.0: up to ±4
    assert sharing_count(0.8, 0.2) == 3           # A/B = 4 exactly: ±2 carries 1 %, not more
    assert lsr_function(2.0, 0.8, 0.2) == pytest.approx(0.01)
    assert sharing_count(-0.1, 0.2) == 0          # even the peak is below 1 %
    assert sharing_count(3.4345, 0.1968, level=0.05) == 7  # n² < (A − ln 5)/B = 9.28


def test_predict_counts_sharing_beyond_three_spacings():
    r = runner.invoke(app, ["predict", "b-type-floating-slab", "--json"])
    assert r.exit_code == 0, r.output
    out = json.loads(r.stdout)
    # defaults from the model's own track: the floating slab's isolators, 6.9 MN/m
    assert out["factors"]["isolator_stiffness"]["value"] == pytest.approx(6.9)
    assert out["fastenings_over_1_percent"] == sharing_count(out["A"], out["B"]) == 9


@pytest.mark.slow
def test_atlas_rebuild_matches_the_shipped_models(tmp_path):
    """The whole atlas rebuilt from its entries (≈ 20 s on 2 cores) reproduces every
    shipped model's coefficients."""
    table, builds = build_atlas(tmp_path, workers=2)
    diff = compare_with_shipped(builds)
    assert all(d is not None and d <= REBUILD_RTOL for d in diff.values()), diff
    assert (tmp_path / "atlas.md").read_text().count("](") >= len(builds)


def test_readme_shows_the_shipped_comparison():
    """The README's atlas table is the shipped comparison.csv rendered (no drift)."""
    from importlib.resources import files
    from pathlib import Path

    from railseat.atlas import atlas_markdown

    table = pd.read_csv(files("railseat") / "data" / "atlas" / "comparison.csv",
                        index_col="name")
    readme = (Path(__file__).resolve().parents[1] / "README.md").read_text(encoding="utf-8")
    assert atlas_markdown(table) in readme


def test_atlas_model_on_the_papers_case_reproduces_the_papers_model():
    """a-type-monolithic is built by the procedure on the paper's track, car and factor
    ranges (Table 4): its centre values A₀, B₀ against the paper's own model (regressed
    from its Table 5, shipped as liu2021): A₀ 3.544, B₀ 0.339."""
    ours, paper = PredictionModel.load("a-type-monolithic"), PredictionModel.load("liu2021")
    assert {f.name: (f.lower, f.upper) for f in ours.factors} == \
        {f.name: (f.lower, f.upper) for f in paper.factors}
    assert paper.coefficients["A"]["1"] == pytest.approx(3.544, abs=5e-4)
    assert ours.coefficients["A"]["1"] == pytest.approx(paper.coefficients["A"]["1"], rel=0.01)
    assert ours.coefficients["B"]["1"] == pytest.approx(paper.coefficients["B"]["1"], rel=0.06)
