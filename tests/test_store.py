"""The sweep store (optimize.store): chunked Zarr writes, completion markers, crashes, a full disk, CSV export."""

import errno
import os
import shutil
import time

import numpy as np
import pytest
from _tmpfs import tmpfs

from jaxbeam import status as design_status
from optimize import store as st
from optimize.sampling import GridSampler
from optimize.space import DesignSpace, Variable
from optimize.store import SweepStore

VARIABLES = [("span", "m", "semi-span"), ("sweep", "rad", "sweep angle")]
K = 3
OUTPUTS = {
    "frequencies": dict(shape=(K,), dtype="float64", unit="Hz", long_name="natural frequency", dims=("mode",)),
    "status": dict(dtype="int8", unit="", long_name="design status"),
    "invalid_reason": dict(dtype="int32", unit="", long_name="invalid-reason bits"),
    "max_real_part": dict(unit="1/s", long_name="largest real part"),
}
ATTRS = {"spec": {"sampling": {"method": "lhs", "n": 3}, "outputs": ["frequencies"]}, "spec_hash": "c0ffee",
         "versions": {"jaxbeam": "0.0"}}


def _chunk_data(store, i, *, nan_chunk=None):
    """Deterministic random data of chunk ``i`` (seeded by ``i``): samples and every output; some NaN, all
    statuses; ``nan_chunk``: that chunk's frequencies all NaN (Zarr then writes no chunk file)."""
    a, b = store.chunk_bounds(i)
    m = b - a
    rng = np.random.default_rng(1000 + i)
    x = rng.normal(size=(m, len(store.variables))) * 10.0 ** rng.integers(-300, 300, size=(m, 1))
    out = {"frequencies": rng.random((m, K)) * 1e3, "status": rng.integers(0, 3, m).astype(np.int8),
           "invalid_reason": rng.integers(0, 1 << 10, m).astype(np.int32), "max_real_part": rng.normal(size=m)}
    out["max_real_part"][rng.random(m) < 0.2] = np.nan
    if i == nan_chunk:
        out["frequencies"][:] = np.nan
    return x, {k: v for k, v in out.items() if k in store.outputs}


def _expected(store, **kw):
    parts = [_chunk_data(store, i, **kw) for i in range(store.n_chunks)]
    x = np.concatenate([p[0] for p in parts])
    return x, {k: np.concatenate([p[1][k] for p in parts]) for k in parts[0][1]}


def _same_bits(a, b):
    a, b = np.asarray(a), np.asarray(b)
    assert a.shape == b.shape and a.dtype == b.dtype, (a.shape, b.shape, a.dtype, b.dtype)
    if a.dtype.kind == "f":
        return np.array_equal(a.view(np.uint64), b.view(np.uint64))
    return np.array_equal(a, b)


def _check_chunks(store, chunks, **kw):
    """Chunks ``chunks`` read back through xarray bit for bit."""
    ds = store.dataset()
    for i in chunks:
        a, b = store.chunk_bounds(i)
        x, out = _chunk_data(store, i, **kw)
        for j, name in enumerate(store.variables):
            assert _same_bits(ds[name][a:b].values, x[:, j]), (i, name)
        for k, v in out.items():
            assert _same_bits(ds[k][a:b].values, v), (i, k)


def _new(path, n=10 * 64 + 17, chunk=64, **kw):
    return SweepStore.create(path, n_designs=n, chunk=chunk, variables=VARIABLES, outputs=OUTPUTS, attrs=ATTRS, **kw)


