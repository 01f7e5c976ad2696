"""No silent wrong answer: every class of bad input and fault gives a named error.

Each case runs the command as a user would (typer's runner on the real ``app``; a few
through the installed entry point in a subprocess) and checks the exit status (2: input,
1: runtime), that the message names the problem in plain text, that no Python traceback is
printed and that no output file is left behind.
"""

import json
import os
import subprocess
import sys

import numpy as np
import pytest
from typer.testing import CliRunner

from railseat.cli import app

runner = CliRunner()


def _err(r) -> str:
    return r.stderr if r.stderr_bytes is not None else r.output


def _refused(args, match, code=2):
    r = runner.invoke(app, args)
    err = _err(r)
    assert r.exit_code == code, (r.exit_code, r.output)
    assert "Traceback" not in r.output + err
    assert match in err, err
    assert err.startswith("error: "), err
    return err


@pytest.fixture
def files(tmp_path):
    d = {}

    def put(name, content):
        p = tmp_path / name
        p.write_bytes(content if isinstance(content, bytes) else content.encode())
        d[name] = str(p)
        return str(p)

    put("binary.toml", b"\x00\x01\x02binary")
    put("empty.toml", b"")
    put("latin1.toml", "vehicle = 'k\u00f6ln'".encode("latin-1"))
    put("bool.toml", "speed = true\n")
    put("fast.toml", 'speed = "500 m/s"\n')
    put("dtneg.toml", "dt = -1\n")
    put("list.toml", "speed = [1, 2]\n")
    put("nan.toml", 'speed = "nan"\n')
    put("kf25.toml", "track_overrides = { fastening = { stiffness = 25 } }\n")
    put("typo.toml", "sped = 80\n")
    put("notrack.toml", 'track = "nope.toml"\n')
    put("foreign.nc", b"\x89HDF\r\n\x1a\n" + b"\x00" * 64)
    put("text.nc", "hello\n")
    put("model.json", '{"a": 1}')
    put("bad.json", "not json")
    d["dir"] = str(tmp_path)
    return d


@pytest.mark.parametrize("name, match", [
    ("binary.toml", "a binary file, not text"),
    ("empty.toml", "the file is empty"),
    ("latin1.toml", "not UTF-8"),
    ("bool.toml", "speed: expected a number or a 'number unit' string, got bool True"),
    ("fast.toml", "speed = 500 m/s is outside the plausible range 0.1–540 km/h; "
                  "did you mean 500 km/h?"),
    ("dtneg.toml", "dt = -1 s is outside the plausible range"),
    ("list.toml", "speed: expected a number or a 'number unit' string, got list"),
    ("nan.toml", "speed: 'nan' is not a finite number"),
    ("kf25.toml", "fastening.stiffness = 25 N/m is outside the plausible range 1–1000 MN/m; "
                  "did you mean 25 MN/m?"),
    ("typo.toml", "sped: unknown key"),
    ("notrack.toml", "nope.toml: no such file"),
])
def test_bad_run_files(files, tmp_path, name, match):
    out = tmp_path / "run.nc"
    err = _refused(["simulate", files[name], "-o", str(out)], match)
    assert name in err or "nope.toml" in err  # the file is named
    assert not out.exists()


@pytest.mark.parametrize("output, match", [
    ("run.xlsx", "unknown format '.xlsx'"),
    ("nodir/run.nc", "does not exist"),
    ("sub.nc", "is a folder"),
    ("dev.nc", "not a regular file"),
])
def test_outputs_are_checked_before_work(tmp_path, output, match):
    (tmp_path / "sub.nc").mkdir()
    os.symlink("/dev/null", tmp_path / "dev.nc")
    _refused(["simulate", "-o", str(tmp_path / output)], match)
    assert os.path.islink(tmp_path / "dev.nc")  # the device link is not replaced


@pytest.mark.parametrize("name, match", [
    ("foreign.nc", "cannot be read, damaged or truncated"),
    ("text.nc", "not a netCDF-4 file"),
    ("missing.nc", "no such file"),
])
def test_bad_results_for_lsr(files, tmp_path, name, match):
    _refused(["lsr", files.get(name, str(tmp_path / name))], match)


def test_foreign_netcdf_is_refused(tmp_path):
    import xarray as xr

    p = tmp_path / "other.nc"
    xr.Dataset({"x": ("t", np.arange(3.0))}).to_netcdf(p, engine="h5netcdf")
    _refused(["lsr", str(p)], "a netCDF file that railseat did not write")


