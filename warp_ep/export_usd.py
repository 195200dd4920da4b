"""Export batched joint trajectories to one OpenUSD stage for review in any USD viewer.

:func:`export_usd` writes the motion of ``N`` instances of one :class:`~warp_ep.models.Model`
(a sweep, a posterior sample, ...) side by side into a single ``.usda`` / ``.usdc`` / ``.usd``
stage; :func:`read_body_world_transform` reads a body's pose back (for tests and scripts).

Stage layout
------------
::

    /World                          Xform, the default prim
        ground                      Cube: a thin slab whose top face is the plane z = ground_z
        obstacles/<name>            Xform (+ xformOp:transform if given): "shared" obstacles
            geom                    Cube / Cylinder / Sphere
        instance_0007               Xform, xformOp:translate = the instance's side-by-side offset
                                    custom attributes warp_ep:instance_id, warp_ep:index,
                                    warp_ep:params:<name>, warp_ep:scores:<name>
            <body_name>             Xform per body, ONE op: xformOp:transform (matrix4d) with one
                                    time sample per exported frame
                capsule             Capsule (axis, height, radius, extent), only for bodies with
                                    capsule_radius > 0, placed by xformOp:translate [+ orient]
                                    so that its spine runs capsule_from -> capsule_to
            obstacles/<name>        per-instance copy of every non-shared obstacle
                geom

Bodies are *siblings* under their instance (a flat hierarchy, not the kinematic tree): each
body's ``xformOp:transform`` is its full pose in the model's world frame, from
:func:`warp_ep.models.kinematics.body_transforms`, so a body's stage transform is
``instance offset @ FK pose``. This keeps the hierarchy simple and lets a viewer (or
:func:`read_body_world_transform`) evaluate any body without walking the chain.

Conventions
-----------
* Stage metadata: ``upAxis = "Z"``, ``metersPerUnit = 1`` (SI, like the models),
  ``timeCodesPerSecond = framesPerSecond =`` the exported frame rate, and time code
  ``= t * timeCodesPerSecond`` (so ``t = 0..2 s`` at 1 kHz becomes codes 0..2000 and playback is
  real time). ``startTimeCode`` / ``endTimeCode`` are the first / last frame's code.
* The frame rate of ``t`` is its mean rate ``(F - 1) / (t[-1] - t[0])`` (``t`` need not be
  uniform: codes are ``t * rate``, exact in seconds). With ``fps=`` the trajectories are resampled
  at ``t[0] + k / fps`` by linear interpolation of the joint coordinates (then forward
  kinematics), e.g. ``fps=100`` on a 1 kHz record keeps every 10th frame exactly.
* USD matrices use the row-vector convention (translation in the last row). Every 4x4 this module
  takes or returns (obstacle ``transform``, :func:`read_body_world_transform`) uses the
  column-vector convention of the rest of warp_ep (``x_world = T @ [x, 1]``, translation in
  ``T[:3, 3]``); the transpose happens here.
* All time samples are authored with Sdf-level edits (``Sdf.AttributeSpec.SetTimeSample`` inside
  one ``Sdf.ChangeBlock`` on an anonymous layer, then ``Sdf.Layer.Export``). For 100 instances x
  3 bodies x 2000 frames (600k matrix samples) authoring took ~1.1 s this way against ~3.1-3.8 s
  with one ``UsdAttribute.Set`` per sample (with or without a change block), ~2.6 s against
  ~4.4 s end to end to ``.usdc``; see ``test_sdf_path_is_faster_than_usd_api`` (marked slow) in
  ``tests/test_export_usd.py``.
* The write is atomic: the layer is exported to a hidden temporary file in the target directory
  and moved over ``path`` with :func:`os.replace`; on any failure the temporary file is removed
  and ``path`` is left as it was.
"""

from __future__ import annotations

import os
import re
import time as _time
import uuid
from collections.abc import Mapping, Sequence

import numpy as np

