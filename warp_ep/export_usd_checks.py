"""Input checks of warp_ep.export_usd: paths, times, postures, instance ids, per-instance
parameters and scores, obstacles; all run before anything is written and raise
:class:`~warp_ep.errors.InputError` naming the field and the value. Also the resampling of a
trajectory to the stage's time codes."""

from __future__ import annotations

import os
import re
from collections.abc import Mapping, Sequence

import numpy as np

from .errors import InputError
from .models.model import Model
from .validate import finite_float as _finite_float
from .validate import vec3 as _vec3

SUFFIXES = (".usd", ".usda", ".usdc")
OBSTACLE_KINDS = ("box", "cylinder", "sphere")
_OBSTACLE_KEYS = {
    "box": {"kind", "name", "center", "size", "transform", "shared", "color"},
    "cylinder": {"kind", "name", "center", "radius", "height", "axis", "transform", "shared",
                 "color"},
    "sphere": {"kind", "name", "center", "radius", "transform", "shared", "color"},
}
_OBSTACLE_COLOR = (0.80, 0.25, 0.25)
_SNAP = 1e-6  # time codes / rates this close to an integer are rounded to it


def _check_path(path) -> tuple[str, str]:
    try:
        path = os.fspath(path)
    except TypeError:
        raise InputError("path", path, "must be a file path (str or os.PathLike)") from None
    if isinstance(path, bytes):
        path = os.fsdecode(path)
    ext = os.path.splitext(path)[1]
    if ext not in SUFFIXES:
        raise InputError("path", path, f"extension must be one of {list(SUFFIXES)}")
    path = os.path.abspath(path)
    if os.path.isdir(path):
        raise InputError("path", path, "is a directory")
    parent = os.path.dirname(path)
    if not os.path.isdir(parent):
        raise InputError("path", path, f"parent directory {parent!r} does not exist")
    if not os.access(parent, os.W_OK | os.X_OK):
        raise InputError("path", path, f"parent directory {parent!r} is not writable")
    if os.path.exists(path) and not os.access(path, os.W_OK):
        raise InputError("path", path, "exists and is not writable")
    return path, ext


def _check_times(t) -> np.ndarray:
    try:
        arr = np.asarray(t, dtype=float)
    except (TypeError, ValueError):
        raise InputError("t", t, "must be a 1-D array of times in seconds") from None
    if arr.ndim != 1 or arr.shape[0] < 1:
        raise InputError("t", arr.shape, "must be a non-empty 1-D array (F,) of times")
    if not np.all(np.isfinite(arr)):
        raise InputError("t", arr, "must be finite (found NaN or inf)")
    if arr.shape[0] > 1 and not np.all(np.diff(arr) > 0):
        raise InputError("t", arr, "must be strictly increasing")
    return arr


def _check_q(q, n_frames: int, model: Model) -> np.ndarray:
    try:
        arr = np.asarray(q, dtype=float)
    except (TypeError, ValueError):
        raise InputError("q", q, "must be a numeric array (N, F, n)") from None
    want = f"(N, {n_frames}, {model.n_dof}) = (instances, len(t), model.n_dof)"
    if arr.ndim != 3 or arr.shape[0] < 1 or arr.shape[1] != n_frames or arr.shape[2] != model.n_dof:
        raise InputError("q", arr.shape, f"shape must be {want}")
    if not np.all(np.isfinite(arr)):
        raise InputError("q", arr, "must be finite (found NaN or inf)")
    return arr


def _resample(t: np.ndarray, q: np.ndarray, fps) -> tuple[float, np.ndarray, np.ndarray]:
    """(time codes per second, exported times, exported q)."""
    n = t.shape[0]
    if fps is None:
        if n == 1:
            return 24.0, t, q  # a single frame: USD's default rate
        rate = (n - 1) / (t[-1] - t[0])
        return _snap_rate(rate), t, q
    fps = _finite_float("fps", fps)
    if fps <= 0:
        raise InputError("fps", fps, "must be > 0")
    if n == 1:
        return fps, t, q
    k = int(np.floor((t[-1] - t[0]) * fps * (1 + 1e-12) + 1e-9)) + 1
    times = t[0] + np.arange(k) / fps
    times = np.minimum(times, t[-1])
    pos = np.interp(times, t, np.arange(n, dtype=float))
    i0 = np.floor(pos).astype(int)
    w = pos - i0
    up = w > 1 - 1e-9
    i0[up] += 1
    w[up | (w < 1e-9)] = 0.0
    i0 = np.minimum(i0, n - 1)
    i1 = np.minimum(i0 + 1, n - 1)
    q_out = q[:, i0] * (1 - w)[None, :, None] + q[:, i1] * w[None, :, None]
    exact = w == 0.0
    q_out[:, exact] = q[:, i0[exact]]
    times = np.where(exact, t[i0], times)
    return fps, times, q_out