@pytest.mark.parametrize("args, match", [
    (["--factor", "speed=100 km/h"], "does not use ['speed']"),
    (["--factor", "spede=80"], "does not use ['spede']"),
    (["--fastening-stiffness", "25"], "25 N/m is outside the plausible range 1–1000 MN/m; "
                                      "did you mean 25 MN/m?"),
    (["--fastening-stiffness", "abc"], "cannot read a number and a unit from 'abc'"),
    (["--fastening-stiffness", "25 MPa"], "is a pressure, but this field is a stiffness"),
    (["--fastening-spacing", "600"], "600 m is outside the plausible range 0.3–1.2 m; "
                                     "did you mean 600 mm?"),
    (["--axle-load", "16"], "axle_load = 16 kg is outside the plausible range 1–50 t; "
                            "did you mean 16 t?"),
    (["--dynamic-factor", "0.5"], "dynamic_factor must be a number in 1…5"),
])
def test_predict_refuses_bad_and_unused_options(args, match):
    _refused(["predict", "liu2021", *args], match)


def test_predict_units_by_value():
    # "40.73 MN/m", "40730 kN/m" and the bare SI 40.73e6 are one and the same input
    outs = []
    for kf in ("40.73 MN/m", "40730 kN/m", "40.73e6"):
        r = runner.invoke(app, ["predict", "liu2021", "--fastening-stiffness", kf,
                                "--fastening-spacing", "600 mm", "--axle-load", "148 kN",
                                "--json"])
        assert r.exit_code == 0, r.output
        outs.append(json.loads(r.stdout))
    assert outs[0]["A"] == outs[1]["A"] == outs[2]["A"]
    assert outs[0]["factors"]["fastening_stiffness"]["value"] == pytest.approx(40.73)
    # an axle load given as a force is its weight: 148 kN = 148e3/9.81 kg, wheel load 74 kN
    assert outs[0]["wheel_load_N"] == pytest.approx(74e3)
    r = runner.invoke(app, ["predict", "liu2021", "--axle-load", "15.087 t", "--json"])
    assert json.loads(r.stdout)["wheel_load_N"] == pytest.approx(15087 * 9.81 / 2)


@pytest.mark.parametrize("name, match", [
    ("model.json", "not a railseat prediction model"),
    ("bad.json", "not valid JSON"),
])
def test_bad_prediction_models(files, name, match):
    _refused(["predict", files[name]], match)


def test_rsl_checks_dt_speed_and_wheel_loads(files, tmp_path):
    out = tmp_path / "r.csv"
    _refused(["rsl", "liu2021", "--static-wheel-loads", "--dt", "10", "-o", str(out)],
             "dt = 10 s: the history must sample the passage of a wheel over one fastening "
             "spacing")
    _refused(["rsl", "liu2021", "--speed", "-5 km/h", "-o", str(out)],
             "outside the plausible range")
    _refused(["rsl", "liu2021", "-o", str(tmp_path / "r.xlsx")], "unknown format '.xlsx'")
    _refused(["rsl", "liu2021", "--wheel-loads", files["text.nc"], "-o", str(out)],
             "not a netCDF-4 file")
    assert not out.exists()


def test_rsl_wheel_loads_must_match_the_run(tmp_path):
    from railseat.simulation import RunConfig, simulate, write_netcdf

    sim = tmp_path / "sim.nc"
    write_netcdf(simulate(RunConfig(n_measured=1, irregularity=(), speed="60 km/h")), sim)
    out = tmp_path / "r.csv"
    _refused(["rsl", "liu2021", "--wheel-loads", str(sim), "--speed", "80 km/h", "-o",
              str(out)], "differs from the speed of the --wheel-loads run")
    _refused(["rsl", "liu2021", "--wheel-loads", str(sim), "--fastening-spacing", "0.55 m",
              "-o", str(out)], "differs from the spacing of the --wheel-loads run")
    _refused(["rsl", "liu2021", "--wheel-loads", str(sim), "--fastening-stiffness", "30 MN/m",
              "-o", str(out)], "differs from the track of the --wheel-loads run")
    r = runner.invoke(app, ["rsl", "liu2021", "--wheel-loads", str(sim), "-o", str(out),
                            "--json"])
    assert r.exit_code == 0, r.output
    assert json.loads(r.stdout)["speed_m_per_s"] == pytest.approx(60 / 3.6)


def test_messages_are_plain_text(tmp_path):
    # rich markup would eat "[m/s]" and crash on a file name with brackets
    p = tmp_path / "run[1].toml"
    p.write_text('speed = "80 MPa"\n', encoding="utf-8")
    err = _refused(["simulate", str(p), "-o", str(tmp_path / "o.nc")], "is a pressure")
    assert "run[1].toml" in err