from .errors import InputError
from .models.kinematics import body_transforms
from .models.model import PRISMATIC, Model

SUFFIXES = (".usd", ".usda", ".usdc")
NAMESPACE = "warp_ep"
OBSTACLE_KINDS = ("box", "cylinder", "sphere")
_OBSTACLE_KEYS = {
    "box": {"kind", "name", "center", "size", "transform", "shared", "color"},
    "cylinder": {"kind", "name", "center", "radius", "height", "axis", "transform", "shared",
                 "color"},
    "sphere": {"kind", "name", "center", "radius", "transform", "shared", "color"},
}
_BODY_COLORS = ((0.85, 0.55, 0.40), (0.35, 0.55, 0.85), (0.45, 0.75, 0.45), (0.85, 0.75, 0.35),
                (0.65, 0.45, 0.80), (0.40, 0.75, 0.80))
_GROUND_COLOR = (0.55, 0.55, 0.55)
_OBSTACLE_COLOR = (0.80, 0.25, 0.25)
_SNAP = 1e-6  # time codes / rates this close to an integer are rounded to it


# ---- public API -------------------------------------------------------------------------------

def export_usd(path, model: Model, t, q, *, instance_ids=None, params=None, scores=None,
               spacing=None, obstacles=(), fps=None, ground_z=None,
               instance_obstacles=None) -> dict:
    """Write the trajectories ``q`` (N, F, n) sampled at times ``t`` (F,) to the stage ``path``.

    Parameters
    ----------
    path : str or os.PathLike
        Target file; the extension (``.usda`` text, ``.usdc`` / ``.usd`` binary crate) picks the
        format. Its directory must exist and be writable. An existing file is replaced atomically.
    model : Model
        The model every instance shares.
    t : array (F,)
        Sample times in seconds, finite and strictly increasing.
    q : array (N, F, n)
        Joint coordinates of N instances (``n = model.n_dof``), finite.
    instance_ids : sequence of N distinct ints >= 0, optional
        Names the instance prims ``instance_{id:04d}``; default ``0 .. N-1``.
    params, scores : optional
        Per-instance values stored as custom attributes ``warp_ep:params:<name>`` /
        ``warp_ep:scores:<name>`` on the instance prim. Either a mapping ``name -> values`` with
        values of shape (N,) or (N, k) (a scalar is shared by all instances), or a sequence of N
        mappings ``name -> value``. Values: bool, int, float (NaN allowed), str, or 1-D arrays of
        them. Names that are not USD identifiers are sanitised (``[^A-Za-z0-9_:]`` -> ``_``) and
        keep their original spelling as the attribute's displayName.
    spacing : float or (3,), optional
        Offset between neighbouring instances: a scalar is a distance along +y, a 3-vector the
        offset itself. Default: along +y, 2.2 x the model's posture-independent bounding radius.
    obstacles : sequence of dict
        ``{"kind": "box", "center": (3,), "size": (3,)}``,
        ``{"kind": "cylinder", "center": (3,), "radius": r, "height": h, "axis": "Z"}`` or
        ``{"kind": "sphere", "center": (3,), "radius": r}``, with optional ``"name"``,
        ``"color"`` (3,), ``"transform"`` (4, 4) static or (F, 4, 4) time-sampled (one per
        frame of ``t``, column-vector convention; the shape is placed at ``center`` in that
        moving frame) and ``"shared"`` (default False: a copy under every instance, in the
        instance's frame, i.e. the model's world frame; True: one copy under
        ``/World/obstacles`` in stage coordinates). With ``fps`` resampling a time-sampled
        transform takes the nearest source frame.
    instance_obstacles : sequence of N sequences of dict, optional
        Obstacles of one instance only (e.g. the grasped cylinder, whose time-sampled
        ``transform`` is that instance's simulated pose), in the same form as ``obstacles``
        (``shared`` is ignored), authored under ``instance_<id>/obstacles`` beside the
        instance's non-shared ``obstacles``.
    fps : float, optional
        Export frame rate; default: every frame of ``t`` (see the module docstring).
    ground_z : float, optional
        Height of the ground plane's top face; default just below the model's reach.

    Returns
    -------
    dict
        ``path``, ``n_instances``, ``n_bodies``, ``n_frames`` (exported), ``n_source_frames``,
        ``time_codes_per_second``, ``start_time_code``, ``end_time_code``, ``spacing`` (3,),
        ``instance_paths``, ``n_prims``, ``n_time_samples``, ``bytes`` and ``seconds`` (timings
        of the ``kinematics``, ``author``, ``write`` phases and the ``total``).
    """
    from pxr import Sdf, Vt  # imported lazily: usd-core is only needed for export

    t_start = _time.perf_counter()
    path, ext = _check_path(path)
    if not isinstance(model, Model):
        raise InputError("model", model, "must be a warp_ep Model (see warp_ep.models.get_model)")
    t = _check_times(t)
    n_src = t.shape[0]
    q = _check_q(q, n_src, model)
    n_inst = q.shape[0]
    rate, times, q = _resample(t, q, fps)
    codes = _snap(times * rate)
    ids = _check_instance_ids(instance_ids, n_inst)
    inst_params = _per_instance("params", params, n_inst)
    inst_scores = _per_instance("scores", scores, n_inst)
    radius = bounding_radius(model)
    offsets, spacing_vec = _offsets(spacing, n_inst, radius)
    obs = [_check_obstacle(k, o, n_src) for k, o in enumerate(_as_list("obstacles", obstacles))]
    body_names = [_identifier(name) for name in model.body_names]
    if len(set(body_names)) != len(body_names) or "obstacles" in body_names:
        raise InputError("model", list(model.body_names),
                         "body names must be distinct USD identifiers other than 'obstacles'")
    _unique_names("obstacles", [o["name"] for o in obs if o["shared"]])
    _unique_names("obstacles", [o["name"] for o in obs if not o["shared"]])
    per_inst = [[] for _ in range(n_inst)]
    if instance_obstacles is not None:
        groups = _as_list("instance_obstacles", instance_obstacles)
        if len(groups) != n_inst:
            raise InputError("instance_obstacles", len(groups),
                             f"must hold one list per instance ({n_inst})")
        for i, group in enumerate(groups):
            per_inst[i] = [{**_check_obstacle(k, o, n_src), "shared": False}
                           for k, o in enumerate(_as_list(f"instance_obstacles[{i}]", group))]
            _unique_names(f"instance_obstacles[{i}]",
                          [o["name"] for o in obs if not o["shared"]]
                          + [o["name"] for o in per_inst[i]])
    if ground_z is None:  # the model's own ground (humanoids stand on z = 0), else below it all
        ground_z = model.meta.get("ground_z", -1.05 * radius if radius > 0 else 0.0)
    ground_z = _finite_float("ground_z", ground_z)
    src_frame = _nearest_source_frame(t, times)

    # ---- author everything on an anonymous layer -----------------------------------------------
    seconds = {"kinematics": 0.0}
    t_author = _time.perf_counter()
    layer = Sdf.Layer.CreateAnonymous("warp_ep_export" + ext)
    codes_list = [float(c) for c in codes]
    n_prims = 0
    n_samples = 0
    instance_paths = []
    with Sdf.ChangeBlock():
        root = layer.pseudoRoot
        root.SetInfo("upAxis", "Z")
        root.SetInfo("metersPerUnit", 1.0)
        layer.defaultPrim = "World"
        layer.timeCodesPerSecond = rate
        layer.framesPerSecond = rate
        layer.startTimeCode = codes_list[0]
        layer.endTimeCode = codes_list[-1]
        layer.customLayerData = {NAMESPACE: {
            "model": model.name,
            "body_names": Vt.StringArray(list(model.body_names)),
            "n_instances": n_inst,
            "n_frames": len(codes_list),
            "n_source_frames": n_src,
            "source_t0_s": float(t[0]),
            "source_t1_s": float(t[-1]),
            "spacing_m": Vt.DoubleArray([float(v) for v in spacing_vec]),
            "layout": "flat: /World/instance_<id>/<body> holds the body's pose in the model "
                      "world frame (time-sampled xformOp:transform)",
        }}
        world = _prim(layer, "World", "Xform")
        n_prims += 1
        n_prims += _author_ground(world, offsets, radius, ground_z)
        shared = [o for o in obs if o["shared"]]
        if shared:
            scope = _prim(world, "obstacles", "Scope")
            n_prims += 1
            for o in shared:
                n_prims += _author_obstacle(scope, o, codes_list, src_frame)
                n_samples += len(codes_list) if o["sampled"] else 0
        capsules = [_capsule_placement(model, i) for i in range(model.n_dof)]
        own = [o for o in obs if not o["shared"]]
        for i in range(n_inst):
            t0 = _time.perf_counter()
            rot, pos = body_transforms(model, q[i])  # (K, n, 3, 3), (K, n, 3)
            mats = np.zeros(rot.shape[:-2] + (4, 4))
            mats[..., :3, :3] = np.swapaxes(rot, -1, -2)  # row-vector convention
            mats[..., 3, :3] = pos
            mats[..., 3, 3] = 1.0
            seconds["kinematics"] += _time.perf_counter() - t0
            name = f"instance_{ids[i]:04d}"
            inst = _prim(world, name, "Xform")
            instance_paths.append(str(inst.path))
            n_prims += 1
            _xform_ops(inst, translate=offsets[i])
            _custom(inst, f"{NAMESPACE}:instance_id", int(ids[i]))
            _custom(inst, f"{NAMESPACE}:index", int(i))
            for group, values in (("params", inst_params[i]), ("scores", inst_scores[i])):
                for key, (attr_name, value) in values.items():
                    spec = _custom(inst, f"{NAMESPACE}:{group}:{attr_name}", value)
                    if attr_name != key:
                        spec.displayName = key
            for b, body_name in enumerate(body_names):
                body = _prim(inst, body_name, "Xform")
                n_prims += 1
                _set_samples(body, "xformOp:transform", codes_list, mats[:, b])
                _attr(body, "xformOpOrder", "TokenArray", ["xformOp:transform"], uniform=True)
                n_samples += len(codes_list)
                if capsules[b] is not None:
                    _author_capsule(body, capsules[b], _BODY_COLORS[b % len(_BODY_COLORS)])
                    n_prims += 1
            if own or per_inst[i]:
                scope = _prim(inst, "obstacles", "Scope")
                n_prims += 1
                for o in own + per_inst[i]:
                    n_prims += _author_obstacle(scope, o, codes_list, src_frame)
                    n_samples += len(codes_list) if o["sampled"] else 0
    seconds["author"] = _time.perf_counter() - t_author - seconds["kinematics"]

    # ---- write atomically ----------------------------------------------------------------------
    t_write = _time.perf_counter()
    n_bytes = _atomic_export(layer, path, ext)
    seconds["write"] = _time.perf_counter() - t_write
    seconds["total"] = _time.perf_counter() - t_start
    return {
        "path": path,
        "n_instances": n_inst,
        "n_bodies": model.n_bodies,
        "n_frames": len(codes_list),
        "n_source_frames": n_src,
        "time_codes_per_second": rate,
        "start_time_code": codes_list[0],
        "end_time_code": codes_list[-1],
        "spacing": [float(v) for v in spacing_vec],
        "instance_paths": instance_paths,
        "n_prims": n_prims,
        "n_time_samples": n_samples,
        "bytes": n_bytes,
        "seconds": seconds,
    }


