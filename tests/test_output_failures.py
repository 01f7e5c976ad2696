"""Writing outputs: a file-size limit (or a full disk) names the file and is a failed
computation (exit 1), not an unexpected bug; a file name as long as the file system allows
is written (its temporary name is not longer than the system allows)."""

import os
import resource
import subprocess
import sys

import pytest
from typer.testing import CliRunner

from railseat.cli import app
from railseat.io import atomic_write_text

runner = CliRunner()


def _limit_file_size():
    resource.setrlimit(resource.RLIMIT_FSIZE, (50 * 1024, 50 * 1024))


@pytest.mark.skipif(sys.platform != "linux", reason="RLIMIT_FSIZE semantics of Linux")
def test_a_file_size_limit_names_the_file(tmp_path):
    out = tmp_path / "big.nc"
    r = subprocess.run([sys.executable, "-m", "railseat.cli", "simulate", "-o", str(out)],
                       capture_output=True, text=True, preexec_fn=_limit_file_size,
                       env={**os.environ, "RAILSEAT_DEBUG": ""}, timeout=600)
    assert r.returncode == 1, r.stderr
    last = r.stderr.strip().splitlines()[-1]
    assert last.startswith(f"error: writing {out}: the file-size limit")
    assert "unexpected" not in r.stderr and "Traceback" not in r.stderr
    assert not out.exists()
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]  # no temporary


def test_a_long_file_name_the_system_allows_is_written(tmp_path):
    name = "r" * 251 + ".csv"  # 255 bytes: the longest name the file system takes
    p = atomic_write_text(tmp_path / name, "x\n")
    assert p.read_text() == "x\n"
    r = runner.invoke(app, ["rsl", "liu2021", "--static-wheel-loads", "-o",
                            str(tmp_path / ("h" * 251 + ".csv"))])
    assert r.exit_code == 0, r.output
