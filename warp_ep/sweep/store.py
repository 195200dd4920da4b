"""The sweep store: one Zarr v3 group per sweep, readable by ``xarray.open_zarr`` alone.

Layout (dimension ``instance`` of length N, ``shard`` of length S = ceil(N / shard_size))::

    STORE/zarr.json        group metadata, consolidated; attrs: warp_ep_sweep (format), name,
                           task, spec (TOML text), spec_key, seed, repetitions, device,
                           n_instances, shard_size, n_shards, design (dims, shape, axis values),
                           params / outputs (docs), versions (python, warp_ep, numpy, xarray,
                           zarr, dask, warp-lang), created (UTC ISO time)
    STORE/instance/        int64 (instance,)            0 .. N-1 (the index coordinate)
    STORE/repetition/      int32 (instance,)            coordinate
    STORE/sample/          int32 (instance,)            coordinate, when the spec samples axes
    STORE/<param>/         (instance, *param shape)     coordinate: what the task received, for
                                                        every task param (swept, fixed, default)
    STORE/<output>/        (instance, *shape) float64   task output; fill NaN (ints: -1); shape
                                                        () for scores, e.g. (50, 2) for the
                                                        reach task's subsampled hand_path
    STORE/status/          int8 (instance,)             fill -1 = not run yet
    STORE/shard_seed/      int64 (shard,)               the task seed of each shard
    STORE/shard_done/      uint8 (shard,), chunks of 1  fill 0; 1 = the shard is written
    STORE/shard_seconds/   float64 (shard,), chunks of 1  wall time of the shard's task run in
                                                        its worker, s; fill NaN (not run yet)

Every (instance, ...) array is chunked by shard_size, so shard k owns exactly chunk k of each
array. Correctness argument:

1. *Creation is atomic.* The whole store, with every param coordinate written and the outputs
   allocated (metadata only), is built in a sibling ``.NAME.init-PID-HEX`` directory and then
   renamed onto ``STORE``; a store directory either exists complete with metadata or not at all.
   Metadata is never rewritten afterwards.
2. *A shard is written data first, marker last.* The single writer (the process that runs the
   sweep; pool and Dask workers only compute and return arrays) writes shard k's chunk of every
   output, then chunk k of ``shard_done``. Zarr's LocalStore writes every chunk file atomically
   (temporary file, then rename), and the zarr call returns only after the file is in place.
   So ``shard_done[k] == 1`` implies all of shard k's outputs are present, and a kill at any
   moment leaves each chunk either absent (fill) or complete.
3. *Resume redoes exactly the unmarked shards.* A shard killed between its first output chunk
   and its marker is rerun and its chunks overwritten with the same bytes (the task is
   deterministic given params, device and shard seed); chunks belong to one shard only, so no
   instance is lost or written twice. Leftover ``*.partial`` temp files are deleted on resume.
4. *One writer at a time.* The writer holds ``flock`` on ``STORE/zarr.json`` (released by the
   OS when it dies, even by SIGKILL); a second run refuses to start.

Power loss (not process death) is out of scope: nothing is fsynced.

Reading: :func:`open_sweep` returns the flat ``instance`` view (params and indices as
coordinates, outputs and status as variables) or, with ``grid=True``, the gridded view with
dims ``(repetition, *grid axes, sample)`` (``repetition`` dropped when there is one) whose grid
axes are index coordinates (``ds.sel(K=100)``; vector axes get an index-free dim and a
``<param>_value`` coordinate), sampled params coordinates along ``sample``, fixed ones scalar
coordinates. In both views instances of unfinished shards read as NaN / status -1, and
``attrs["complete"]`` tells whether every shard is done. Coordinates (params, indices) are loaded
into memory, so ``ds.where(ds.K == 100, drop=True)`` works; outputs stay lazy (dask).
"""

from __future__ import annotations

import datetime as _dt
import fcntl
import importlib.metadata as _md
import json
import os
import platform
import shutil
import uuid
import warnings
from contextlib import contextmanager
from pathlib import Path

import numpy as np

from ..errors import InputError

FORMAT = 1
_FILTERS = [("ignore", "Consolidated metadata is currently not part"),
            ("ignore", "Object at .* is not recognized as a component"),
            ("ignore", "The data type .* does not have a Zarr V3 specification")]


class SweepError(RuntimeError):
    """A sweep could not be completed (a task failed, the store is busy or damaged)."""