def test_round_trip_in_shuffled_order(tmp_path):
    s = _new(tmp_path / "s.zarr")
    assert s.n_chunks == 11 and s.chunk_bounds(10) == (640, 657) and s.chunk_bounds(3) == (192, 256)
    order = np.random.default_rng(0).permutation(s.n_chunks)
    for i in order:
        s.write_chunk(int(i), *_chunk_data(s, int(i), nan_chunk=4))
    assert s.is_complete and s.missing_chunks() == [] and s.completed().all()
    x, out = _expected(s, nan_chunk=4)
    ds = s.dataset()
    assert dict(ds.sizes) == {"design": 657, "mode": K, "chunk": 11}
    assert list(ds.data_vars)[:2] == ["span", "sweep"]
    for j, name in enumerate(s.variables):
        assert _same_bits(ds[name].values, x[:, j])
    for k, v in out.items():
        assert _same_bits(ds[k].values, v), k
    assert np.isnan(ds.frequencies.values[256:320]).all()  # the all-NaN chunk (no file) reads as NaN
    np.testing.assert_array_equal(ds.chunk_completed.values, 1)
    # lazily with Dask too, chunked like the compute
    dd = s.dataset(chunks={})
    assert dd.frequencies.data.chunks[0][:2] == (64, 64) and _same_bits(dd.frequencies.values, out["frequencies"])


def test_incomplete_and_reopen(tmp_path):
    s = _new(tmp_path / "s.zarr")
    assert s.missing_chunks() == list(range(11)) and not s.is_complete
    for i in (0, 3, 10):
        s.write_chunk(i, *_chunk_data(s, i))
    r = SweepStore.open(tmp_path / "s.zarr")
    assert r.missing_chunks() == [1, 2, 4, 5, 6, 7, 8, 9] and not r.is_complete
    np.testing.assert_array_equal(np.flatnonzero(r.completed()), [0, 3, 10])
    ds = r.dataset()
    np.testing.assert_array_equal(ds.chunk_completed.values, r.completed().astype(np.uint8))
    assert np.isnan(ds.span[64:192].values).all() and (ds.status[64:192].values == -1).all()  # not computed yet
    _check_chunks(r, [0, 3, 10])
    for i in r.missing_chunks():
        r.write_chunk(i, *_chunk_data(r, i))
    assert SweepStore.open(tmp_path / "s.zarr", read_only=True).is_complete
    _check_chunks(r, range(11))
    with pytest.raises(FileExistsError, match="already exists"):
        _new(tmp_path / "s.zarr")


def test_attrs_units_and_metadata(tmp_path):
    s = _new(tmp_path / "s.zarr")
    r = SweepStore.open(tmp_path / "s.zarr")
    assert r.spec_hash == "c0ffee"
    a = r.attrs
    for k, v in ATTRS.items():
        assert a[k] == v
    assert (a["n_designs"], a["chunk"], a["n_chunks"]) == (657, 64, 11)
    assert r.variables == ("span", "sweep") and list(r.outputs) == list(OUTPUTS)
    assert r.outputs["frequencies"]["dims"] == ("mode",) and r.outputs["status"]["dtype"] == "int8"
    ds = s.dataset()
    assert ds.attrs["spec"] == ATTRS["spec"]
    assert ds.span.attrs["units"] == "m" and ds.span.attrs["long_name"] == "semi-span"
    assert ds.frequencies.attrs["units"] == "Hz" and ds.frequencies.dims == ("design", "mode")
    assert ds.max_real_part.attrs["units"] == "1/s"
    np.testing.assert_array_equal(ds.mode.values, np.arange(1, K + 1))
    assert ds.status.attrs["flag_values"] == [design_status.OK, design_status.UNSTABLE, design_status.INVALID]
    assert ds.status.attrs["flag_meanings"].split() == list(design_status.NAMES)
    assert ds.status.dtype == np.int8 and ds.invalid_reason.dtype == np.int32