def read_body_world_transform(path, instance_id: int, body_name: str, time: float) -> np.ndarray:
    """Stage (world) transform of ``body_name`` of instance ``instance_id`` at ``time`` seconds.

    ``path`` is a stage file written by :func:`export_usd` (or an open ``Usd.Stage``). Returns a
    4x4 array in the column-vector convention (``T[:3, :3]`` the rotation, ``T[:3, 3]`` the
    origin), i.e. the model-world FK pose moved by the instance's offset. ``time`` is converted
    to a time code with the stage's timeCodesPerSecond; between samples USD interpolates.
    """
    from pxr import Usd, UsdGeom

    stage = path if isinstance(path, Usd.Stage) else _open_stage(path)
    prim_path = f"/World/instance_{int(instance_id):04d}/{_identifier(str(body_name))}"
    prim = stage.GetPrimAtPath(prim_path)
    if not prim.IsValid():
        raise InputError("body_name", (instance_id, body_name), f"no prim at {prim_path}")
    time = _finite_float("time", time)
    code = float(_snap(np.array([time * stage.GetTimeCodesPerSecond()]))[0])
    m = UsdGeom.Xformable(prim).ComputeLocalToWorldTransform(Usd.TimeCode(code))
    return np.array(m, dtype=float).T


def bounding_radius(model: Model) -> float:
    """Posture-independent radius about the world origin of a sphere holding all the geometry."""
    n = model.n_dof
    origin = np.zeros(n)  # bound on |body origin|
    reach = 0.0
    for i in range(n):
        p = int(model.parent[i])
        base = origin[p] if p >= 0 else 0.0
        travel = 0.0
        if model.joint_type[i] == PRISMATIC:
            travel = float(max(abs(model.joint_lower[i]), abs(model.joint_upper[i])))
            if not np.isfinite(travel):
                travel = 0.0
        origin[i] = base + float(np.linalg.norm(model.joint_pos[i])) + travel
        r = float(model.capsule_radius[i])
        if r > 0:
            ends = max(np.linalg.norm(model.capsule_from[i]), np.linalg.norm(model.capsule_to[i]))
            reach = max(reach, origin[i] + float(ends) + r)
    return float(reach)


