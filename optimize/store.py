r"""The sweep store: a labelled, streaming, resumable xarray Dataset in Zarr, written chunk by chunk.

Layout (Zarr format 3, one folder; :func:`xarray.open_zarr` reads it without this module):

* one float64 array per design variable and one array per output, all along dimension ``design`` (outputs with a
  tail, e.g. per-mode frequencies, as ``(design, mode)``), Zarr-chunked along ``design`` by the compute chunk
  (the tail unchunked), each with ``units`` and ``long_name`` attributes; floats are filled with NaN, integers
  with −1 (``status``: −1 = not computed yet; ``flag_values``/``flag_meanings`` from :mod:`jaxbeam.status`);
* a ``mode`` coordinate 1…k when a ``mode`` dimension exists; grid sweeps add the axes as coordinates
  ``<name>_axis`` (dimension ``<name>_axis``) and the attributes ``grid_shape``/``grid_variables``, from which
  :meth:`SweepStore.grid_dataset` reshapes ``design`` onto the grid;
* ``chunk_completed`` (uint8 along dimension ``chunk``, one Zarr chunk per compute chunk): 1 once every data array
  of that chunk is written;
* the group attributes: the caller's (sweep spec, ``spec_hash``, versions…) plus ``n_designs``, ``chunk``,
  ``n_chunks``, the variable and output names and the store format.

Creating a store writes metadata only (no chunk is written before it is computed: a 10⁹-design store takes
~20 ms and ~60 kB), and nothing here holds an array of ``n_designs`` elements; checking completion is
O(n_chunks).

**Completion markers.** Zarr 3.1's ``LocalStore`` writes every chunk file atomically: to a temporary
``….<uuid>.partial`` file in the same folder, then ``Path.replace`` onto the key (``zarr/storage/_local.py``,
``_atomic_write``), removing the temporary file when the write raises. A chunk file therefore is either absent
(reads as the fill value) or complete, also when the disk fills up or the process dies mid-write (a killed process
can leave a ``.partial`` file behind, which nothing reads). So the marker is an ordinary Zarr array, visible to any
reader: :meth:`SweepStore.write_chunk` first clears the chunk's marker, then writes the data arrays, then writes
marker 1 — a chunk counts as complete only after all its data is on disk, and an interrupted marker write leaves
the marker absent (0). Reading ``chunk_completed`` through Zarr costs one file read per chunk (~45 s for 2.4·10⁵
chunks), so :meth:`SweepStore.completed` lists the marker's folder instead (the store fixes the chunk key encoding,
``c.<i>``): ~0.3 s for 2.4·10⁵ chunks. Zarr does not ``fsync``: a power cut (unlike a process crash or a full
disk) may lose recently written chunks, as with any unsynced file.
"""

from __future__ import annotations

import csv
import json
import math
import os
import shutil
import uuid
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np

from jaxbeam import status as design_status

#: the ``jaxbeam_store`` attribute that marks a folder as a sweep store, and its layout version
FORMAT = "jaxbeam-sweep-store/1"

#: the status output and its reason bits: exported right after the variables, with unit "-"
STATUS_KEYS = ("status", "invalid_reason")

#: fraction of the free disk space an estimate may use (a 5 % margin for metadata and other writers)
DISK_MARGIN = 0.95

#: bytes per CSV cell assumed by :func:`csv_bytes_estimate` (repr of a float64 is up to 24 characters)
CSV_BYTES_PER_CELL = 24

_MARKER = "chunk_completed"
_RESERVED_ATTRS = ("jaxbeam_store", "n_designs", "chunk", "n_chunks", "variables", "outputs", "grid_shape",
                   "grid_variables")
#: Zarr's default chunk keys with "." (``c.<i>.0``): every chunk file of an array in its one folder, none in a folder
#: of its own (with "/", each chunk of a 2-D array gets a directory: an inode and a 4 kB block per chunk)
_KEY_ENCODING = {"name": "default", "separator": "."}
_OPEN = {"consolidated": False, "decode_times": False, "decode_timedelta": False}


def _zarr():
    import zarr

    return zarr


def _check_name(name, what: str) -> str:
    if not isinstance(name, str) or not name or "/" in name or name.startswith((".", "__")):
        raise ValueError(f"{what} name {name!r} must be a non-empty string without '/' and not starting with '.'")
    return name