def test_grid_dataset(tmp_path):
    space = DesignSpace.create([Variable("a", 1.0, 2.0, unit="m"), Variable("b", 0.0, 1.0, initial=0.3),
                                Variable("c", -1.0, 1.0)])
    g = GridSampler.from_space(space, (3, 1, 4))
    variables = [(v.name, v.unit, v.name) for v in space.variables]
    outs = {"f": dict(shape=(2,), dims=("mode",), unit="Hz"), "y": dict(unit="N")}
    s = SweepStore.create(tmp_path / "g.zarr", n_designs=g.n, chunk=5, variables=variables, outputs=outs,
                          attrs={}, grid_axes=g.axes)
    for i in range(s.n_chunks):
        x = g.chunk(*s.chunk_bounds(i))
        s.write_chunk(i, x, {"f": np.stack([x[:, 0] + 10 * x[:, 2], -x[:, 0]], axis=1), "y": x @ [1.0, 100.0, 1e4]})
    gd = s.grid_dataset()
    assert gd.f.dims == ("a_axis", "b_axis", "c_axis", "mode") and gd.y.dims == ("a_axis", "b_axis", "c_axis")
    assert gd.f.shape == (3, 1, 4, 2) and "a" not in gd.data_vars
    np.testing.assert_array_equal(gd.b_axis.values, [0.3])
    np.testing.assert_array_equal(gd.c_axis.values, np.linspace(-1, 1, 4))
    assert gd.a_axis.attrs["units"] == "m"
    pick = gd.sel(a_axis=1.5, c_axis=gd.c_axis.values[2])
    np.testing.assert_allclose(pick.y.values, [1.5 + 30.0 + 1e4 * gd.c_axis.values[2]], rtol=1e-15)
    np.testing.assert_allclose(pick.f.sel(mode=1).values, [1.5 + 10 * gd.c_axis.values[2]], rtol=1e-15)
    assert s.grid_shape == (3, 1, 4) and s.attrs["grid_variables"] == ["a", "b", "c"]
    with pytest.raises(ValueError, match="no grid sweep"):
        _new(tmp_path / "flat.zarr").grid_dataset()


def _disk_bytes(path):
    return sum(os.lstat(os.path.join(d, f)).st_blocks * 512 for d, _, fs in os.walk(path) for f in fs + ["."])


def test_huge_store_is_created_instantly(tmp_path):
    t = time.perf_counter()
    s = SweepStore.create(tmp_path / "huge.zarr", n_designs=10**9, chunk=4096, variables=VARIABLES,
                          outputs=OUTPUTS, attrs=ATTRS)
    assert time.perf_counter() - t < 2.0
    assert _disk_bytes(tmp_path / "huge.zarr") < 1e6
    assert s.n_chunks == 244141 and s.chunk_bounds(244140) == (999_997_440, 10**9)
    t = time.perf_counter()
    assert len(s.missing_chunks()) == 244141
    assert time.perf_counter() - t < 2.0
    s.write_chunk(244140, *_chunk_data(s, 244140))
    assert s.missing_chunks()[-1] == 244139 and s.completed()[244140]


def test_crash_mid_write_leaves_chunk_incomplete(tmp_path, monkeypatch):
    s = _new(tmp_path / "s.zarr")
    s.write_chunk(2, *_chunk_data(s, 2))
    real, calls = SweepStore._write, []

    def crash(self, name, start, stop, values):
        calls.append(name)
        if len(calls) == 2:
            raise OSError(errno.EIO, "simulated crash")
        return real(self, name, start, stop, values)

    monkeypatch.setattr(SweepStore, "_write", crash)
    with pytest.raises(OSError, match="simulated crash"):
        s.write_chunk(5, *_chunk_data(s, 5))
    calls.clear()
    with pytest.raises(OSError, match="simulated crash"):  # rewriting a complete chunk un-marks it first
        s.write_chunk(2, *_chunk_data(s, 3))
    monkeypatch.setattr(SweepStore, "_write", real)
    r = SweepStore.open(tmp_path / "s.zarr")
    assert r.missing_chunks() == list(range(11))  # chunk 2 too
    assert r.dataset().chunk_completed.values.sum() == 0
    assert not np.isnan(r.dataset().span[320:384].values).any()  # the first array of chunk 5 was written
    for i in (5, 2):
        r.write_chunk(i, *_chunk_data(r, i))
    assert np.flatnonzero(r.completed()).tolist() == [2, 5]
    _check_chunks(r, [2, 5])


@pytest.fixture
def tiny_disk(tmp_path):
    """A 2 MiB tmpfs (needs root); skipped where it cannot be mounted."""
    with tmpfs(tmp_path / "mnt", "size=2m") as mnt:
        yield mnt


