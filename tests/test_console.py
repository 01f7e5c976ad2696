"""The console script's lean path: a plain ``railseat simulate`` without the command line's
machinery, with the same output, messages, exit statuses and file as the full command."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import numpy as np
import pytest

from railseat.console import parse_simulate

LEAN = "import railseat.console as c; c.entry_point()"
FULL = "import railseat.cli as c; c.entry_point()"


def _run(code: str, argv: list[str], cwd) -> subprocess.CompletedProcess:
    env = {k: v for k, v in os.environ.items() if k not in ("RAILSEAT_DEBUG", "COLUMNS")}
    return subprocess.run([sys.executable, "-c", code, *argv], capture_output=True,
                          text=True, timeout=300, cwd=cwd, env=env)


@pytest.mark.parametrize("argv, expect", [
    (["simulate"], {"run_file": None, "output": "run.nc", "settings": [], "as_json": False}),
    (["simulate", "r.toml", "-o", "x.nc", "--json"],
     {"run_file": "r.toml", "output": "x.nc", "settings": [], "as_json": True}),
    (["simulate", "--set", "speed=60 km/h", "--output=y.nc", "--set=seed=3", "r.toml"],
     {"run_file": "r.toml", "output": "y.nc", "settings": ["speed=60 km/h", "seed=3"],
      "as_json": False}),
])
def test_a_plain_simulate_is_parsed_here(argv, expect):
    assert parse_simulate(argv) == expect


@pytest.mark.parametrize("argv", [
    [], ["lsr", "run.nc"], ["simulate", "--help"], ["simulate", "-h"],
    ["simulate", "-o"], ["simulate", "-o", "--json"], ["simulate", "--set"],
    ["simulate", "a.toml", "b.toml"], ["simulate", "--plot", "x.png"], ["simulate", "-ox.nc"],
])
def test_anything_else_goes_to_the_full_command_line(argv):
    assert parse_simulate(argv) is None


def test_the_lean_path_loads_no_command_line_machinery(tmp_path):
    code = ("import sys, railseat.console as c\n"
            "code = c._lean_simulate(c.parse_simulate(['simulate', 'run.toml', '-o', "
            "'r.nc', '--json']))\n"
            "print(code, sorted(m for m in ('typer', 'click', 'rich', 'xarray', 'scipy', "
            "'pandas', 'railseat.cli') if m in sys.modules))\n")
    (tmp_path / "run.toml").write_text("n_measured = 1\nirregularity = []\n")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                       cwd=tmp_path, timeout=300)
    assert r.returncode == 0, r.stderr[-500:]
    assert r.stdout.strip().splitlines()[-1] == "0 []"


def _without_wall_time(summary_text: str) -> dict:
    s = json.loads(summary_text[summary_text.index("{"): summary_text.rindex("}") + 1])
    s.pop("wall_time_s")
    return {k: v for k, v in s.items() if k != "output"}


def test_lean_and_full_simulate_agree(tmp_path):
    """The same run by both paths: the same JSON summary (but the wall time), the same
    stderr, the same file; the table form too (but its wall-time row)."""
    (tmp_path / "run.toml").write_text("n_measured = 2\nirregularity = []\nmargin = 3.0\n")
    lean = _run(LEAN, ["simulate", "run.toml", "-o", "lean.nc", "--json"], tmp_path)
    full = _run(FULL, ["simulate", "run.toml", "-o", "full.nc", "--json"], tmp_path)
    assert lean.returncode == full.returncode == 0, (lean.stderr, full.stderr)
    assert _without_wall_time(lean.stdout) == _without_wall_time(full.stdout)
    assert lean.stderr == full.stderr
    from railseat.io import read_arrays

    a, b = read_arrays(tmp_path / "lean.nc"), read_arrays(tmp_path / "full.nc")
    for name in a.data_vars:
        np.testing.assert_array_equal(a.values(name), b.values(name))
    lean = _run(LEAN, ["simulate", "run.toml", "-o", "lean.nc"], tmp_path)
    full = _run(FULL, ["simulate", "run.toml", "-o", "lean.nc"], tmp_path)

    def rows(text):
        return [ln for ln in text.splitlines() if "wall_time_s" not in ln]

    assert lean.returncode == full.returncode == 0
    assert rows(lean.stdout) == rows(full.stdout) and "n_steps" in lean.stdout


@pytest.mark.parametrize("run_text, argv, status, message", [
    ('speed = "500 m/s"\n', [], 2, "did you mean 500 km/h"),
    ("n_measured = 1\n", ["--set", "nonsense=1"], 2, "nonsense"),
    ("n_measured = 1\n", ["-o", "out.txt"], 2, "--output"),
])
def test_lean_and_full_refuse_alike(tmp_path, run_text, argv, status, message):
    """An input error: the same one line on stderr and the same exit status, no file."""
    (tmp_path / "run.toml").write_text(run_text)
    args = ["simulate", "run.toml", *(argv if "-o" in argv else [*argv, "-o", "r.nc"])]
    lean, full = _run(LEAN, args, tmp_path), _run(FULL, args, tmp_path)
    assert lean.returncode == full.returncode == status
    assert lean.stderr == full.stderr and lean.stderr.count("\n") == 1
    assert message in lean.stderr and "Traceback" not in lean.stderr
    assert not (tmp_path / "r.nc").exists()


def test_the_installed_command_is_the_lean_entry_point():
    from importlib.metadata import entry_points

    (ep,) = [e for e in entry_points(group="console_scripts") if e.name == "railseat"]
    assert ep.value == "railseat.console:entry_point"


def test_off_a_terminal_progress_is_a_line_at_most_every_10_percent_and_one_at_the_end(
        capsys, monkeypatch):
    """A log gets a plain line when the run is ≥ 10 % further than the last one, and one at
    100 % (a run whose last chunk started at 96 % said so only up to 96 % before)."""
    from railseat._shell import simulation_progress

    monkeypatch.setattr(sys.stderr, "isatty", lambda: False, raising=False)
    with simulation_progress("simulating") as step:
        for f in (0.05, 0.67, 0.7, 0.78, 0.96, 1.0, 1.0):
            step(f)
    lines = capsys.readouterr().err.splitlines()
    assert lines == ["simulating: 5 %", "simulating: 67 %", "simulating: 78 %",
                     "simulating: 96 %", "simulating: 100 %"]