# ---- validation -------------------------------------------------------------------------------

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


def _finite_float(field: str, value) -> float:
    try:
        out = float(value)
    except (TypeError, ValueError):
        raise InputError(field, value, "must be a number") from None
    if not np.isfinite(out):
        raise InputError(field, value, "must be finite")
    return out


def _vec3(field: str, value, positive: bool = False) -> np.ndarray:
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise InputError(field, value, "must be a 3-vector") from None
    if arr.shape != (3,) or not np.all(np.isfinite(arr)):
        raise InputError(field, value, "must be a finite 3-vector")
    if positive and np.any(arr <= 0):
        raise InputError(field, value, "must be > 0")
    return arr


def _as_list(field: str, value) -> list:
    if value is None:
        return []
    if isinstance(value, Mapping):
        raise InputError(field, value, "must be a sequence of dicts (wrap a single one in a list)")
    try:
        return list(value)
    except TypeError:
        raise InputError(field, value, "must be a sequence of dicts") from None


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
            raise InputError(f"{field}.transform", o["transform"], "must be (4, 4) or (F, 4, 4)") from None
        if tr.shape not in ((4, 4), (n_frames, 4, 4)):
            raise InputError(f"{field}.transform", tr.shape,
                             f"must be (4, 4) or (F, 4, 4) with F = len(t) = {n_frames}")
        if not np.all(np.isfinite(tr)) or not np.allclose(tr[..., 3, :], (0, 0, 0, 1)):
            raise InputError(f"{field}.transform", tr.shape,
                             "must be finite with last row (0, 0, 0, 1) (column-vector convention)")
        out["transform"], out["sampled"] = tr, tr.ndim == 3
    return out