def test_static_and_reproduce_options(tmp_path):
    _refused(["static", "--position", "abc"], "cannot read a number")
    _refused(["static", "--position", "1e9"], "more than 10 fastening spacings")
    # a bare speed on the command line: both readings, no guess
    _refused(["reproduce", "verification", "--speed", "200", "-o", str(tmp_path)],
             "--speed 200: give the speed with its unit — '200 km/h' (55.56 m/s) or "
             "'200 m/s' (720 km/h)?")
    _refused(["reproduce", "verification", "--speed", "200 m/s", "-o", str(tmp_path)],
             "200 m/s is outside the plausible range 0.1–540 km/h; did you mean 200 km/h?")


def test_real_entry_point_exit_codes(files, tmp_path):
    # the installed command, not the test runner: input error 2, one line, no traceback
    env = {**os.environ, "RAILSEAT_DEBUG": ""}
    r = subprocess.run([sys.executable, "-m", "railseat.cli", "simulate", files["fast.toml"],
                        "-o", str(tmp_path / "o.nc")], capture_output=True, text=True,
                       env=env, timeout=120)
    assert r.returncode == 2
    assert "Traceback" not in r.stderr
    assert r.stderr.count("\n") == 1 and "did you mean 500 km/h" in r.stderr


def test_bench_does_not_hang_when_its_child_dies():
    from railseat.bench import run_case
    from railseat.errors import RuntimeFailure

    # an invalid case makes the child process raise and end before it reports
    with pytest.raises(RuntimeFailure, match="process ended with exit code 1"):
        run_case({"speed": "-1 km/h"}, timeout=120)


def test_executor_options_conflict(tmp_path):
    _refused(["sensitivity", "--workers", "2", "--dask-local", "2", "-o", str(tmp_path)],
             "give one of --workers, --dask-local, --scheduler")
    _refused(["design", "--workers", "0", "-o", str(tmp_path)], "must be 1…1024")


def test_copies_and_study_changes_are_validated_again():
    from railseat.simulation import RunConfig
    from railseat.study import parameters as P

    cfg = RunConfig(n_measured=1)
    with pytest.raises(ValueError, match="speed = 500 m/s is outside the plausible range"):
        cfg.model_copy(update={"speed": 500.0})
    with pytest.raises(ValueError, match="dt = -1 s is outside the plausible range"):
        cfg.replace(dt=-1)
    with pytest.raises(ValueError, match="speed = 500 m/s is outside"):
        P.apply(cfg, "speed", 500.0)
    with pytest.raises(ValueError, match="fastening_spacing = 3 m is outside"):
        P.apply(cfg, "fastening_spacing", 3.0)
    assert P.apply(cfg, "speed", "100 km/h").speed == pytest.approx(100 / 3.6)


def test_usage_errors_are_plain_text():
    r = runner.invoke(app, ["simulate", "--bogus"])
    assert r.exit_code == 2
    assert "No such option: --bogus" in r.stderr and "╭" not in r.stderr


def _fresh_process(code: str) -> subprocess.CompletedProcess:
    """Run ``code`` in a new interpreter (what a module imports is only visible there)."""
    return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          check=True)


def test_netcdf_writer_skips_xarray_dask_probe_and_still_writes_dask_arrays(tmp_path):
    """railseat.io.write_netcdf: without dask.distributed in use, the write does not import
    it (xarray's scheduler probe is what made a process's first write slow); the file reads
    back equal; a dask-backed dataset is written by xarray as before, and so is one written
    while a distributed client exists (the probe is not blocked then)."""
    code = (
        "import sys, numpy as np, xarray as xr\n"
        "from railseat.io import write_netcdf\n"
        "ds = xr.Dataset({'a': (('t',), np.arange(5.0))})\n"
        f"write_netcdf(ds, {str(tmp_path / 'a.nc')!r})\n"
        "print('distributed' in sys.modules, 'dask.distributed' in sys.modules)\n")
    r = _fresh_process(code)
    assert r.stdout.split() == ["False", "False"]
    import numpy as np
    import xarray as xr

    with xr.open_dataset(tmp_path / "a.nc", engine="h5netcdf") as back:
        np.testing.assert_array_equal(back.a.values, np.arange(5.0))
    pytest.importorskip("dask")
    from railseat.io import write_netcdf

    lazy = xr.Dataset({"b": (("t",), np.arange(6.0))}).chunk({"t": 2})
    write_netcdf(lazy, tmp_path / "b.nc")
    import dask.distributed  # noqa: F401  (now imported: the write is xarray's own)

    write_netcdf(lazy, tmp_path / "c.nc")
    with xr.open_dataset(tmp_path / "c.nc", engine="h5netcdf") as back:
        np.testing.assert_array_equal(back.b.values, np.arange(6.0))
    with xr.open_dataset(tmp_path / "b.nc", engine="h5netcdf") as back:
        np.testing.assert_array_equal(back.b.values, np.arange(6.0))


