"""The command line, end to end."""

import json

from typer.testing import CliRunner

from railseat.cli import app

runner = CliRunner()


def test_reproduce_from_table_json(tmp_path):
    r = runner.invoke(app, ["reproduce", "liu2021", "--from-table", "-o", str(tmp_path), "--json"])
    assert r.exit_code == 0, r.output
    out = json.loads(r.output)
    assert abs(out["gamma"] - 1.078) < 5e-4
    assert abs(out["regressions"]["A"]["coefficients"]["1"]["coef"] - 3.544) < 1e-3
    for name in ["response_surfaces.png", "regression_vs_table.png", "table4_coding.csv"]:
        assert (tmp_path / name).stat().st_size > 0


def test_reproduce_from_table_text(tmp_path):
    r = runner.invoke(app, ["reproduce", "liu2021", "--from-table", "-o", str(tmp_path)])
    assert r.exit_code == 0, r.output
    assert "eq. 7a" in r.output and "eq. 8b" in r.output