# ---- Sdf authoring ----------------------------------------------------------------------------

def _prim(parent, name: str, type_name: str):
    from pxr import Sdf

    return Sdf.PrimSpec(parent, name, Sdf.SpecifierDef, type_name)


def _attr(prim, name: str, type_name: str, value=None, uniform: bool = False,
          custom: bool = False):
    from pxr import Sdf

    variability = Sdf.VariabilityUniform if uniform else Sdf.VariabilityVarying
    spec = Sdf.AttributeSpec(prim, name, getattr(Sdf.ValueTypeNames, type_name), variability,
                             custom)
    if value is not None:
        spec.default = value
    return spec


def _custom(prim, name: str, value):
    if isinstance(value, tuple):  # (type name, value) from _usd_value
        type_name, value = value
    else:
        type_name = "Int64" if isinstance(value, int) else "Double"
    return _attr(prim, name, type_name, value, custom=True)


def _xform_ops(prim, translate=None, orient=None, scale=None, matrix=None) -> None:
    from pxr import Gf

    order = []
    if matrix is not None:
        _attr(prim, "xformOp:transform", "Matrix4d", Gf.Matrix4d(*np.asarray(matrix).ravel()))
        order.append("xformOp:transform")
    if translate is not None:
        _attr(prim, "xformOp:translate", "Double3", Gf.Vec3d(*map(float, translate)))
        order.append("xformOp:translate")
    if orient is not None:
        _attr(prim, "xformOp:orient", "Quatd", orient)
        order.append("xformOp:orient")
    if scale is not None:
        _attr(prim, "xformOp:scale", "Double3", Gf.Vec3d(*map(float, scale)))
        order.append("xformOp:scale")
    _attr(prim, "xformOpOrder", "TokenArray", order, uniform=True)