def test_a_simulation_result_is_built_without_importing_dask():
    """simulate() builds its Dataset from numpy arrays on xarray's fast path: xarray's own
    conversion would ask of every array whether it is a dask array and import dask.array
    to find out, and of every dimension coordinate whether it is a dask collection,
    importing dask (a cost of the first run of every process, e.g. each study worker). The
    result is the same Dataset as one built the ordinary way, indexes included."""
    pytest.importorskip("dask")  # without dask there is nothing to avoid
    code = (
        "import sys\n"
        "from railseat.simulation import RunConfig, simulate\n"
        "ds = simulate(RunConfig(n_measured=1, irregularity=()))\n"
        "print('dask' in sys.modules, ds.sizes['dof'], str(ds.dof.values[0]))\n")
    r = _fresh_process(code)
    dask_imported, n_dof, first = r.stdout.split()
    assert dask_imported == "False" and n_dof == "10" and first
    import numpy as np
    import xarray as xr

    from railseat.simulation import RunConfig, simulate

    ds = simulate(RunConfig(n_measured=1, irregularity=()))
    plain = xr.Dataset({k: (v.dims, np.asarray(v.values), v.attrs)
                        for k, v in ds.data_vars.items()},
                       coords={k: (v.dims, np.asarray(v.values), v.attrs)
                               for k, v in ds.coords.items()}, attrs=ds.attrs)
    assert ds.identical(plain)
    for name, index in plain.xindexes.items():
        assert ds.xindexes[name].equals(index), name
        assert ds.indexes[name].dtype == plain.indexes[name].dtype, name
    # a dimension coordinate of another kind (dates) takes xarray's own way
    from railseat.io import ArrayDataset

    days = np.array(["2026-12-14", "2026-12-15"], dtype="datetime64[ns]")
    other = ArrayDataset(data_vars={"f": ("t", np.array([1.0, 2.0]), {})},
                         coords={"t": ("t", days, {})}, attrs={}).to_xarray()
    assert other.identical(xr.Dataset({"f": ("t", [1.0, 2.0])}, coords={"t": days}))
    assert other.indexes["t"].dtype == days.dtype


def test_netcdf_writer_answers_xarrays_dask_array_probe_only_while_no_dask_array_can_exist(
        tmp_path):
    """A result with text (the vehicle DOF names) makes xarray ask whether dask.array is
    there; while dask.array was never imported no dask array can exist, so the writer
    answers no for the write instead of importing it (0.45 s) — and forgets the answer:
    dask arrays made afterwards in the same process are still recognised and written."""
    a, b = tmp_path / "a.nc", tmp_path / "b.nc"
    code = (
        "import sys, numpy as np, xarray as xr\n"
        "from railseat.io import write_netcdf\n"
        "V = lambda d, x: xr.Variable(d, x, fastpath=True)  # no probe while building\n"
        "ds = xr.Dataset({'v': V(('dof',), np.arange(3.0))},\n"
        "                coords={'dof': V(('dof',), np.array(['bounce', 'pitch', 'roll']))})\n"
        "assert 'dask.array' not in sys.modules\n"
        f"write_netcdf(ds, {str(a)!r})\n"
        "print('dask.array' in sys.modules)\n"
        "import dask.array as da\n"
        "from xarray.namedarray.pycompat import array_type\n"
        "lazy = ds.chunk({'dof': 2})\n"
        "print(isinstance(lazy.v.data, array_type('dask')) and len(array_type('dask')) > 0)\n"
        f"write_netcdf(lazy, {str(b)!r})\n")
    r = _fresh_process(code)
    assert r.stdout.split() == ["False", "True"]
    import numpy as np
    import xarray as xr

    for p in (a, b):
        with xr.open_dataset(p, engine="h5netcdf") as back:
            np.testing.assert_array_equal(back.v.values, np.arange(3.0))
            assert list(back.dof.values) == ["bounce", "pitch", "roll"]


def test_railseat_simulate_never_imports_dask_array(tmp_path):
    """The whole `railseat simulate` (run, summary, netCDF write) in a fresh process without
    importing dask.array (0.45 s of its start-up): the result and the summary from numpy
    arrays, the writer's probe answered while no dask array can exist."""
    out = tmp_path / "run.nc"
    code = (
        "import sys\n"
        "from typer.testing import CliRunner\n"
        "from railseat.cli import app\n"
        f"r = CliRunner().invoke(app, ['simulate', '-o', {str(out)!r}, '--json'])\n"
        "assert r.exit_code == 0, r.output\n"
        "print('dask.array' in sys.modules)\n")
    r = _fresh_process(code)
    assert r.stdout.split()[-1] == "False"
    from railseat.io import open_result

    assert open_result(out).sizes["dof"] == 10
    # nor does a study worker's run (simulate, LSR, summary, write)
    code = (
        "import sys\n"
        "from railseat.simulation import RunConfig\n"
        "from railseat.study.runner import _run_one\n"
        "cfg = RunConfig(n_measured=2, irregularity=()).model_dump_json()\n"
        f"res = _run_one(cfg, {str(tmp_path / 'w.nc')!r}, 'bogie-half')\n"
        "print('dask.array' in sys.modules, res['peak_fastening_force_N'] > 0)\n")
    r = _fresh_process(code)
    assert r.stdout.split() == ["False", "True"]