@contextmanager
def _quiet():
    """Silence zarr's notes about v3 extensions (consolidated metadata, string dtypes)."""
    with warnings.catch_warnings():
        for action, msg in _FILTERS:
            warnings.filterwarnings(action, message=msg)
        yield


def _versions() -> dict:
    out = {"python": platform.python_version()}
    for dist in ("warp-ep", "numpy", "xarray", "zarr", "dask", "warp-lang"):
        try:
            out[dist] = _md.version(dist)
        except _md.PackageNotFoundError:
            out[dist] = None
    return out


def _jsonable(a: np.ndarray):
    return a.tolist()


SHARD_VARS = ("shard_done", "shard_seed", "shard_seconds")  # per shard, not per instance


def fill_value(dtype: np.dtype):
    return np.nan if np.dtype(dtype).kind == "f" else -1


def inspect(path) -> str:
    """``"absent"`` (no path, or an empty directory), ``"store"`` or ``"other"``."""
    p = Path(path)
    if not p.exists():
        return "absent"
    if p.is_dir() and not any(p.iterdir()):
        return "absent"
    try:
        meta = json.loads((p / "zarr.json").read_text())
        if meta.get("attributes", {}).get("warp_ep_sweep") == FORMAT:
            return "store"
    except (OSError, ValueError):
        pass
    return "other"


def read_attrs(path) -> dict:
    return json.loads((Path(path) / "zarr.json").read_text())["attributes"]