def _set_samples(prim, name: str, codes: list[float], mats: np.ndarray):
    """One time-sampled matrix4d attribute; ``mats`` (K, 4, 4) in USD's row-vector convention."""
    from pxr import Vt

    spec = _attr(prim, name, "Matrix4d")
    values = Vt.Matrix4dArray.FromNumpy(np.ascontiguousarray(mats, dtype=float))
    set_sample = spec.SetTimeSample
    for code, m in zip(codes, values):
        set_sample(code, m)
    return spec


def _color(prim, rgb) -> None:
    from pxr import Gf

    _attr(prim, "primvars:displayColor", "Color3fArray", [Gf.Vec3f(*map(float, rgb))])


def _extent(prim, lo, hi) -> None:
    from pxr import Gf

    _attr(prim, "extent", "Float3Array", [Gf.Vec3f(*map(float, lo)), Gf.Vec3f(*map(float, hi))])


def _capsule_placement(model: Model, i: int):
    """(axis token, height, radius, midpoint, orientation quat or None) of body i, or None."""
    from pxr import Gf

    r = float(model.capsule_radius[i])
    if r <= 0:
        return None
    a, b = np.asarray(model.capsule_from[i], float), np.asarray(model.capsule_to[i], float)
    d = b - a
    length = float(np.linalg.norm(d))
    mid = 0.5 * (a + b)
    if length == 0.0:
        return "Z", 0.0, r, mid, None
    k = int(np.argmax(np.abs(d)))
    if np.allclose(np.delete(d, k), 0.0, atol=1e-12 * length):
        return "XYZ"[k], length, r, mid, None  # axis-aligned: no rotation needed
    rot = Gf.Rotation(Gf.Vec3d(0.0, 0.0, 1.0), Gf.Vec3d(*(d / length)))
    return "Z", length, r, mid, rot.GetQuat()


def _author_capsule(body, placement, color) -> None:
    axis, height, r, mid, quat = placement
    cap = _prim(body, "capsule", "Capsule")
    _attr(cap, "axis", "Token", axis, uniform=True)
    _attr(cap, "height", "Double", height)
    _attr(cap, "radius", "Double", r)
    half = np.full(3, r)
    half["XYZ".index(axis)] += height / 2
    _extent(cap, -half, half)
    _color(cap, color)
    _xform_ops(cap, translate=mid, orient=quat)