def test_railseat_simulate_imports_no_xarray_scipy_or_numba(tmp_path):
    """`railseat simulate` writes its result without xarray and pandas, assembles and
    factorises without scipy (sparse or linalg) and runs the compiled kernel without numba
    (together about 1.1 s of its start-up before 0.5), and without numpy.ma (numpy 2.4's
    np.unique and np.setdiff1d import it on their first call: ≈ 20 ms); the file it writes
    is a complete result (open_result)."""
    from railseat import kernel

    kernel.entry_points()  # the compiled kernel, built here on a first run
    out = tmp_path / "run.nc"
    code = (
        "import sys\n"
        "from railseat.cli import main\n"
        f"sys.argv = ['railseat', 'simulate', '-o', {str(out)!r}, '--json']\n"
        "try:\n"
        "    main()\n"
        "except SystemExit as e:\n"
        "    assert not e.code, e.code\n"
        "print(*[m in sys.modules for m in ('xarray', 'pandas', 'scipy', 'numba', "
        "'numpy.ma')])\n")
    r = _fresh_process(code)
    assert r.stdout.split()[-5:] == ["False"] * 5, r.stdout[-300:]
    from railseat.io import open_result

    ds = open_result(out)
    assert ds.sizes["wheel"] == 4 and float(ds.fastening_force.max()) > 0


def _h5_layout(path) -> dict:
    """Every variable's dtype, fill value and attributes as h5py sees them (the object
    references of the dimension scales left out), and the global attributes."""
    import h5py
    import numpy as np

    out = {}
    with h5py.File(path, "r") as f:
        out["/"] = {k: repr(v) for k, v in f.attrs.items() if k != "_NCProperties"}
        for name, v in f.items():
            attrs = {k: repr(a) for k, a in v.attrs.items()
                     if k not in ("DIMENSION_LIST", "REFERENCE_LIST", "_Netcdf4Dimid",
                                  "_Netcdf4Coordinates")}
            fill = v.fillvalue
            fill = "nan" if isinstance(fill, float) and np.isnan(fill) else repr(fill)
            out[name] = (str(v.dtype), v.shape, fill, attrs)
    return out


def _h5_scales(path) -> dict:
    """netCDF-4's dimension bookkeeping in HDF5, object references resolved to names: each
    dataset's dimension id and coordinate ids, its scale class and name, the scales
    attached to each of its dimensions and the (dataset, dimension) pairs a scale is
    attached to; the file's creation-order tracking and order of datasets."""
    import h5py
    import numpy as np

    out = {}
    with h5py.File(path, "r") as f:
        out["/"] = (f.id.get_create_plist().get_link_creation_order(), list(f))
        for name, v in f.items():
            a = v.attrs
            dims = [[f[r].name for r in a["DIMENSION_LIST"][k]]
                    for k in range(v.ndim)] if "DIMENSION_LIST" in a else None
            refs = sorted((f[r].name, int(k)) for r, k in a["REFERENCE_LIST"]) \
                if "REFERENCE_LIST" in a else None
            out[name] = {
                "dimid": int(a["_Netcdf4Dimid"]) if "_Netcdf4Dimid" in a else None,
                "coordinates": np.asarray(a["_Netcdf4Coordinates"]).tolist()
                if "_Netcdf4Coordinates" in a else None,
                "class": a.get("CLASS"), "name": a.get("NAME"), "dims": dims, "refs": refs,
                "attribute order": [k for k in a if k not in (
                    "DIMENSION_LIST", "REFERENCE_LIST", "CLASS", "NAME", "_Netcdf4Dimid",
                    "_Netcdf4Coordinates")],
                "creation order": v.id.get_create_plist().get_attr_creation_order()}
    return out


def _netcdf_c_view(path) -> dict:
    """The file as the netCDF-C library reads it (netCDF4-python): dimensions, variables
    (in order, with dimensions, type, attributes in order and data) and global attributes
    — what a user's Fortran, C or MATLAB tool sees."""
    import netCDF4
    import numpy as np

    with netCDF4.Dataset(path) as f:
        f.set_auto_mask(False)
        return {
            "format": f.data_model,
            "dimensions": [(d, len(v)) for d, v in f.dimensions.items()],
            "variables": [(n, v.dimensions, str(v.dtype),
                           [(k, repr(v.getncattr(k))) for k in v.ncattrs()],
                           repr(np.asarray(v[...]).tolist()))
                          for n, v in f.variables.items()],
            "attributes": [(k, repr(f.getncattr(k))) for k in f.ncattrs()],
        }