def lock(path):
    """Take the writer lock of the store at ``path``; returns the open file (keep it open)."""
    f = open(Path(path) / "zarr.json", "rb")
    try:
        fcntl.flock(f, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError:
        f.close()
        raise InputError("out_dir", str(path), "another run is writing this store") from None
    return f


def _clean_stale_inits(path: Path):
    for tmp in path.parent.glob(f".{path.name}.init-*"):
        try:
            pid = int(tmp.name.rsplit(".init-", 1)[1].split("-")[0])
            os.kill(pid, 0)
        except ProcessLookupError:
            shutil.rmtree(tmp, ignore_errors=True)
        except (ValueError, PermissionError, IndexError):
            pass


def create(path, spec, task, design, params, index, *, device: str, shard_size: int):
    """Create the store atomically (see the module docstring); returns the held lock."""
    import dask.array as da
    import xarray as xr
    import zarr

    from .design import shard_bounds, shard_seed

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    _clean_stale_inits(path)
    n = design.n_instances
    chunk = max(1, min(shard_size, n))
    n_shards = len(shard_bounds(n, shard_size))
    coords = {"instance": ("instance", np.arange(n, dtype=np.int64))}
    for k, v in index.items():
        coords[k] = ("instance", v)
    enc = {k: {"chunks": (chunk,)} for k in coords}
    for name, p in task.params.items():
        dims = ("instance",) + tuple(f"{name}_dim{i}" for i in range(len(p.shape)))
        arr = params[name].astype(object) if p.kind == "str" else params[name]
        coords[name] = (dims, arr, {"description": p.doc, "kind": p.kind})
        enc[name] = {"chunks": (chunk,) + tuple(p.shape)}
    data = {}
    for name in task.output_names():
        dt = task.output_dtype(name)
        fv = fill_value(dt)
        doc = task.outputs.get(name, "") if name != "status" else task.outputs.get("status", "")
        extra = task.output_shape(name)
        dims = ("instance",) + tuple(f"{name}_dim{i}" for i in range(len(extra)))
        data[name] = (dims, da.full((n,) + extra, fv, dtype=dt, chunks=(max(n, 1),) + extra),
                      {"description": doc})
        enc[name] = {"chunks": (chunk,) + extra, "fill_value": fv}
    data["shard_seed"] = ("shard", np.array([shard_seed(spec.seed, k) for k in range(n_shards)],
                                            dtype=np.int64))
    data["shard_done"] = ("shard", da.zeros(n_shards, dtype=np.uint8, chunks=max(n_shards, 1)),
                          {"description": "1 once the shard's outputs are all written"})
    enc["shard_done"] = {"chunks": (1,), "fill_value": 0}
    data["shard_seconds"] = ("shard", da.full(n_shards, np.nan, dtype=np.float64,
                                              chunks=max(n_shards, 1)),
                             {"description": "wall time of the shard's task run in its worker, s"})
    enc["shard_seconds"] = {"chunks": (1,), "fill_value": np.nan}
    ds = xr.Dataset(data, coords=coords)
    ds.attrs.update({
        "warp_ep_sweep": FORMAT, "name": spec.name, "task": spec.task,
        "description": spec.description, "spec": spec.source, "spec_key": spec.key(),
        "seed": spec.seed, "repetitions": spec.repetitions, "device": device,
        "n_instances": n, "shard_size": shard_size, "n_shards": n_shards,
        "design": {"dims": list(design.dims), "shape": list(design.shape),
                   "axes": {k: _jsonable(design.axes[k]) for k in design.grid_params},
                   "sampled": list(design.samples)},
        "params": {k: {"kind": p.kind, "shape": list(p.shape), "doc": p.doc}
                   for k, p in task.params.items()},
        "outputs": {k: task.outputs.get(k, "") for k in task.output_names()},
        "versions": _versions(),
        "created": _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds"),
    })
    tmp = path.parent / f".{path.name}.init-{os.getpid()}-{uuid.uuid4().hex[:8]}"
    held = None
    try:
        with _quiet():
            ds.to_zarr(tmp, mode="w-", compute=False, encoding=enc, zarr_format=3,
                       consolidated=False)
            zarr.consolidate_metadata(str(tmp))
        held = lock(tmp)
        try:
            os.rename(tmp, path)  # replaces an empty directory; fails on a non-empty one
        except OSError as exc:
            raise SweepError(f"{path}: appeared while this run created it ({exc})") from None
    except BaseException:
        if held is not None:
            held.close()
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    return held


def clean_partials(path):
    """Delete the temp files of chunk writes that a kill interrupted."""
    for root, _dirs, files in os.walk(path):
        for f in files:
            if f.endswith(".partial"):
                os.unlink(os.path.join(root, f))


class Writer:
    """The single writer of a store's shards (see the module docstring, point 2)."""

    def __init__(self, path, outputs: dict[str, np.dtype]):
        import zarr

        with _quiet():
            self.group = zarr.open_group(str(path), mode="r+", zarr_format=3)
            self.arrays = {k: self.group[k] for k in outputs}
            self.done_array = self.group["shard_done"]
            # stores made before shard timings existed have no shard_seconds; they still resume
            self.seconds_array = (self.group["shard_seconds"] if "shard_seconds" in self.group
                                  else None)
        self.dtypes = outputs

    def done(self) -> np.ndarray:
        return self.done_array[:] != 0

    def write(self, k: int, start: int, stop: int, outputs: dict[str, np.ndarray],
              seconds: float = float("nan")):
        for name, arr in self.arrays.items():
            arr[start:stop] = np.asarray(outputs[name], dtype=self.dtypes[name])
        if self.seconds_array is not None:
            self.seconds_array[k] = seconds
        self.done_array[k] = 1  # last: the marker (module docstring, point 2)


# --------------------------------------------------------------------------------------------
# reading


def shard_seconds(path) -> np.ndarray:
    """Each shard's task wall time in its worker, s (NaN: not run yet, or a store from before
    shard timings were kept). Where a sweep's time goes: compare their sum over the workers
    with the sweep's wall time (the rest is start-up, the store writes and waiting)."""
    import zarr

    with _quiet():
        group = zarr.open_group(str(path), mode="r", zarr_format=3)
        n = read_attrs(path)["n_shards"]
        return group["shard_seconds"][...] if "shard_seconds" in group else np.full(n, np.nan)


def _open(path):
    import xarray as xr

    if inspect(path) != "store":
        raise InputError("store", str(path), "not a warp_ep sweep store")
    shard = read_attrs(path)["shard_size"]
    chunks = {"instance": shard * max(1, 2**20 // shard)}  # dask chunks of whole zarr chunks
    with _quiet():
        return xr.open_zarr(str(path), consolidated=True, chunks=chunks)


def _loaded(var):
    """A coordinate in memory; numpy StringDType (zarr's vlen strings) as plain ``<U``."""
    var = var.load()
    if var.dtype.kind == "T":
        var = var.copy(data=np.array(var.values.tolist(), dtype=str))
    return var


def open_sweep(path, *, grid: bool = False):
    """Open a sweep store as an xarray.Dataset (lazy, dask-backed); see the module docstring."""
    import xarray as xr

    raw = _open(path)
    attrs = dict(raw.attrs)
    done = raw["shard_done"].values != 0
    complete = bool(done.all())
    ds = raw.drop_vars([v for v in SHARD_VARS if v in raw.variables])
    ds = ds.assign_coords({k: _loaded(ds[k]) for k in ds.coords})  # small; eager for selection
    if not complete:
        mask = xr.DataArray(np.repeat(done, attrs["shard_size"])[: attrs["n_instances"]],
                            dims="instance")
        for name in attrs["outputs"]:
            v = ds[name]
            ds[name] = xr.where(mask, v, np.array(fill_value(v.dtype), dtype=v.dtype),
                                keep_attrs=True)
    attrs.update(complete=complete, shards_done=int(done.sum()))
    ds.attrs = attrs
    return _gridded(ds) if grid else ds


def _gridded(flat):
    import xarray as xr

    attrs = flat.attrs
    design = attrs["design"]
    dims, shape = list(design["dims"]), list(design["shape"])
    coords = {}
    for d, size in zip(dims, shape):
        if d in ("repetition", "sample"):
            coords[d] = (d, np.arange(size))
            continue
        vals = np.asarray(design["axes"][d])
        var = flat[d]
        vals = vals.astype(var.dtype)
        if vals.ndim == 1:
            coords[d] = (d, vals, var.attrs)
        else:
            coords[f"{d}_value"] = ((d,) + var.dims[1:], vals, var.attrs)
    for name in design["sampled"]:
        var = flat[name]
        vals = var.data.reshape(shape + list(var.shape[1:]))[(0,) * (len(dims) - 1)]
        coords[name] = (("sample",) + var.dims[1:], vals, var.attrs)
    for name in attrs["params"]:
        if name not in dims and name not in design["sampled"]:
            var = flat[name]
            coords[name] = (var.dims[1:], var.data[0], var.attrs)
    data = {name: (dims + list(flat[name].dims[1:]),
                   flat[name].data.reshape(shape + list(flat[name].shape[1:])), flat[name].attrs)
            for name in attrs["outputs"]}
    ds = xr.Dataset(data, coords=coords, attrs=attrs)
    if ds.sizes["repetition"] == 1:
        ds = ds.isel(repetition=0, drop=True)
    return ds


def _columns(block) -> dict:
    cols = {}
    for name in ["instance", "repetition", "sample"] + list(block.attrs["params"]) + \
            list(block.attrs["outputs"]):
        if name not in block.variables:
            continue
        if name in block.attrs["outputs"] and block[name].ndim > 1:
            continue  # trajectories stay in the store; the table holds one row per instance
        a = block[name].values
        if a.dtype.kind in "TU":
            a = a.astype(object)
        if a.ndim == 1:
            cols[name] = a
        else:
            for idx in np.ndindex(*a.shape[1:]):
                cols[f"{name}[{','.join(map(str, idx))}]"] = a[(slice(None),) + idx]
    return cols


def export_table(store, path, *, block_rows: int = 2**20) -> Path:
    """Write the per-instance table (indices, params, outputs, status; vector params as
    ``name[i]`` columns) to CSV or Parquet, chosen by ``path``'s extension (.csv, .parquet, .pq).
    Rows of unfinished shards have NaN outputs and status -1. Written in blocks, renamed into
    place at the end; floats are written with round-trip precision."""
    import pandas as pd

    out = Path(path)
    ext = out.suffix.lower()
    if ext not in (".csv", ".parquet", ".pq"):
        raise InputError("path", str(path), "extension must be .csv, .parquet or .pq")
    ds = open_sweep(store)
    n, step = ds.sizes["instance"], max(1, block_rows // ds.attrs["shard_size"]) * ds.attrs["shard_size"]
    tmp = out.parent / f".{out.name}.tmp-{uuid.uuid4().hex[:8]}"
    out.parent.mkdir(parents=True, exist_ok=True)
    writer = None
    try:
        for a in range(0, max(n, 1), step):
            df = pd.DataFrame(_columns(ds.isel(instance=slice(a, a + step)).load()))
            if ext == ".csv":
                df.to_csv(tmp, mode="w" if a == 0 else "a", header=a == 0, index=False)
            else:
                import pyarrow as pa
                import pyarrow.parquet as pq

                table = pa.Table.from_pandas(df, preserve_index=False)
                writer = writer or pq.ParquetWriter(tmp, table.schema)
                writer.write_table(table)
        if writer is not None:
            writer.close()
            writer = None
        os.replace(tmp, out)
    finally:
        if writer is not None:
            writer.close()
        if tmp.exists():
            tmp.unlink()
    return out
