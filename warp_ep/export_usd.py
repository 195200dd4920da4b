"""Export batched joint trajectories to one OpenUSD stage for review in any USD viewer.

(Argument checks and the resampling to time codes are in :mod:`warp_ep.export_usd_checks`.)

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
import time as _time
import uuid

import numpy as np

from .errors import InputError
from .export_usd_checks import (  # noqa: F401  (SUFFIXES, OBSTACLE_KINDS: part of this API)
    _OBSTACLE_COLOR,
    _OBSTACLE_KEYS,
    _SNAP,
    OBSTACLE_KINDS,
    SUFFIXES,
    _check_instance_ids,
    _check_obstacle,
    _check_path,
    _check_q,
    _check_times,
    _identifier,
    _nearest_source_frame,
    _offsets,
    _per_instance,
    _put,
    _resample,
    _snap,
    _snap_rate,
    _unique_names,
    _usd_value,
)
from .models.kinematics import body_transforms
from .models.model import PRISMATIC, Model
from .validate import dict_list as _as_list
from .validate import finite_float as _finite_float

NAMESPACE = "warp_ep"
_BODY_COLORS = ((0.85, 0.55, 0.40), (0.35, 0.55, 0.85), (0.45, 0.75, 0.45), (0.85, 0.75, 0.35),
                (0.65, 0.45, 0.80), (0.40, 0.75, 0.80))
_GROUND_COLOR = (0.55, 0.55, 0.55)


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