def test_an_array_dataset_is_written_as_xarray_writes_its_dataset(tmp_path):
    """railseat.io.write_netcdf of an ArrayDataset (no xarray: what `railseat simulate`
    writes) gives the file that xarray writes of the same Dataset: the same variables,
    types, fill values and attributes (floats with NaN _FillValue, a bool as int8 with
    dtype = "bool", text as variable-length strings, each variable's `coordinates`, an
    unattached coordinate in the global one), and both read back identical — for a
    synthetic dataset with every kind and for a simulation result; read_arrays reads either
    file back (without xarray) as the same Dataset."""
    import numpy as np
    import xarray as xr

    from railseat.errors import InputError
    from railseat.io import ArrayDataset, open_result, read_arrays, write_netcdf
    from railseat.simulation import RunConfig, simulate_arrays

    synthetic = ArrayDataset(
        data_vars={"f": (("t", "k"), np.arange(6.0).reshape(3, 2), {"units": "N"}),
                   "i": ("k", np.array([3, 4]), {}),
                   "flag": ("t", np.array([True, False, True]), {"long_name": "a flag"})},
        coords={"t": ("t", np.array([0.1, 0.2, 0.3]), {"units": "s"}),
                "k": ("k", np.array(["left", "right"]), {}),
                "kx": ("k", np.array([1.5, 2.5]), {"units": "m"}),
                "in": ("k", np.array([True, False]), {}),
                "lonely": ("z", np.array([7, 8, 9]), {})},
        attrs={"title": "test", "n": 3, "x": 0.5, "text": "é ü"})
    result = simulate_arrays(RunConfig(n_measured=3, irregularity=()))
    try:
        import netCDF4
    except ImportError:  # pragma: no cover - in the dev install
        netCDF4 = None
    for k, arrays in enumerate((synthetic, result)):
        direct, via = tmp_path / f"direct{k}.nc", tmp_path / f"via{k}.nc"
        write_netcdf(arrays, direct)
        write_netcdf(arrays.to_xarray(), via)
        assert _h5_layout(direct) == _h5_layout(via)
        assert _h5_scales(direct) == _h5_scales(via)
        if netCDF4 is not None:  # and as netCDF-C reads them
            assert _netcdf_c_view(direct) == _netcdf_c_view(via)
        with xr.open_dataset(direct, engine="h5netcdf") as a, \
                xr.open_dataset(via, engine="h5netcdf") as b:
            xr.testing.assert_identical(a.load(), b.load())
            # and read back without xarray (read_arrays), the same Dataset
            xr.testing.assert_identical(read_arrays(direct).to_xarray(), b)
    ds = open_result(tmp_path / "direct1.nc")
    xr.testing.assert_identical(ds, open_result(tmp_path / "via1.nc"))
    part = read_arrays(tmp_path / "direct1.nc", ["fastening_force"])
    assert list(part.data_vars) == ["fastening_force"]
    assert set(part.coords) == {"time", "fastening", "fastening_x", "in_zone"}
    np.testing.assert_array_equal(part.values("in_zone"), ds.in_zone.values)
    assert part.values("in_zone").dtype == bool
    with pytest.raises(InputError, match=r"direct1.nc: no variable\(s\) \['rail_seat_load'\]"):
        read_arrays(tmp_path / "direct1.nc", ["rail_seat_load"])


def test_a_study_worker_starts_without_the_regression_modules():
    """A study's pool worker unpickles its task from railseat.study.runner: that must not
    import the package's regression (scipy.special) and designs (about a second
    of every worker's start-up); the package's names still resolve on use."""
    code = (
        "import sys\n"
        "from railseat.study.runner import warm_worker\n"
        "print(*[m in sys.modules for m in ('scipy.stats', 'statsmodels', "
        "'railseat.study.regression', 'railseat.study.design')])\n"
        "import railseat.study as st\n"
        "print(st.fit_response_surface.__module__, st.Factor.__module__, "
        "sorted(st.__all__) == st.__all__)\n")
    r = _fresh_process(code)
    first, second = r.stdout.splitlines()[-2:]
    assert first.split() == ["False"] * 4, first
    assert second.split() == ["railseat.study.regression", "railseat.study.design", "True"]
    import railseat.study as st

    with pytest.raises(AttributeError, match="no attribute 'nonsense'"):
        st.nonsense  # noqa: B018


