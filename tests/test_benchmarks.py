"""The mutation benchmark's table stays in step with the code it breaks."""

import importlib.util
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_every_mutation_still_finds_its_line():
    """benchmarks/physics_mutations.py edits one line per mutation and reports "stale"
    where that line is gone; a refactoring that moves a line must move its mutation too
    (three had gone stale unnoticed)."""
    spec = importlib.util.spec_from_file_location(
        "physics_mutations", ROOT / "benchmarks" / "physics_mutations.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    stale = {name: path for name, (path, old, _new, _what) in mod.MUTATIONS.items()
             if (ROOT / path).read_text(encoding="utf-8").count(old) != 1}
    assert not stale, stale
    assert len(mod.MUTATIONS) >= 30