def _nearest_source_frame(t: np.ndarray, times: np.ndarray) -> np.ndarray:
    if t.shape[0] == 1:
        return np.zeros(times.shape[0], dtype=int)
    return np.rint(np.interp(times, t, np.arange(t.shape[0], dtype=float))).astype(int)


def _snap_rate(rate: float) -> float:
    r = round(rate)
    return float(r) if r > 0 and abs(rate - r) < _SNAP * rate else float(rate)


def _snap(codes: np.ndarray) -> np.ndarray:
    r = np.rint(codes)
    return np.where(np.abs(codes - r) < _SNAP, r, codes)


def _check_instance_ids(ids, n: int) -> np.ndarray:
    if ids is None:
        return np.arange(n)
    try:
        arr = np.asarray(ids)
    except (TypeError, ValueError):
        raise InputError("instance_ids", ids, "must be a sequence of ints") from None
    if arr.shape != (n,):
        raise InputError("instance_ids", ids, f"must have one id per instance ({n})")
    if arr.dtype.kind not in "iu":
        if arr.dtype.kind != "f" or not np.all(np.isfinite(arr)) or np.any(arr != np.rint(arr)):
            raise InputError("instance_ids", ids, "must be integers")
        arr = arr.astype(np.int64)
    if np.any(arr < 0):
        raise InputError("instance_ids", ids, "must be >= 0")
    if len(np.unique(arr)) != n:
        raise InputError("instance_ids", ids, "must be distinct")
    return arr.astype(np.int64)


def _per_instance(field: str, values, n: int) -> list[dict]:
    """Normalise params / scores to N dicts ``original name -> (attribute name, value)``."""
    out: list[dict] = [{} for _ in range(n)]
    if values is None:
        return out
    if hasattr(values, "keys") and not isinstance(values, (str, bytes)):
        for key in list(values.keys()):
            col = values[key]
            try:
                arr = np.asarray(col)
            except (TypeError, ValueError):
                raise InputError(f"{field}[{key!r}]", col, "must be array-like") from None
            if arr.ndim == 0:
                per = [arr] * n
            elif arr.shape[0] != n:
                raise InputError(f"{field}[{key!r}]", arr.shape,
                                 f"first axis must have one entry per instance ({n}); "
                                 "a scalar is shared by all")
            else:
                per = list(arr)
            for i in range(n):
                _put(out[i], field, key, per[i])
    elif isinstance(values, Sequence) and not isinstance(values, (str, bytes)):
        if len(values) != n:
            raise InputError(field, f"{len(values)} entries",
                             f"a sequence must hold one mapping per instance ({n})")
        for i, entry in enumerate(values):
            if not isinstance(entry, Mapping):
                raise InputError(f"{field}[{i}]", entry, "must be a mapping name -> value")
            for key, value in entry.items():
                _put(out[i], field, key, value)
    else:
        raise InputError(field, values, "must be a mapping name -> (N,...) values or a "
                                        "sequence of N mappings")
    for i in range(n):
        _unique_names(field, [a for a, _ in out[i].values()])
    return out


def _put(dst: dict, field: str, key, value) -> None:
    if not isinstance(key, str) or not key:
        raise InputError(field, key, "names must be non-empty strings")
    dst[key] = (_identifier(key), _usd_value(f"{field}[{key!r}]", value))


def _usd_value(field: str, value):
    """(Sdf value type name, python value) for a scalar or 1-D array."""
    arr = np.asarray(value)
    if arr.ndim > 1:
        raise InputError(field, value, "per-instance values must be scalars or 1-D arrays")
    kind = arr.dtype.kind
    if kind == "b":
        type_name, conv = "Bool", bool
    elif kind in "iu":
        type_name, conv = "Int64", int
    elif kind == "f":
        type_name, conv = "Double", float
    elif kind in "US":
        type_name, conv = "String", str
    else:
        raise InputError(field, value, "values must be bool, int, float or str (or 1-D arrays)")
    if arr.ndim == 0:
        return type_name, conv(arr.item())
    return type_name + "Array", [conv(v) for v in arr.tolist()]


