"""Output linear in length: a moving window that holds fewer fastenings than are stored
writes, each stored step, only the band of stored fastenings it holds (the others are at
rest, exactly zero), and the file stores only the chunks that band enters.

References: the same run stored the full width (every stored fastening every step, as
before the band), element by element; a hand-built array for the band's own operations."""

import numpy as np
import pytest

from railseat.io import BandedArray, write_netcdf
from railseat.simulation import RunConfig, prepare_run, result_summary, simulate_arrays


def _full(band_data, first, n):
    out = np.zeros((band_data.shape[0], n))
    for r, f in enumerate(first):
        out[r, f:f + band_data.shape[1]] = band_data[r]
    return out


@pytest.mark.parametrize("sort", [True, False])
def test_banded_array_reads_as_the_full_array(sort):
    rng = np.random.default_rng(5)
    data = -rng.random((60, 4))  # negative: a column's zeros outside its band count
    first = rng.integers(0, 7, 60)
    if sort:
        first = np.sort(first)
    b = BandedArray(data, first, 10)
    full = _full(data, first, 10)
    np.testing.assert_array_equal(np.asarray(b), full)
    np.testing.assert_array_equal(b.rows(13, 41), full[13:41])
    np.testing.assert_array_equal(b.column_max(), full.max(axis=0))
    np.testing.assert_array_equal(b[:, 3], full[:, 3])
    assert b.shape == (60, 10) and b.ndim == 2
    with pytest.raises(ValueError, match="within 10 columns"):
        BandedArray(data, first + 7, 10)


def test_a_window_storing_more_fastenings_than_it_holds_gives_the_same_run():
    """300 fastenings stored, the window holds under a third of them: the band the kernel
    writes equals, to the bit, the full-width history it writes when given every column
    (what it stored before), and rows are zero outside the band."""
    cfg = RunConfig(n_measured=300, irregularity=())
    run = prepare_run(cfg)
    m = run.stored.size
    assert run.system.band_width < m / 2
    band = run.output_arrays()
    assert band["F"].shape[1] == run.system.band_width
    n = run.n_steps  # the whole run: the band moves through every stored fastening
    full = {"F": np.zeros((n, m)), "wr": np.zeros((n, m)), "P": np.zeros((n, 4)),
            "zv": np.zeros((n, run.system.u_v.size)), "eta": np.zeros((n, 4))}
    for out in (band, full):
        run.system.set_state(*run.state0)
        run.system.run(n, 1, out, 0)
    assert band["first"][0] == 0 and band["first"][-1] == m - band["F"].shape[1]
    for key in ("F", "wr"):
        np.testing.assert_array_equal(np.asarray(BandedArray(band[key], band["first"], m)),
                                      full[key])
    for key in ("P", "zv", "eta"):
        np.testing.assert_array_equal(band[key], full[key])
    assert np.abs(full["F"]).max() > 1e3  # a real load, not zeros compared with zeros


@pytest.fixture(scope="module")
def long_run():
    return simulate_arrays(RunConfig(n_measured=200, irregularity=()))


def test_the_result_and_its_summary_read_the_band(long_run):
    F = long_run.values("fastening_force")
    assert isinstance(F, BandedArray)
    full = np.asarray(F)
    zone = long_run.values("in_zone")
    s = result_summary(long_run)
    assert s["peak_fastening_force_N"] == full[:, zone].max()
    ds = long_run.to_xarray()
    np.testing.assert_array_equal(ds["fastening_force"].values, full)


def test_the_file_stores_the_band_and_reads_back_full(long_run, tmp_path):
    """Read back by xarray (h5netcdf) and by the netCDF-C library: the full arrays,
    zeros outside the band, no fill value masking anything; the file far smaller than the
    full arrays."""
    import netCDF4
    import xarray as xr

    path = write_netcdf(long_run, tmp_path / "band.nc")
    F = np.asarray(long_run.values("fastening_force"))
    wr = np.asarray(long_run.values("rail_displacement"))
    with xr.open_dataset(path) as ds:
        np.testing.assert_array_equal(ds["fastening_force"].values, F)
        np.testing.assert_array_equal(ds["rail_displacement"].values, wr)
        np.testing.assert_array_equal(ds["wheel_rail_force"].values,
                                      long_run.values("wheel_rail_force"))
    with netCDF4.Dataset(path) as nc:
        got = nc["fastening_force"][:]
        assert not np.ma.is_masked(got)
        np.testing.assert_array_equal(np.asarray(got), F)
    # the band's bytes, and the part of the chunks it enters beyond it (≈ 35 % here)
    band_bytes = 2 * long_run.values("fastening_force").data.nbytes
    assert path.stat().st_size < 1.5 * band_bytes + 1e6
    assert path.stat().st_size < 0.7 * (F.nbytes + wr.nbytes)
