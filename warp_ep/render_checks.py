"""Input checks of warp_ep.render: every argument of a picture or movie is validated here, before
any rendering starts, and a bad one raises :class:`~warp_ep.errors.InputError` naming the field
and the value. Also the scene constants (views, colours) the checks and the renderer share."""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from .errors import InputError
from .models.model import Model
from .validate import positive_float as _positive_float
from .validate import vec3 as _vec3

IMAGE_SUFFIXES = (".png", ".jpg", ".jpeg")
MOVIE_SUFFIXES = (".gif", ".mp4")
VIEWS = {
    # camera direction (from the scene towards the camera), view up, projection
    "side": ((0.0, -1.0, 0.0), (0.0, 0.0, 1.0), "parallel"),
    "front": ((1.0, 0.0, 0.0), (0.0, 0.0, 1.0), "parallel"),
    "iso": ((0.75, -1.0, 0.55), (0.0, 0.0, 1.0), "perspective"),
}
BACKGROUND = (1.0, 1.0, 1.0)
GROUND_COLOR = (0.86, 0.86, 0.84)
OBSTACLE_COLOR = (0.72, 0.53, 0.36)  # a wooden desk
TRAIL_COLOR = (0.15, 0.15, 0.15)
TARGET_COLOR = (0.85, 0.15, 0.15)
BODY_COLOR = (0.20, 0.38, 0.66)  # the movie's bodies
SILHOUETTE_COLOR = (0.10, 0.10, 0.15)
LIGHT_DARK = (0.30, 1.0)  # the span of matplotlib's "Blues" the snapshots use, first to last
VIEW_ANGLE = 30.0  # degrees, perspective views
_MARGIN = 0.08  # fraction of the picture left around the scene


def _check_out_path(field: str, path, suffixes) -> Path:
    try:
        text = os.fspath(path)
    except TypeError:
        raise InputError(field, path, "must be a file path (str or os.PathLike)") from None
    if isinstance(text, bytes):
        text = os.fsdecode(text)
    p = Path(text)
    if p.suffix.lower() not in suffixes:
        raise InputError(field, text, f"extension must be one of {list(suffixes)}")
    p = Path(os.path.abspath(p))
    if p.is_dir():
        raise InputError(field, text, "is a directory")
    if not p.parent.is_dir():
        raise InputError(field, text, f"parent directory {str(p.parent)!r} does not exist")
    if not os.access(p.parent, os.W_OK | os.X_OK):
        raise InputError(field, text, f"parent directory {str(p.parent)!r} is not writable")
    if p.exists() and not os.access(p, os.W_OK):
        raise InputError(field, text, "exists and is not writable")
    return p


def _check_out_dir(field: str, out_dir) -> Path:
    try:
        p = Path(os.path.abspath(os.fspath(out_dir)))
    except TypeError:
        raise InputError(field, out_dir, "must be a folder path") from None
    if p.exists() and not p.is_dir():
        raise InputError(field, str(out_dir), "exists and is not a folder")
    try:
        p.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise InputError(field, str(out_dir), f"cannot create the folder: {exc}") from None
    if not os.access(p, os.W_OK | os.X_OK):
        raise InputError(field, str(out_dir), "is not writable")
    return p


def _check_model(model) -> None:
    if not isinstance(model, Model):
        raise InputError("model", model, "must be a warp_ep Model (see warp_ep.models.get_model)")


def _check_q(field: str, q, model: Model, ndim: int) -> np.ndarray:
    try:
        arr = np.asarray(q, dtype=float)
    except (TypeError, ValueError):
        raise InputError(field, q, "must be a numeric array (K, n)") from None
    if arr.ndim == 1 and ndim == 2:
        arr = arr[None, :]
    if arr.ndim != ndim or arr.shape[0] < 1 or arr.shape[-1] != model.n_dof:
        raise InputError(field, arr.shape, f"shape must be (K, {model.n_dof}) = (frames, n_dof)")
    if not np.all(np.isfinite(arr)):
        raise InputError(field, arr.shape, "must be finite (found NaN or inf: a diverged run?)")
    return arr


def _check_times(t) -> np.ndarray:
    arr = _check_array("t", t, None)
    if arr.ndim != 1 or arr.shape[0] < 1:
        raise InputError("t", arr.shape, "must be a non-empty 1-D array of times")
    if arr.shape[0] > 1 and not np.all(np.diff(arr) > 0):
        raise InputError("t", arr, "must be strictly increasing")
    return arr


def _check_array(field: str, value, shape, finite: bool = True) -> np.ndarray:
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise InputError(field, value, "must be a numeric array") from None
    if shape is not None and arr.shape != tuple(shape):
        raise InputError(field, arr.shape, f"shape must be {tuple(shape)}")
    if finite and not np.all(np.isfinite(arr)):
        raise InputError(field, value, "must be finite")
    return arr


def _check_points(field: str, value, drop_nan: bool = False) -> np.ndarray:
    arr = _check_array(field, value, None, finite=False)
    if arr.ndim == 1:
        arr = arr[None, :]
    if arr.ndim != 2 or arr.shape[1] != 3:
        raise InputError(field, arr.shape, "must be world points (M, 3)")
    if drop_nan:
        arr = arr[np.all(np.isfinite(arr), axis=1)]
    elif not np.all(np.isfinite(arr)):
        raise InputError(field, value, "must be finite")
    return arr