def _fill(dtype: np.dtype):
    if dtype.kind == "f":
        return np.nan
    if dtype.kind == "i":
        return -1
    if dtype.kind in "ub":
        return 0
    raise ValueError(f"output dtype {dtype} is not a float, integer or bool type")


def _normalise_outputs(outputs: Mapping[str, Mapping]) -> dict[str, dict]:
    out = {}
    for name, spec in outputs.items():
        _check_name(name, "output")
        unknown = set(spec) - {"shape", "dtype", "unit", "long_name", "dims"}
        if unknown:
            raise ValueError(f"output {name!r}: unknown field(s) {sorted(unknown)}")
        shape = tuple(int(k) for k in spec.get("shape", ()))
        dims = tuple(spec.get("dims", ()))
        if len(dims) != len(shape) or any(k < 1 for k in shape):
            raise ValueError(f"output {name!r}: shape={shape} needs positive lengths and one dim name each; "
                             f"dims={dims}")
        for dm in dims:
            _check_name(dm, f"output {name!r}: dimension")
        dtype = np.dtype(spec.get("dtype", "float64"))
        _fill(dtype)
        out[name] = {"shape": shape, "dtype": dtype.name, "unit": str(spec.get("unit", "")),
                     "long_name": str(spec.get("long_name", name)), "dims": dims}
    return out


class StoreWriteError(OSError):
    """Writing a chunk to the store failed (a full disk, a vanished folder): the chunk is not marked complete and
    every chunk marked before it is intact, so ``--resume`` continues once the cause is removed."""