def test_disk_full(tiny_disk):
    filler = tiny_disk / "filler"
    filler.write_bytes(os.urandom(1_300_000))
    # 30 chunks of 128 designs: ~7 files of 1-3 kB (incompressible) each, about 1 MB with the 4 kB pages
    s = SweepStore.create(tiny_disk / "s.zarr", n_designs=30 * 128, chunk=128, variables=VARIABLES,
                          outputs=OUTPUTS, attrs=ATTRS)
    full = None
    for i in range(s.n_chunks):
        try:
            s.write_chunk(i, *_chunk_data(s, i))
        except OSError as e:
            full = e
            break
    assert full is not None and full.errno == errno.ENOSPC, full
    r = SweepStore.open(tiny_disk / "s.zarr")
    done = np.flatnonzero(r.completed()).tolist()
    assert 0 < len(done) < 30 and done == list(range(len(done)))
    _check_chunks(r, done)
    np.testing.assert_array_equal(r.dataset().chunk_completed.values, r.completed())
    filler.unlink()
    for i in r.missing_chunks():
        r.write_chunk(i, *_chunk_data(r, i))
    assert r.is_complete
    _check_chunks(r, range(30))
    assert not list(tiny_disk.rglob("*.partial"))  # zarr removed its temporary files


def test_export_csv_round_trip(tmp_path):
    s = _new(tmp_path / "s.zarr")
    for i in range(s.n_chunks):
        s.write_chunk(i, *_chunk_data(s, i))
    x, out = _expected(s)
    path = st.export_csv(s, tmp_path / "sweep.csv")
    lines = path.read_text().splitlines()
    assert lines[0] == ("# units: span=m, sweep=rad, status=-, invalid_reason=-, frequencies_1=Hz, frequencies_2=Hz, "
                        "frequencies_3=Hz, max_real_part=1/s")
    assert lines[1].split(",") == ["span", "sweep", "status", "invalid_reason", "frequencies_1", "frequencies_2",
                                   "frequencies_3", "max_real_part"]
    d = st.load_csv(path)
    assert _same_bits(d["span"], x[:, 0]) and _same_bits(d["sweep"], x[:, 1])
    assert d["status"] == design_status.names(out["status"]).tolist() and set(d["status"]) == set(design_status.NAMES)
    np.testing.assert_array_equal(d["invalid_reason"], out["invalid_reason"])
    for j in range(K):
        assert _same_bits(d[f"frequencies_{j + 1}"], out["frequencies"][:, j])
    assert _same_bits(d["max_real_part"], out["max_real_part"]) and np.isnan(d["max_real_part"]).any()
    # the block size is invisible; the size estimate bounds the file
    assert st.export_csv(tmp_path / "s.zarr", tmp_path / "b.csv", chunk_rows=50).read_bytes() == path.read_bytes()
    assert path.stat().st_size <= st.csv_bytes_estimate(s.n_designs, 8)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["b.csv", "s.zarr", "sweep.csv"]


def test_export_csv_refuses_incomplete_and_cleans_up(tmp_path, monkeypatch):
    s = _new(tmp_path / "s.zarr")
    for i in range(s.n_chunks - 1):
        s.write_chunk(i, *_chunk_data(s, i))
    with pytest.raises(ValueError, match=r"incomplete: 1 of 11 chunks missing \(first \[10\]\)"):
        st.export_csv(s, tmp_path / "sweep.csv")
    s.write_chunk(10, *_chunk_data(s, 10))

    def fail(*a):
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(st.os, "replace", fail)
    with pytest.raises(OSError, match="No space"):
        st.export_csv(s, tmp_path / "sweep.csv")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["s.zarr"]


def test_sizes(tmp_path):
    assert st.estimate_bytes(1000, 2, {"f": (3, 8), "s": (1, 1)}) == 1000 * (16 + 24 + 1) + 65536
    assert st.estimate_bytes(1000, 2, {"f": (3, 8)}, chunk=100) == 1000 * 40 + 65536 + 10 * 4 * 4096
    s = _new(tmp_path / "s.zarr")
    for i in range(s.n_chunks):
        s.write_chunk(i, *_chunk_data(s, i))
    widths = {"frequencies": (K, 8), "status": (1, 1), "invalid_reason": (1, 4), "max_real_part": (1, 8)}
    assert _disk_bytes(tmp_path / "s.zarr") <= st.estimate_bytes(s.n_designs, 2, widths, chunk=s.chunk)
    free = shutil.disk_usage(tmp_path).free
    assert st.check_fits(tmp_path / "not" / "yet" / "there", 1000, "sweep outputs") == pytest.approx(free, rel=0.1)
    n = 10**18
    with pytest.raises(ValueError, match=rf"sweep outputs need ~{st.human_bytes(n)} uncompressed but only "
                                         rf".* are free on {tmp_path}"):
        st.check_fits(tmp_path / "new" / "s.zarr", n, "sweep outputs")
    assert st.human_bytes(12_345_678_901) == "12.3 GB" and st.human_bytes(999) == "999 B"