def _check_views(view) -> list[tuple]:
    if isinstance(view, str) or (isinstance(view, (Sequence, np.ndarray))
                                 and len(view) == 3 and not isinstance(view[0], str)
                                 and np.ndim(view[0]) == 0):
        views = [view]
    elif isinstance(view, (Sequence, np.ndarray)) and len(view) >= 1:
        views = list(view)
    else:
        raise InputError("view", view,
                         f"must be one of {list(VIEWS)}, a 3-vector or a list of them")
    out = []
    for v in views:
        if isinstance(v, str):
            if v not in VIEWS:
                raise InputError("view", v, f"must be one of {list(VIEWS)} or a 3-vector")
            out.append(VIEWS[v])
            continue
        try:
            d = np.asarray(v, dtype=float)
        except (TypeError, ValueError):
            raise InputError("view", v, f"must be one of {list(VIEWS)} or a 3-vector") from None
        if d.shape != (3,) or not np.all(np.isfinite(d)) or np.linalg.norm(d) == 0:
            raise InputError("view", v, "a camera direction must be a finite non-zero 3-vector")
        out.append((tuple(d), (0.0, 0.0, 1.0), "perspective"))
    return out


def _snapshot_offsets(spacing, k: int) -> np.ndarray:
    if spacing is None:
        return np.zeros((k, 3))
    try:
        arr = np.asarray(spacing, dtype=float)
    except (TypeError, ValueError):
        raise InputError("spacing", spacing, "must be a number, a 3-vector or (K, 3)") from None
    if not np.all(np.isfinite(arr)):
        raise InputError("spacing", spacing, "must be finite")
    steps = np.arange(k)[:, None]
    if arr.ndim == 0:
        return steps * np.array([float(arr), 0.0, 0.0])
    if arr.shape == (3,):
        return steps * arr
    if arr.shape == (k, 3):
        return arr
    raise InputError("spacing", arr.shape, f"must be a number, a 3-vector or ({k}, 3)")


def _check_window(size) -> tuple[int, int]:
    try:
        w, h = (int(v) for v in size)
    except (TypeError, ValueError):
        raise InputError("window_size", size, "must be (width, height) in pixels") from None
    if not (16 <= w <= 8192 and 16 <= h <= 8192):
        raise InputError("window_size", size, "width and height must be 16 .. 8192 pixels")
    return w, h


def _check_resolution(resolution) -> int:
    if isinstance(resolution, bool) or not isinstance(resolution, (int, np.integer)) \
            or not 6 <= resolution <= 256:
        raise InputError("resolution", resolution, "must be an int in 6 .. 256")
    return int(resolution)


def _check_obstacle(k: int, o) -> dict:
    field = f"obstacles[{k}]"
    if not isinstance(o, dict):
        raise InputError(field, o, "must be a dict with a 'kind'")
    kind = o.get("kind")
    if kind not in ("box", "cylinder", "sphere"):
        raise InputError(f"{field}.kind", kind, "must be 'box', 'cylinder' or 'sphere'")
    if o.get("transform") is not None:
        raise InputError(f"{field}.transform", "...", "moving obstacles are not drawn yet")
    out = {"kind": kind, "center": _vec3(f"{field}.center", o.get("center", (0, 0, 0))),
           "color": tuple(_vec3(f"{field}.color", o.get("color", OBSTACLE_COLOR)))}
    if kind == "box":
        out["size"] = _vec3(f"{field}.size", o.get("size"), positive=True)
    else:
        out["radius"] = _positive_float(f"{field}.radius", o.get("radius"))
    if kind == "cylinder":
        out["height"] = _positive_float(f"{field}.height", o.get("height"))
        axis = str(o.get("axis", "Z")).upper()
        if axis not in ("X", "Y", "Z"):
            raise InputError(f"{field}.axis", o.get("axis"), "must be 'X', 'Y' or 'Z'")
        out["axis"] = axis
        if o.get("direction") is not None:  # any axis direction (a tilted cylinder)
            d = _vec3(f"{field}.direction", o["direction"])
            if np.linalg.norm(d) < 1e-12:
                raise InputError(f"{field}.direction", o["direction"], "must be non-zero")
            out["direction"] = d / np.linalg.norm(d)
    return out


def _check_moving(k: int, o, n_frames: int) -> dict:
    field = f"moving[{k}]"
    if not isinstance(o, dict) or o.get("kind") != "cylinder":
        raise InputError(f"{field}.kind", None if not isinstance(o, dict) else o.get("kind"),
                         "only 'cylinder' is supported")
    tr = np.asarray(o.get("transform"), dtype=float)
    if tr.shape != (n_frames, 4, 4) or not np.all(np.isfinite(tr)):
        raise InputError(f"{field}.transform", tr.shape,
                         f"must be ({n_frames}, 4, 4) finite, one per frame of t")
    return {"kind": "cylinder", "radius": _positive_float(f"{field}.radius", o.get("radius")),
            "height": _positive_float(f"{field}.height", o.get("height")), "transform": tr}