def _author_ground(world, offsets: np.ndarray, radius: float, ground_z: float) -> int:
    pad = 1.5 * radius if radius > 0 else 1.0
    lo = offsets[:, :2].min(axis=0) - pad
    hi = offsets[:, :2].max(axis=0) + pad
    thick = 0.01
    ground = _prim(world, "ground", "Cube")
    _attr(ground, "size", "Double", 1.0)
    _extent(ground, (-0.5, -0.5, -0.5), (0.5, 0.5, 0.5))
    _color(ground, _GROUND_COLOR)
    centre = ((lo + hi) / 2).tolist() + [ground_z - thick / 2]
    _xform_ops(ground, translate=centre, scale=(hi[0] - lo[0], hi[1] - lo[1], thick))
    return 1


def _author_obstacle(scope, o: dict, codes: list[float], src_frame: np.ndarray) -> int:
    xf = _prim(scope, o["name"], "Xform")
    tr = o["transform"]
    if tr is None:
        _xform_ops(xf)
    elif not o["sampled"]:
        _xform_ops(xf, matrix=tr.T)
    else:
        _set_samples(xf, "xformOp:transform", codes, np.swapaxes(tr[src_frame], -1, -2))
        _attr(xf, "xformOpOrder", "TokenArray", ["xformOp:transform"], uniform=True)
    kind = o["kind"]
    if kind == "box":
        geom = _prim(xf, "geom", "Cube")
        _attr(geom, "size", "Double", 1.0)
        _extent(geom, (-0.5, -0.5, -0.5), (0.5, 0.5, 0.5))
        _xform_ops(geom, translate=o["center"], scale=o["size"])
    elif kind == "cylinder":
        geom = _prim(xf, "geom", "Cylinder")
        _attr(geom, "axis", "Token", o["axis"], uniform=True)
        _attr(geom, "height", "Double", o["height"])
        _attr(geom, "radius", "Double", o["radius"])
        half = np.full(3, o["radius"])
        half["XYZ".index(o["axis"])] = o["height"] / 2
        _extent(geom, -half, half)
        _xform_ops(geom, translate=o["center"])
    else:
        geom = _prim(xf, "geom", "Sphere")
        _attr(geom, "radius", "Double", o["radius"])
        _extent(geom, -np.full(3, o["radius"]), np.full(3, o["radius"]))
        _xform_ops(geom, translate=o["center"])
    _color(geom, o["color"])
    return 2


# ---- files ------------------------------------------------------------------------------------

def _atomic_export(layer, path: str, ext: str) -> int:
    from pxr import Sdf, Tf

    directory, base = os.path.split(path)
    tmp = os.path.join(directory, f".{base}.tmp-{os.getpid()}-{uuid.uuid4().hex[:8]}{ext}")
    try:
        try:
            ok = layer.Export(tmp, comment="written by warp_ep.export_usd")
        except Tf.ErrorException as exc:
            raise InputError("path", path, f"could not write the stage: {exc}") from None
        if not ok or not os.path.isfile(tmp):
            raise InputError("path", path, "could not write the stage")
        n_bytes = os.path.getsize(tmp)
        try:
            os.replace(tmp, path)
        except OSError as exc:
            raise InputError("path", path, f"could not move the stage into place: {exc}") from None
    except BaseException:
        if os.path.exists(tmp):
            os.remove(tmp)
        raise
    stale = Sdf.Layer.Find(path)  # a layer of the old file still open in this process
    if stale is not None:
        stale.Reload(True)
    return n_bytes


def _open_stage(path):
    from pxr import Usd

    try:
        path = os.fspath(path)
    except TypeError:
        raise InputError("path", path, "must be a file path or a Usd.Stage") from None
    if not os.path.isfile(path):
        raise InputError("path", path, "no such file")
    stage = Usd.Stage.Open(path)
    if stage is None:
        raise InputError("path", path, "could not open as a USD stage")
    return stage