def test_open_refuses_other_folders(tmp_path):
    import zarr

    with pytest.raises(ValueError, match="not a jaxbeam sweep store"):
        SweepStore.open(tmp_path)
    zarr.open_group(tmp_path / "other.zarr", mode="w").attrs["x"] = 1
    with pytest.raises(ValueError, match="not a jaxbeam sweep store .*jaxbeam_store = None"):
        SweepStore.open(tmp_path / "other.zarr")


@pytest.mark.parametrize("kw, match", [
    (dict(n_designs=0), "n_designs=0"),
    (dict(chunk=0), "chunk=0"),
    (dict(variables=[]), "at least one"),
    (dict(variables=[("span", "m", "x"), ("span", "m", "y")]), r"\['span'\] are used more than once"),
    (dict(outputs={"f": dict(shape=(3,))}), r"shape=\(3,\) needs positive lengths and one dim name"),
    (dict(outputs={"f": dict(dtype="U3")}), "not a float, integer or bool"),
    (dict(outputs={"f": dict(units="Hz")}), r"unknown field\(s\) \['units'\]"),
    (dict(outputs={"f": dict(shape=(3,), dims=("mode",)), "g": dict(shape=(4,), dims=("mode",))}),
     "dimension 'mode' has length 4"),
    (dict(outputs={"mode": dict(), "f": dict(shape=(3,), dims=("mode",))}), r"\['mode'\] are reserved"),
    (dict(outputs={"chunk_completed": dict()}), "reserved"),
    (dict(attrs={"n_chunks": 3}), r"attrs \['n_chunks'\] are reserved"),
    (dict(attrs={"x": object()}), "JSON-serialisable"),
    (dict(grid_axes=[[0.0, 1.0], [0.0, 1.0]]), r"grid_shape=\(2, 2\) holds 4 designs, not n_designs=657"),
    (dict(grid_shape=(657, 1)), "needs grid_axes"),
    (dict(n_designs=6, grid_shape=(2, 3), grid_axes=[[0.0, 1.0], [0.0, 1.0]]), "do not match grid_shape"),
])
def test_create_bad_inputs(tmp_path, kw, match):
    args = dict(n_designs=657, chunk=64, variables=VARIABLES, outputs=OUTPUTS, attrs=ATTRS) | kw
    with pytest.raises(ValueError, match=match):
        SweepStore.create(tmp_path / "s.zarr", **args)
    assert not (tmp_path / "s.zarr").exists()


def test_write_chunk_bad_inputs(tmp_path):
    s = _new(tmp_path / "s.zarr")
    x, out = _chunk_data(s, 10)
    cases = [
        ((11, x, out), r"chunk index 11 outside \[0, 11\)"),
        ((10, x[:5], out), r"samples have shape \(5, 2\); expected \(17, 2\)"),
        ((10, x, {k: v for k, v in out.items() if k != "status"}), "do not match the store's"),
        ((10, x, out | {"frequencies": out["frequencies"][:, :2]}), r"'frequencies' has shape \(17, 2\); "
                                                                    r"expected \(17, 3\)"),
        ((10, x, out | {"status": out["status"] + 0.5}), "cannot be stored as int8"),
        ((10, x, out | {"status": np.full(17, 5)}), r"status codes \[5\] not in"),
        ((10, x, out | {"invalid_reason": np.full(17, 2**40)}), "overflow int32"),
    ]
    for args, match in cases:
        with pytest.raises(ValueError, match=match):
            s.write_chunk(*args)
    assert s.missing_chunks() == list(range(11)) and np.isnan(s.dataset().span.values).all()