def test_a_regression_imports_neither_statsmodels_nor_scipy_stats():
    """The response surface's least squares and its p-values need numpy and scipy.special
    only (statsmodels and scipy.stats: ≈ 1.2 s of a study's serial tail)."""
    code = (
        "import sys\n"
        "import numpy as np\n"
        "from railseat.study import Factor, fit_response_surface, orthogonal_design\n"
        "d = orthogonal_design([Factor('x1', 'm', 8, 12), Factor('x2', 's', 0.5, 1.5)], "
        "center_runs=2)\n"
        "e = np.zeros(d.n_runs)\n"
        "e[-1] = 0.1  # the two centre runs differ: a pure error, an F test\n"
        "s = fit_response_surface(d, d.coded[:, 0] + d.coded[:, 1] ** 2 + e)\n"
        "print(s.lack_of_fit['p'] > 0, *[m in sys.modules for m in ('scipy.stats', "
        "'statsmodels')])\n")
    r = _fresh_process(code)
    assert r.stdout.split()[-3:] == ["True", "False", "False"], r.stdout + r.stderr


def test_a_study_worker_runs_without_xarray_and_pandas(tmp_path):
    """A worker's warm-up and runs (simulate, extract and fit the LSR curve, write the
    result) work on the run's numpy arrays: no xarray, pandas or dask is imported there
    (≈ 0.4 s of every worker's start-up); the summary is the one of the xarray result."""
    from railseat.simulation import RunConfig

    cfg = RunConfig(n_measured=2, margin=4.0, irregularity=(), dt=5e-4)
    out = tmp_path / "run.nc"
    code = (
        "import sys, json\n"
        "from railseat.study.runner import _run_one, warm_worker\n"
        "warm_worker()\n"
        f"r = _run_one({cfg.model_dump_json()!r}, {str(out)!r}, 'bogie-half')\n"
        "print(*[m in sys.modules for m in ('xarray', 'pandas', 'dask')])\n"
        "print(json.dumps({k: r[k] for k in ('fit_A', 'fit_B', 'peak_fastening_force_N')}))\n")
    r = _fresh_process(code)
    flags, summary = r.stdout.splitlines()[-2:]
    assert flags.split() == ["False"] * 3, flags
    from railseat.io import open_result
    from railseat.lsr.extract import extract_lsr

    ds = open_result(out)
    curve = extract_lsr(ds, method="bogie-half")
    got = json.loads(summary)
    assert got["fit_A"] == curve.fit.A and got["fit_B"] == curve.fit.B
    assert got["peak_fastening_force_N"] == float(
        ds.fastening_force.values[:, ds.in_zone.values].max())


def _no_thread_variables() -> dict:
    import os

    from railseat.threads import THREAD_VARIABLES

    return {k: v for k, v in os.environ.items() if k not in THREAD_VARIABLES}


def test_the_command_line_runs_one_blas_thread_unless_the_user_says_otherwise():
    """railseat's matrices are small: a threaded BLAS only spins (railseat.threads). The
    command line sets one thread for the BLAS already loaded (numpy's) and, through the
    environment, for those loaded later and for its worker processes; a user's own
    setting is kept."""
    code = (
        "import os, sys\n"
        "import numpy\n"
        "from threadpoolctl import threadpool_info\n"
        "from railseat.cli import main\n"
        "sys.argv = ['railseat', 'kernel', '--json']\n"
        "try:\n"
        "    main()\n"
        "except SystemExit as e:\n"
        "    assert not e.code, e.code\n"
        "blas = {i['num_threads'] for i in threadpool_info() if i['user_api'] == 'blas'}\n"
        "print(os.environ.get('OPENBLAS_NUM_THREADS'), os.environ.get('OMP_NUM_THREADS'),\n"
        "      *sorted(blas))\n")
    env = _no_thread_variables()
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                       check=True, env=env)
    assert r.stdout.split()[-3:] == ["1", "1", "1"], r.stdout[-300:]
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                       check=True, env={**env, "OPENBLAS_NUM_THREADS": "2"})
    assert r.stdout.split()[-3:-1] == ["2", "None"], r.stdout[-300:]


def test_a_study_worker_runs_one_blas_thread(monkeypatch):
    """The workers of a local pool set one BLAS thread before numpy loads there, also when
    the process that starts them is not the command line (a library user's script)."""
    import os

    from threadpoolctl import threadpool_info

    from railseat.study.runner import executor, warm_worker
    from railseat.threads import THREAD_VARIABLES

    for v in THREAD_VARIABLES:
        monkeypatch.delenv(v, raising=False)
    with executor("local", 1) as ex:
        ex.submit(warm_worker).result()  # numpy, scipy loaded there
        env = ex.submit(os.getenv, "OPENBLAS_NUM_THREADS").result()
        info = ex.submit(threadpool_info).result()
    assert env == "1"
    blas = [i["num_threads"] for i in info if i["user_api"] == "blas"]
    assert blas and set(blas) == {1}, info
    assert "OPENBLAS_NUM_THREADS" not in os.environ  # this process is left as it was