class SweepStore:
    """A sweep's results on disk (see the module docstring). Build with :meth:`create` or :meth:`open`."""

    def __init__(self, path, group):
        self.path = Path(path)
        self._group = group
        a = group.attrs
        if a.get("jaxbeam_store") != FORMAT:
            raise ValueError(f"{self.path} is not a jaxbeam sweep store (attribute jaxbeam_store = "
                             f"{a.get('jaxbeam_store')!r}, expected {FORMAT!r})")
        self.n_designs, self.chunk, self.n_chunks = int(a["n_designs"]), int(a["chunk"]), int(a["n_chunks"])
        self.variables: tuple[str, ...] = tuple(a["variables"])
        self.grid_shape = tuple(a["grid_shape"]) if a.get("grid_shape") is not None else None
        self.grid_variables = tuple(a["grid_variables"]) if a.get("grid_variables") is not None else None
        names = list(self.variables) + list(a["outputs"]) + [_MARKER]
        try:
            self._arrays = {k: group[k] for k in names}
        except KeyError as e:
            raise ValueError(f"{self.path} is not a complete jaxbeam sweep store: array {e} is missing") from None
        self.outputs: dict[str, dict] = {}
        for k in a["outputs"]:
            arr = self._arrays[k]
            self.outputs[k] = {"shape": tuple(arr.shape[1:]), "dtype": arr.dtype.name,
                               "unit": arr.attrs.get("units", ""), "long_name": arr.attrs.get("long_name", k),
                               "dims": tuple(arr.metadata.dimension_names[1:])}

    # --- construction ---
    @classmethod
    def create(cls, path, *, n_designs: int, chunk: int, variables: Sequence[tuple[str, str, str]],
               outputs: Mapping[str, Mapping], attrs: Mapping, grid_shape: Sequence[int] | None = None,
               grid_axes: Sequence[Sequence[float]] | None = None) -> SweepStore:
        """A new, empty store at ``path`` (which must not exist): metadata only, O(1) in ``n_designs``.

        Args:
            n_designs: number of designs N (>= 1).
            chunk: designs per compute chunk (>= 1), the Zarr chunk along ``design``.
            variables: ``(name, unit, long_name)`` per design variable, in sample-column order.
            outputs: name → ``dict(shape=tail shape, dtype=str, unit=str, long_name=str, dims=tail dim names)``.
            attrs: JSON-serialisable group attributes (the sweep spec, ``spec_hash``, versions…).
            grid_shape, grid_axes: for a full-factorial grid, the levels per variable (``grid_shape`` follows from
                ``grid_axes`` when omitted); the product of the shape must be ``n_designs``.
        """
        n_designs = _positive_int(n_designs, "n_designs")
        chunk = _positive_int(chunk, "chunk")
        variables = [tuple(v) for v in variables]
        if not variables or any(len(v) != 3 for v in variables):
            raise ValueError(f"variables={variables!r}: need at least one (name, unit, long_name)")
        outs = _normalise_outputs(outputs)
        names = [_check_name(v[0], "variable") for v in variables] + list(outs)
        dup = sorted({k for k in names if names.count(k) > 1})
        if dup:
            raise ValueError(f"names {dup} are used more than once among the variables and outputs")
        dim_len: dict[str, int] = {}
        for k, spec in outs.items():
            for dm, ln in zip(spec["dims"], spec["shape"]):
                if dim_len.setdefault(dm, ln) != ln:
                    raise ValueError(f"output {k!r}: dimension {dm!r} has length {ln}, another output {dim_len[dm]}")
        axis_names = [f"{v[0]}_axis" for v in variables] if (grid_axes is not None or grid_shape is not None) else []
        reserved = {"design", "chunk", _MARKER, *axis_names}
        clash = sorted(reserved & (set(names) | set(dim_len)) | ({"mode"} & set(names) & set(dim_len)))
        if clash:
            raise ValueError(f"names {clash} are reserved by the store layout")
        attrs = dict(attrs)
        clash = sorted(set(attrs) & set(_RESERVED_ATTRS))
        if clash:
            raise ValueError(f"attrs {clash} are reserved by the store")
        try:
            json.dumps(attrs, allow_nan=False)
        except (TypeError, ValueError) as e:
            raise ValueError(f"attrs must be JSON-serialisable: {e}") from None
        axes = None
        if grid_shape is not None or grid_axes is not None:
            if grid_axes is None:
                raise ValueError(f"grid_shape={tuple(grid_shape)} needs grid_axes (the levels of each variable)")
            axes = [np.asarray(a, dtype=np.float64).ravel() for a in grid_axes]
            shape = tuple(len(a) for a in axes) if grid_shape is None else tuple(int(k) for k in grid_shape)
            if len(axes) != len(variables) or tuple(len(a) for a in axes) != shape:
                raise ValueError(f"grid_axes of lengths {[len(a) for a in axes]} do not match grid_shape={shape} "
                                 f"and the {len(variables)} variables")
            if math.prod(shape) != n_designs:
                raise ValueError(f"grid_shape={shape} holds {math.prod(shape)} designs, not n_designs={n_designs}")
            grid_shape = shape

        zarr = _zarr()
        path = Path(path)
        if path.exists():
            raise FileExistsError(f"{path} already exists; remove it or open it with SweepStore.open")
        n_chunks = -(-n_designs // chunk)
        g = zarr.open_group(path, mode="w-", zarr_format=3)
        g.attrs.update({**attrs, "jaxbeam_store": FORMAT, "n_designs": n_designs, "chunk": chunk,
                        "n_chunks": n_chunks, "variables": [v[0] for v in variables], "outputs": list(outs),
                        "grid_shape": list(grid_shape) if axes is not None else None,
                        "grid_variables": [v[0] for v in variables] if axes is not None else None})

        def array(name, shape, chunks, dtype, fill, dims, attributes):
            return g.create_array(name, shape=shape, chunks=chunks, dtype=dtype, fill_value=fill,
                                  dimension_names=dims, attributes=attributes, chunk_key_encoding=_KEY_ENCODING)

        for name, unit, long_name in variables:
            array(name, (n_designs,), (chunk,), "float64", np.nan, ("design",),
                  {"units": unit, "long_name": long_name})
        for name, spec in outs.items():
            dtype = np.dtype(spec["dtype"])
            extra = {}
            if name == "status":
                extra = {"flag_values": [design_status.OK, design_status.UNSTABLE, design_status.INVALID],
                         "flag_meanings": " ".join(design_status.NAMES), "comment": "-1: not computed yet"}
            array(name, (n_designs, *spec["shape"]), (chunk, *spec["shape"]), dtype, _fill(dtype),
                  ("design", *spec["dims"]), {"units": spec["unit"], "long_name": spec["long_name"], **extra})
        if "mode" in dim_len:
            array("mode", (dim_len["mode"],), (dim_len["mode"],), "int64", 0, ("mode",),
                  {"units": "1", "long_name": "mode number"})[:] = np.arange(1, dim_len["mode"] + 1)
        if axes is not None:
            for (_, unit, long_name), ax, axis_name in zip(variables, axes, axis_names):
                array(axis_name, (len(ax),), (len(ax),), "float64", np.nan, (axis_name,),
                      {"units": unit, "long_name": f"{long_name} (grid axis)"})[:] = ax
        array(_MARKER, (n_chunks,), (1,), "uint8", 0, ("chunk",),
              {"long_name": "chunk written completely (1) or not (0)", "units": "1", "flag_values": [0, 1],
               "flag_meanings": "incomplete complete", "chunk": chunk})
        return cls(path, g)

    @classmethod
    def open(cls, path, *, read_only: bool = False) -> SweepStore:
        """An existing store; ``ValueError`` if ``path`` holds no jaxbeam sweep store."""
        zarr = _zarr()
        path = Path(path)
        if not (path / "zarr.json").is_file():
            raise ValueError(f"{path} is not a jaxbeam sweep store (no Zarr group there)")
        try:
            g = zarr.open_group(path, mode="r" if read_only else "r+")
        except (FileNotFoundError, ValueError, KeyError) as e:
            raise ValueError(f"{path} is not a jaxbeam sweep store ({e})") from None
        return cls(path, g)

    # --- metadata ---
    @property
    def attrs(self) -> dict:
        """The group attributes (a copy): the caller's plus the store's own."""
        return dict(self._group.attrs)

    @property
    def spec_hash(self) -> str | None:
        return self._group.attrs.get("spec_hash")

    def chunk_bounds(self, index: int) -> tuple[int, int]:
        """Designs ``start … stop-1`` of chunk ``index``."""
        i = _index(index, self.n_chunks)
        return i * self.chunk, min(self.n_designs, (i + 1) * self.chunk)

    # --- writing ---
    def write_chunk(self, index: int, samples, outputs: Mapping[str, np.ndarray]) -> None:
        """Write chunk ``index``: ``samples`` (m, d) and every output (m, *tail), m = the chunk's length; then mark
        it complete. Rewriting a chunk clears its marker first."""
        start, stop = self.chunk_bounds(index)
        m = stop - start
        x = np.asarray(samples, dtype=np.float64)
        if x.shape != (m, len(self.variables)):
            raise ValueError(f"chunk {index}: samples have shape {x.shape}; expected ({m}, {len(self.variables)}) "
                             f"for {self.variables}")
        if set(outputs) != set(self.outputs):
            raise ValueError(f"chunk {index}: outputs {sorted(outputs)} do not match the store's "
                             f"{sorted(self.outputs)}")
        data = {}
        for k, spec in self.outputs.items():
            v = np.asarray(outputs[k])
            if v.shape != (m, *spec["shape"]):
                raise ValueError(f"chunk {index}: output {k!r} has shape {v.shape}; expected {(m, *spec['shape'])}")
            dtype = np.dtype(spec["dtype"])
            if dtype.kind in "iub" and v.dtype.kind not in "iub":
                raise ValueError(f"chunk {index}: output {k!r} of dtype {v.dtype} cannot be stored as {dtype}")
            if dtype.kind in "iu" and v.size and (v.min() < np.iinfo(dtype).min or v.max() > np.iinfo(dtype).max):
                raise ValueError(f"chunk {index}: output {k!r} values [{v.min()}, {v.max()}] overflow {dtype}")
            if k == "status" and v.size and not np.isin(v, (0, 1, 2)).all():
                raise ValueError(f"chunk {index}: status codes {np.unique(v)[:8].tolist()} not in (0, 1, 2)")
            data[k] = v.astype(dtype, copy=False)
        if self._marked(index):
            self._arrays[_MARKER][index] = 0  # the fill value: Zarr deletes the marker file
        for j, name in enumerate(self.variables):
            self._write(name, start, stop, x[:, j])
        for k, v in data.items():
            self._write(k, start, stop, v)
        self._arrays[_MARKER][index] = 1

    def _write(self, name: str, start: int, stop: int, values: np.ndarray) -> None:
        self._arrays[name][start:stop] = values

    # --- completion ---
    def _marked(self, index: int) -> bool:
        p = self.path / _MARKER / f"c.{index}"
        return p.is_file()

    def completed(self) -> np.ndarray:
        """``(n_chunks,)`` bool: which chunks are completely written (from the marker files, O(n_chunks))."""
        done = np.zeros(self.n_chunks, dtype=bool)
        try:
            entries = list(os.scandir(self.path / _MARKER))
        except FileNotFoundError:
            return done
        idx = [int(e.name[2:]) for e in entries  # not zarr.json, nor a .partial file a killed write left behind
               if e.name.startswith("c.") and e.name[2:].isdigit()]
        idx = np.asarray([i for i in idx if i < self.n_chunks], dtype=np.int64)
        done[idx] = True
        return done

    def missing_chunks(self) -> list[int]:
        """Indices of the chunks not completely written, ascending."""
        return np.flatnonzero(~self.completed()).tolist()

    @property
    def is_complete(self) -> bool:
        return bool(self.completed().all())

    # --- after the sweep ---
    def status_counts(self) -> dict[str, int]:
        """Designs per status name (:data:`jaxbeam.status.NAMES`, plus ``"not computed"`` for chunks not written),
        read chunk by chunk (memory: one chunk)."""
        arr = self._arrays["status"]
        counts = np.zeros(len(design_status.NAMES) + 1, dtype=np.int64)
        for i in range(self.n_chunks):
            a, b = self.chunk_bounds(i)
            v = np.asarray(arr[a:b]).astype(np.int64)
            counts += np.bincount(np.where(v < 0, len(design_status.NAMES), v), minlength=counts.size)
        out = {name: int(c) for name, c in zip(design_status.NAMES, counts)}
        if counts[-1]:
            out["not computed"] = int(counts[-1])
        return out

    def consolidate(self) -> None:
        """Write Zarr's consolidated metadata (once the sweep is complete), so ``xarray.open_zarr`` opens the store
        with one read and without a warning (Zarr's own warning that consolidated metadata is not yet part of the
        format 3 specification is not the user's business: xarray reads it)."""
        import warnings

        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            _zarr().consolidate_metadata(self.path)

    def replace_output(self, name: str, values) -> None:
        """Overwrite output ``name`` whole (same shape and dtype), e.g. frequencies reordered by mode tracking (a
        small, in-memory sweep)."""
        arr = self._arrays[name]
        v = np.asarray(values)
        if v.shape != arr.shape:
            raise ValueError(f"output {name!r}: values of shape {v.shape}; the store holds {arr.shape}")
        arr[...] = v.astype(arr.dtype, copy=False)

    def add_output(self, name: str, values, *, unit: str, long_name: str, dims: tuple[str, ...] = ()) -> None:
        """A new output along ``design`` computed after the sweep (e.g. ``tracked_order``), written whole."""
        v = np.asarray(values)
        if v.shape[:1] != (self.n_designs,) or len(dims) != v.ndim - 1:
            raise ValueError(f"output {name!r}: values of shape {v.shape} do not fit ({self.n_designs}, *{dims})")
        _check_name(name, "output")
        if name in self._arrays:
            raise ValueError(f"output {name!r} already exists in {self.path}")
        arr = self._group.create_array(name, shape=v.shape, chunks=(self.chunk, *v.shape[1:]), dtype=v.dtype,
                                       fill_value=_fill(v.dtype), dimension_names=("design", *dims),
                                       attributes={"units": unit, "long_name": long_name},
                                       chunk_key_encoding=_KEY_ENCODING)
        arr[...] = v
        self._arrays[name] = arr
        self.outputs[name] = {"shape": tuple(v.shape[1:]), "dtype": v.dtype.name, "unit": unit,
                              "long_name": long_name, "dims": tuple(dims)}
        self._group.attrs["outputs"] = list(self.outputs)

    def drop_output(self, name: str) -> None:
        """Remove output ``name`` from the store (e.g. mode vectors kept only for tracking)."""
        if name not in self.outputs:
            raise ValueError(f"no output {name!r} in {self.path}")
        del self.outputs[name]
        self._group.attrs["outputs"] = list(self.outputs)
        del self._group[name]
        self._arrays.pop(name, None)

    # --- reading ---
    def dataset(self, chunks=None):
        """The flat Dataset (dims ``design`` and the output tails), opened lazily with xarray (``chunks`` as in
        :func:`xarray.open_zarr`; ``None``: lazy arrays without Dask)."""
        import xarray as xr

        ds = xr.open_zarr(self.path, chunks=chunks, **_OPEN)
        # in the store's order, not Zarr's listing order (and keep the grid axes, which no data variable uses)
        return ds[[*self.variables, *self.outputs, _MARKER]].assign_coords(ds.coords)

    def grid_dataset(self):
        """For a grid sweep: the outputs on the grid, dims ``(<name>_axis…, *tail)`` with the axes as coordinates
        (the sample variables, equal to the broadcast axes, are dropped); lazy (Dask)."""
        import xarray as xr

        if self.grid_shape is None:
            raise ValueError(f"{self.path} holds no grid sweep (no grid_shape attribute)")
        ds = self.dataset(chunks={})
        axis_dims = tuple(f"{k}_axis" for k in self.grid_variables)
        out = {}
        for k, var in ds.data_vars.items():
            if k in self.variables:
                continue
            if var.dims[:1] == ("design",):
                data = var.data.reshape(self.grid_shape + var.shape[1:])
                var = xr.Variable(axis_dims + var.dims[1:], data, var.attrs, var.encoding)
            out[k] = var
        return xr.Dataset(out, coords=ds.coords, attrs=ds.attrs)


def _positive_int(v, what: str) -> int:
    if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < 1:
        raise ValueError(f"{what}={v!r} must be an integer >= 1")
    return int(v)


def _index(i, n: int) -> int:
    if isinstance(i, bool) or not isinstance(i, (int, np.integer)) or not 0 <= i < n:
        raise ValueError(f"chunk index {i!r} outside [0, {n})")
    return int(i)


# --- sizes -------------------------------------------------------------------------------------------------


def estimate_bytes(n_designs: int, n_variables: int, output_widths: Mapping[str, tuple[int, int]], *,
                   chunk: int | None = None) -> int:
    """Upper bound of a store's size, uncompressed: ``n_designs · (8 · n_variables + Σ width · itemsize)`` for
    ``output_widths`` name → (values per design, bytes per value), plus 64 kB of metadata and, with ``chunk``,
    one 4 kB file-system block per chunk file (data and marker) for the partly filled last block."""
    per_design = 8 * int(n_variables) + sum(int(w) * int(s) for w, s in output_widths.values())
    n = int(n_designs) * per_design + 65536
    if chunk is not None:
        n += -(-int(n_designs) // int(chunk)) * (int(n_variables) + len(output_widths) + 1) * 4096
    return n


def csv_bytes_estimate(n_designs: int, n_columns: int) -> int:
    """Size of ``sweep.csv``: :data:`CSV_BYTES_PER_CELL` bytes per cell, plus the header and units lines."""
    return (int(n_designs) + 2) * int(n_columns) * CSV_BYTES_PER_CELL


def human_bytes(n: float) -> str:
    """``12.3 GB`` (decimal units)."""
    for unit in ("B", "kB", "MB", "GB", "TB"):
        if abs(n) < 1000 or unit == "TB":
            return f"{n:.0f} {unit}" if unit == "B" else f"{n:.1f} {unit}"
        n /= 1000
    raise AssertionError  # unreachable


def check_fits(path, n_bytes: int, what: str) -> int:
    """``ValueError`` when ``n_bytes`` exceed :data:`DISK_MARGIN` of the free space on the file system of
    ``path``'s nearest existing parent; else the free bytes."""
    p = Path(path).absolute()
    while not p.exists():
        p = p.parent
    free = shutil.disk_usage(p).free
    if n_bytes > DISK_MARGIN * free:
        raise ValueError(f"{what} need ~{human_bytes(n_bytes)} uncompressed but only {human_bytes(free)} are free "
                         f"on {p}")
    return free


#: fraction of the available memory the results a sweep holds at once may take (the rest: the model, JAX, Dask)
MEMORY_MARGIN = 0.5


def check_memory(n_bytes: int, what: str) -> int:
    """``ValueError`` when ``n_bytes`` held in memory at once exceed :data:`MEMORY_MARGIN` of this machine's
    available memory; else the available bytes."""
    import psutil

    available = psutil.virtual_memory().available
    if n_bytes > MEMORY_MARGIN * available:
        raise ValueError(f"{what} need ~{human_bytes(n_bytes)} in memory at once but only {human_bytes(available)} "
                         "are available")
    return available


# --- CSV export ----------------------------------------------------------------------------------------------


def _csv_columns(store: SweepStore) -> list[tuple[str, str, int | None, str]]:
    """(array, column, tail index or None, unit) in export order: variables, status, invalid_reason, outputs."""
    ds_units = {k: (store._arrays[k].attrs.get("units", "") or "-") for k in store.variables}
    cols = [(k, k, None, ds_units[k]) for k in store.variables]
    keys = [k for k in STATUS_KEYS if k in store.outputs] + [k for k in store.outputs if k not in STATUS_KEYS]
    for k in keys:
        spec = store.outputs[k]
        unit = "-" if k in STATUS_KEYS else (spec["unit"] or "-")
        width = math.prod(spec["shape"])
        if not spec["shape"]:
            cols.append((k, k, None, unit))
        else:
            cols += [(k, f"{k}_{j + 1}", j, unit) for j in range(width)]
    return cols


def export_csv(store: SweepStore | str | os.PathLike, path, *, chunk_rows: int | None = None) -> Path:
    """Write ``sweep.csv`` from a complete store, ``chunk_rows`` designs at a time (default the store's chunk):
    a ``# units: name=unit, …`` line, the header, one row per design; ``status`` as its name, ``invalid_reason`` as
    an integer, every other number as ``repr(float(v))`` (round-trip exact, NaN as ``nan``); lines end in ``\\r\\n``
    as :func:`csv.writer` ends them. Written to a temporary name in the same folder, then renamed."""
    if not isinstance(store, SweepStore):
        store = SweepStore.open(store, read_only=True)
    missing = store.missing_chunks()
    if missing:
        raise ValueError(f"{store.path} is incomplete: {len(missing)} of {store.n_chunks} chunks missing "
                         f"(first {missing[:5]}); resume the sweep before exporting")
    rows_per = _positive_int(chunk_rows if chunk_rows is not None else store.chunk, "chunk_rows")
    cols = _csv_columns(store)
    path = Path(path)
    tmp = path.parent / f".{path.name}.{uuid.uuid4().hex}.partial"
    ds = store.dataset()
    try:
        with open(tmp, "w", newline="") as fh:
            fh.write("# units: " + ", ".join(f"{c}={u}" for _, c, _, u in cols) + "\r\n")
            csv.writer(fh).writerow([c for _, c, _, _ in cols])  # (names may need quoting; numbers never do)
            for s in range(0, store.n_designs, rows_per):
                e = min(store.n_designs, s + rows_per)
                block = {k: ds[k][s:e].values for k in dict.fromkeys(a for a, _, _, _ in cols)}
                text = []
                for a, _, j, _ in cols:
                    v = block[a] if j is None else block[a].reshape(e - s, -1)[:, j]
                    if a == "status":
                        text.append(design_status.names(v).tolist())
                    elif a == "invalid_reason":
                        text.append(list(map(str, v.astype(np.int64).tolist())))
                    else:
                        text.append(list(map(repr, v.astype(np.float64).tolist())))
                fh.write("\r\n".join(map(",".join, zip(*text))) + "\r\n")
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    return path


def load_csv(path) -> dict[str, np.ndarray | list[str]]:
    """Read a ``sweep.csv`` (skipping ``#`` lines): column → float64 array (``invalid_reason``: int64, ``status``:
    list of names)."""
    with open(path, newline="") as fh:
        reader = csv.reader(line for line in fh if not line.startswith("#"))
        header = next(reader)
        cols = list(zip(*reader)) or [()] * len(header)
    out: dict[str, np.ndarray | list[str]] = {}
    for name, col in zip(header, cols):
        if name == "status":
            out[name] = list(col)
        elif name == "invalid_reason":
            out[name] = np.array([int(c) for c in col], dtype=np.int64)
        else:
            out[name] = np.array([float(c) for c in col], dtype=np.float64)
    return out


__all__ = ["SweepStore", "FORMAT", "estimate_bytes", "csv_bytes_estimate", "check_fits", "human_bytes",
           "export_csv", "load_csv", "DISK_MARGIN"]