def _identifier(name: str) -> str:
    from pxr import Sdf

    if Sdf.Path.IsValidNamespacedIdentifier(name):
        return name
    clean = re.sub(r"[^A-Za-z0-9_:]", "_", name).strip(":") or "_"
    clean = re.sub(r":+", ":", clean)
    clean = ":".join(("_" + p if p[0].isdigit() else p) for p in clean.split(":"))
    return clean


def _unique_names(field: str, names: list[str]) -> None:
    seen = set()
    for name in names:
        if name in seen:
            raise InputError(field, name, "names must be distinct (after USD sanitising)")
        seen.add(name)


def _offsets(spacing, n: int, radius: float) -> tuple[np.ndarray, np.ndarray]:
    if spacing is None:
        vec = np.array([0.0, 2.2 * radius if radius > 0 else 1.0, 0.0])
    else:
        try:
            arr = np.asarray(spacing, dtype=float)
        except (TypeError, ValueError):
            raise InputError("spacing", spacing, "must be a number or a 3-vector") from None
        if arr.ndim == 0:
            vec = np.array([0.0, float(arr), 0.0])
        elif arr.shape == (3,):
            vec = arr.copy()
        else:
            raise InputError("spacing", spacing, "must be a number or a 3-vector")
        if not np.all(np.isfinite(vec)):
            raise InputError("spacing", spacing, "must be finite")
    return np.arange(n)[:, None] * vec[None, :], vec


def _check_obstacle(k: int, o, n_frames: int) -> dict:
    field = f"obstacles[{k}]"
    if not isinstance(o, Mapping):
        raise InputError(field, o, "must be a dict with a 'kind'")
    kind = o.get("kind")
    if kind not in OBSTACLE_KINDS:
        raise InputError(f"{field}.kind", kind, f"must be one of {list(OBSTACLE_KINDS)}")
    extra = set(o) - _OBSTACLE_KEYS[kind]
    if extra:
        raise InputError(field, sorted(extra), f"unknown keys for a {kind}; allowed: "
                                               f"{sorted(_OBSTACLE_KEYS[kind])}")
    name = o.get("name", f"obstacle_{k}")
    if not isinstance(name, str) or not name:
        raise InputError(f"{field}.name", name, "must be a non-empty string")
    out = {"kind": kind, "name": _identifier(name).replace(":", "_"),
           "center": _vec3(f"{field}.center", o.get("center", (0.0, 0.0, 0.0))),
           "shared": bool(o.get("shared", False)),
           "color": _vec3(f"{field}.color", o.get("color", _OBSTACLE_COLOR))}
    if kind == "box":
        if "size" not in o:
            raise InputError(f"{field}.size", None, "a box needs size (3,)")
        out["size"] = _vec3(f"{field}.size", o["size"], positive=True)
    else:
        for key in ("radius", "height") if kind == "cylinder" else ("radius",):
            if key not in o:
                raise InputError(f"{field}.{key}", None, f"a {kind} needs {key}")
            out[key] = _finite_float(f"{field}.{key}", o[key])
            if out[key] <= 0:
                raise InputError(f"{field}.{key}", o[key], "must be > 0")
        if kind == "cylinder":
            axis = str(o.get("axis", "Z")).upper()
            if axis not in ("X", "Y", "Z"):
                raise InputError(f"{field}.axis", o.get("axis"), "must be 'X', 'Y' or 'Z'")
            out["axis"] = axis
    out["transform"], out["sampled"] = None, False
    if o.get("transform") is not None:
        try:
            tr = np.asarray(o["transform"], dtype=float)
        except (TypeError, ValueError):
            raise InputError(f"{field}.transform", o["transform"],
                             "must be (4, 4) or (F, 4, 4)") from None
        if tr.shape not in ((4, 4), (n_frames, 4, 4)):
            raise InputError(f"{field}.transform", tr.shape,
                             f"must be (4, 4) or (F, 4, 4) with F = len(t) = {n_frames}")
        if not np.all(np.isfinite(tr)) or not np.allclose(tr[..., 3, :], (0, 0, 0, 1)):
            raise InputError(f"{field}.transform", tr.shape,
                             "must be finite with last row (0, 0, 0, 1) (column-vector convention)")
        out["transform"], out["sampled"] = tr, tr.ndim == 3
    return out