def test_an_attribute_netcdf_has_no_type_for_is_refused_by_name(tmp_path):
    """netCDF has no boolean (nor object) attribute: the writer names the attribute rather
    than writing something netCDF-C cannot read."""
    import numpy as np

    from railseat.io import ArrayDataset, write_netcdf

    bad = ArrayDataset(data_vars={"f": ("t", np.zeros(2), {"checked": True})}, coords={},
                       attrs={})
    with pytest.raises(ValueError, match="attribute 'checked': bool is not a netCDF type"):
        write_netcdf(bad, tmp_path / "bad.nc")
    empty = ArrayDataset(data_vars={"f": ("t", np.zeros(2), {})}, coords={},
                         attrs={"period_m": None})
    with pytest.raises(ValueError, match="attribute 'period_m': NoneType is not a netCDF"):
        write_netcdf(empty, tmp_path / "bad.nc")
    assert not list(tmp_path.iterdir())  # nothing half-written left behind


_ENTRY = (
    "import atexit, os, sys, threading, time\n"
    "class Teardown:\n"
    "    def __del__(self):  # runs in the interpreter's teardown only\n"
    "        os.write(1, b'teardown ran\\n')  # print() may find stdout torn down\n"
    "keep = Teardown()\n"
    "atexit.register(lambda: print('exit handler ran'))\n"
    "sys.argv = ['railseat', *{argv!r}]\n"
    "from railseat.cli import {func}\n"
    "{extra}"
    "{func}()\n")


def _entry(argv, func="entry_point", extra=""):
    # stdout to a pipe is block-buffered, unless PYTHONUNBUFFERED says otherwise
    env = {k: v for k, v in os.environ.items() if k != "PYTHONUNBUFFERED"}
    return subprocess.run([sys.executable, "-c", _ENTRY.format(argv=argv, func=func,
                                                               extra=extra)],
                          capture_output=True, text=True, timeout=300, env=env)


def test_the_railseat_command_skips_only_the_teardown(tmp_path):
    """The console script (cli.entry_point) ends the process without the interpreter's
    teardown, and nothing else is lost: the result file is complete, the piped (so
    buffered) stdout is all there, the exit handlers ran, an error keeps its exit status
    and its message, and a non-daemon thread still running is waited for (the ordinary
    exit). cli.main, the in-process form, is unchanged: its process tears down as usual."""
    from railseat import kernel

    kernel.entry_points()  # the compiled kernel, built here on a first run
    run = tmp_path / "tiny.toml"
    run.write_text("n_measured = 1\nmargin = 3.0\nirregularity = []\nmoving_window = false\n")
    out = tmp_path / "run.nc"
    r = _entry(["simulate", str(run), "-o", str(out), "--json"])
    assert r.returncode == 0, r.stderr[-500:]
    summary = json.loads(r.stdout[r.stdout.index("{"): r.stdout.rindex("}") + 1])
    assert summary["n_steps"] > 0
    assert "exit handler ran" in r.stdout and "teardown ran" not in r.stdout
    from railseat.io import open_result

    ds = open_result(out)
    assert float(ds.fastening_force.max()) > 0
    # an input error: status 2 and its one line, the exit handlers run, still no teardown
    bad = tmp_path / "bad.toml"
    bad.write_text('speed = "500 m/s"\n')
    r = _entry(["simulate", str(bad), "-o", str(tmp_path / "bad.nc")])
    assert r.returncode == 2 and "did you mean 500 km/h" in r.stderr
    assert "exit handler ran" in r.stdout and "teardown ran" not in r.stdout
    # a non-daemon thread alive at the end: the ordinary exit, which waits for it
    thread = ("threading.Thread(target=lambda: (time.sleep(1.0), print('thread done', "
              "flush=True))).start()\n")
    r = _entry(["--version"], extra=thread)
    assert r.returncode == 0 and "thread done" in r.stdout and "railseat" in r.stdout
    assert "teardown ran" in r.stdout
    # the in-process entry: SystemExit out of main, the process's teardown as before
    r = _entry(["--version"], func="main")
    assert r.returncode == 0 and "teardown ran" in r.stdout and "exit handler ran" in r.stdout


@pytest.mark.parametrize("code, status, message", [
    (None, 0, ""), (0, 0, ""), (3, 3, ""), ("stopped here", 1, "stopped here")])
def test_exit_status_is_pythons(code, status, message, capsys):
    """_shell._exit_status (the railseat command's end) gives SystemExit(code) the status
    Python's own exit gives it."""
    from railseat._shell import _exit_status

    assert _exit_status(code) == status
    assert capsys.readouterr().err.strip() == message
