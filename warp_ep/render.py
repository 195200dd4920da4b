"""Off-screen pictures of runs with pyvista: stroboscopic posture snapshots and movies.

(The argument checks and scene constants are in :mod:`warp_ep.render_checks`, the scene
geometry (capsules, obstacles, ground, camera) in :mod:`warp_ep.render_scene`.)

:func:`strobe` draws one model at several postures in one picture, the way the paper shows its
results (Gu & Ballard Figs. 5 and 6: the arm reaching, and reaching around a desk; Fig. 9: a
humanoid walking, seen from two views; Fig. 10: a hand grasping a cylinder). Every body with a
capsule (``model.capsule_radius > 0``) is drawn as a capsule (a cylinder with hemispherical caps)
along ``capsule_from -> capsule_to`` in its body frame, placed by the host forward kinematics
:func:`warp_ep.models.kinematics.body_transforms`; bodies without geometry are not drawn. Nothing
here knows about a particular model, so a humanoid or a hand is drawn the same way.

:func:`movie` writes a GIF or MP4 of one trajectory, :func:`render_run` both pictures of one
instance of a run folder, :func:`pick_frames` chooses the snapshot frames.

Conventions
-----------
* World frame of the models: z up. Views (``view=``): ``"side"`` looks along +y (the camera on the
  -y side, +x to the right, z up: the x-z task plane of the planar arm face on, a walk along +x
  runs to the right), ``"front"`` looks along -x (camera at +x, +y to the right), ``"iso"`` from
  the front-right and above, in perspective. A 3-vector is a custom camera direction (from the
  scene towards the camera). A sequence of views draws one row per view, top to bottom (Fig. 9).
* ``side`` and ``front`` use a parallel (orthographic) projection, like a drawing. Snapshots are
  coloured by time from light (first) to dark (last), and a later snapshot is drawn in front of an
  earlier one: each is moved towards the camera by ``k * d`` (``d`` = 2.2 x the largest capsule
  radius when the view looks along the normal of a planar model's task plane, which does not
  change a parallel projection; else a hair's breadth, only to break ties between coincident
  surfaces).
* ``spacing`` moves snapshot ``k`` by ``k * spacing`` (a scalar is a distance along +x; a
  3-vector the step itself; a ``(K, 3)`` array one offset per snapshot), to spread postures that
  would overlap, e.g. walking in place. Trails and targets are not moved.
* Obstacles use the dicts of :func:`warp_ep.export_usd.export_usd` (``box``: ``center``, ``size``;
  ``cylinder``: ``center``, ``radius``, ``height``, ``axis`` (or ``direction``, any 3-vector);
  ``sphere``: ``center``, ``radius``;
  optional ``color``; ``transform`` is not supported here). The ground is a thin light slab whose
  top face is ``ground_z`` (default: ``model.meta["ground_z"]`` if the model has it, else just
  below everything drawn).
* Title and time caption are set in matplotlib's DejaVu Sans (with Pillow) above and below the
  3-D picture, which is cropped to the drawing (``crop=True``), so the file size follows the
  scene's shape; several views are stacked, each cropped on its own.
* Every file is written atomically: to a temporary file in the target folder, then moved over the
  target with :func:`os.replace`; on failure the target is left as it was.

Off-screen rendering
--------------------
pyvista renders into an off-screen window (``pyvista.OFF_SCREEN = True``). The VTK wheels from
PyPI (>= 9.4) choose the OpenGL window at run time: X11 when a display is there, else EGL, else
OSMesa. With no ``DISPLAY`` this module asks for EGL directly (``VTK_DEFAULT_OPENGL_WINDOW=
vtkEGLRenderWindow``, unless already set) so VTK does not first warn about the missing X server.
EGL needs the system's libEGL with a Mesa driver (Debian: ``libegl1``, ``libegl-mesa0``,
``libgl1-mesa-dri``, ``libgbm1``), which renders on the CPU (llvmpipe) without any GPU or X
server. :func:`rendering_backend` says what is used; a render that produced no picture raises
:class:`RenderError` naming those packages.
"""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

import numpy as np

from .errors import InputError, WarpEPError
from .models.kinematics import body_transforms
from .models.model import Model
from .render_checks import (
    BACKGROUND,
    BODY_COLOR,
    IMAGE_SUFFIXES,
    MOVIE_SUFFIXES,
    OBSTACLE_COLOR,
    SILHOUETTE_COLOR,
    TRAIL_COLOR,
    _check_array,
    _check_model,
    _check_moving,
    _check_obstacle,
    _check_out_dir,
    _check_out_path,
    _check_points,
    _check_q,
    _check_resolution,
    _check_times,
    _check_views,
    _check_window,
    _snapshot_offsets,
)
from .render_scene import (
    _add_scene,
    _box_corners,
    _CapsuleSet,
    _ground_slab,
    _ground_z,
    _looks_along_plane_normal,
    _obstacle_corners,
    _place_camera,
    _pyvista,
    _text_strip,
    _time_colors,
    _times_caption,
)
from .validate import dict_list as _as_list
from .validate import positive_float as _positive_float


class RenderError(WarpEPError, RuntimeError):
    """Off-screen rendering did not work on this machine."""


# ---- public API -------------------------------------------------------------------------------

def strobe(model: Model, q_frames, path, *, obstacles=(), view="side", spacing=None, title=None,
           times=None, trail=None, targets=None, ground=True, ground_z=None, outline=True,
           crop=True, window_size=(1200, 900), resolution=24) -> Path:
    """Draw the postures ``q_frames`` (K, n) of ``model`` in one picture at ``path`` (.png/.jpg).

    Parameters
    ----------
    q_frames : array (K, n)
        The snapshot postures, first to last (coloured light to dark), finite.
    obstacles : sequence of dict
        Boxes, cylinders and spheres, see the module docstring.
    view : "side", "front", "iso", a 3-vector, or a sequence of these (one row each)
    spacing : None, float, (3,) or (K, 3)
        Offsets of the snapshots, see the module docstring.
    title : str, optional
        Printed above the picture.
    times : array (K,), optional
        The snapshots' times in s, printed under the picture ("snapshots at t = ... s (light to
        dark)").
    trail : array (M, 3), optional
        A world path to draw as a thin dark line (e.g. the hand path); NaN rows are dropped.
    targets : array (P, 3) or (3,), optional
        Points to mark with small red spheres (e.g. reach targets).
    ground, ground_z : draw the ground slab, and the height of its top face.
    outline : draw a thin dark outline around every snapshot (keeps overlapping postures apart).
    crop : trim the background around the drawing (leaving a margin of 3 % of the picture).
    window_size : (width, height) of the picture in pixels (of each row, for several views).
    resolution : facets around each capsule.

    Returns the path written.
    """
    path = _check_out_path("path", path, IMAGE_SUFFIXES)
    _check_model(model)
    q = _check_q("q_frames", q_frames, model, ndim=2)
    k = q.shape[0]
    views = _check_views(view)
    offsets = _snapshot_offsets(spacing, k)
    times = None if times is None else _check_array("times", times, (k,))
    trail_pts = None if trail is None else _check_points("trail", trail, drop_nan=True)
    target_pts = None if targets is None else _check_points("targets", targets)
    obs = [_check_obstacle(i, o) for i, o in enumerate(_as_list("obstacles", obstacles))]
    width, height = _check_window(window_size)
    resolution = _check_resolution(resolution)

    pv = _pyvista()
    geom = _CapsuleSet(model, resolution)
    rot, pos = body_transforms(model, q)
    snap_pts = [geom.world_points(rot[j], pos[j]) + offsets[j] for j in range(k)]
    cloud = [np.concatenate(snap_pts)] + [_obstacle_corners(o) for o in obs]
    if trail_pts is not None and len(trail_pts):
        cloud.append(trail_pts)
    if target_pts is not None:
        cloud.append(target_pts)
    cloud = np.concatenate(cloud)
    r_max = float(model.capsule_radius.max())
    extent = float(np.ptp(cloud, axis=0).max()) or 1.0
    slab = _ground_slab(cloud, extent, _ground_z(model, cloud, ground_z)) if ground else None
    view_cloud = cloud if slab is None else np.concatenate([cloud, _box_corners(slab)])
    colors = _time_colors(k)
    outline = 0.0 if not outline else max(0.1 * float(model.capsule_radius[
        model.capsule_radius > 0].min()), 0.0015 * extent)

    r_min = float(model.capsule_radius[model.capsule_radius > 0].min())
    # facets of coincident capsule caps turned by different joint angles cut through each other
    # by up to the chord sag r (1 - cos(pi / resolution)): a tie-break must clear that
    sag = r_max * (1 - np.cos(np.pi / resolution))
    outline = max(0.1 * r_min, 0.0015 * extent) if outline else 0.0

    rows = []
    for row, (direction, up, projection) in enumerate(views):
        plotter = pv.Plotter(off_screen=True, window_size=(width, height))
        try:
            plotter.set_background(BACKGROUND)
            layer = 2.2 * r_max if _looks_along_plane_normal(model, direction, projection) \
                else 3 * sag + 1e-4 * extent
            toward_camera = np.asarray(direction) / np.linalg.norm(direction)
            for j in range(k):
                shift = offsets[j] + j * layer * toward_camera
                plotter.add_mesh(geom.mesh(rot[j], pos[j], shift), color=colors[j],
                                 smooth_shading=True, specular=0.25, specular_power=20,
                                 diffuse=0.85, ambient=0.15, render=False)
                if outline > 0:  # an "inverted hull": a fattened back-face-only dark copy
                    plotter.add_mesh(geom.mesh(rot[j], pos[j], shift, inflate=outline),
                                     color=SILHOUETTE_COLOR, culling="front", lighting=False,
                                     render=False)
            front = k * layer * toward_camera  # trail and targets in front of every snapshot
            _add_scene(plotter, pv, obs,
                       None if trail_pts is None else trail_pts + front,
                       None if target_pts is None else target_pts + front,
                       extent, r_max, slab)
            _place_camera(plotter, view_cloud, direction, up, projection, width / height)
            image = _screenshot(plotter)
        finally:
            plotter.close()
        rows.append(_crop(image) if crop else image)
    text_width = max(r.shape[1] for r in rows)
    if title:
        rows.insert(0, _text_strip(str(title), text_width, height=max(24, height // 22)))
    if times is not None:
        rows.append(_text_strip(_times_caption(times), text_width, height=max(16, height // 34)))
    image = _stack_rows(rows)
    _atomic_write(path, lambda tmp: _write_image(tmp, image))
    return path


def movie(model: Model, t, q, path, *, fps=30, obstacles=(), view="side", trail=None,
          targets=None, ground=True, ground_z=None, title=None, window_size=(768, 576),
          resolution=20, moving=()) -> dict:
    """Write a movie of the trajectory ``q`` (F, n) at times ``t`` (F,) to ``path`` (.gif/.mp4).

    The movie plays in real time: frame ``k`` shows the posture at ``t[0] + k / fps``, linearly
    interpolated between recorded frames, for ``k = 0 .. floor((t[-1] - t[0]) * fps)``; each
    frame prints its time ``t = ... s`` (so no two GIF frames are identical and merged). The
    camera is fixed and frames the whole motion. ``trail`` (F, 3), given with the frames of ``t``,
    is drawn up to the current time. ``moving``: free bodies (the grasped cylinder) as dicts
    ``{"kind": "cylinder", "radius", "height", "transform": (F, 4, 4)}`` (its pose at the
    frames of ``t``, column-vector convention; the nearest recorded frame is shown). MP4 needs
    the ``imageio-ffmpeg`` package.

    Returns ``{"path", "n_frames", "fps", "seconds"}``.
    """
    import time as _time

    t_start = _time.perf_counter()
    path = _check_out_path("path", path, MOVIE_SUFFIXES)
    _check_model(model)
    t = _check_times(t)
    q = _check_q("q", q, model, ndim=2)
    if q.shape[0] != t.shape[0]:
        raise InputError("q", q.shape, f"must have one posture per time: ({t.shape[0]}, n)")
    fps = _positive_float("fps", fps)
    views = _check_views(view)
    if len(views) != 1:
        raise InputError("view", view, "a movie has one view")
    direction, up, projection = views[0]
    trail_pts = None
    if trail is not None:
        trail_pts = _check_array("trail", trail, (t.shape[0], 3), finite=False)
    target_pts = None if targets is None else _check_points("targets", targets)
    obs = [_check_obstacle(i, o) for i, o in enumerate(_as_list("obstacles", obstacles))]
    bodies = [_check_moving(i, o, t.shape[0]) for i, o in enumerate(_as_list("moving", moving))]
    width, height = _check_window(window_size)
    if path.suffix == ".mp4":
        width, height = 16 * max(1, round(width / 16)), 16 * max(1, round(height / 16))
        _ffmpeg()
    resolution = _check_resolution(resolution)

    n_frames = int(np.floor((t[-1] - t[0]) * fps + 1e-9)) + 1
    times = np.minimum(t[0] + np.arange(n_frames) / fps, t[-1])
    qf = np.stack([np.interp(times, t, q[:, i]) for i in range(q.shape[1])], axis=-1)
    pv = _pyvista()
    geom = _CapsuleSet(model, resolution)
    rot, pos = body_transforms(model, qf)
    all_pts = geom.world_points(rot, pos).reshape(-1, 3)
    cloud = [all_pts] + [_obstacle_corners(o) for o in obs] \
        + [o["transform"][:, :3, 3] for o in bodies]
    if trail_pts is not None:
        cloud.append(trail_pts[np.all(np.isfinite(trail_pts), axis=1)])
    if target_pts is not None:
        cloud.append(target_pts)
    cloud = np.concatenate(cloud)
    extent = float(np.ptp(cloud, axis=0).max()) or 1.0
    r_max = float(model.capsule_radius.max())
    slab = _ground_slab(cloud, extent, _ground_z(model, cloud, ground_z)) if ground else None
    view_cloud = cloud if slab is None else np.concatenate([cloud, _box_corners(slab)])

    frames = []
    plotter = pv.Plotter(off_screen=True, window_size=(width, height))
    try:
        plotter.set_background(BACKGROUND)
        # as in strobe: a planar model seen face on is drawn in front of the obstacles
        front = np.asarray(direction, float) / np.linalg.norm(direction) * (
            2.2 * r_max if _looks_along_plane_normal(model, direction, projection) else 0.0)
        if target_pts is not None:
            target_pts = target_pts + front
        if trail_pts is not None:
            trail_pts = trail_pts + front
        mesh = geom.mesh(rot[0], pos[0], front)
        plotter.add_mesh(mesh, color=BODY_COLOR, smooth_shading=True, specular=0.25,
                         specular_power=20, diffuse=0.85, ambient=0.15, render=False)
        _add_scene(plotter, pv, obs, None, target_pts, extent, r_max, slab)
        _place_camera(plotter, view_cloud, direction, up, projection, width / height)
        if title:
            plotter.add_text(str(title), position="upper_edge", font_size=12, color="black")
        clock = plotter.add_text("", position="lower_left", font_size=11, color="black")
        actors = [plotter.add_mesh(pv.Cylinder(center=(0, 0, 0), direction=(0, 0, 1),
                                               radius=o["radius"], height=o["height"],
                                               resolution=48),
                                   color=OBSTACLE_COLOR, smooth_shading=True, reset_camera=False,
                                   render=False) for o in bodies]
        source = np.clip(np.searchsorted(t, times), 0, len(t) - 1)
        trail_actor = None
        for f in range(n_frames):
            geom.update(mesh, rot[f], pos[f], front)
            for actor, o in zip(actors, bodies):
                actor.user_matrix = o["transform"][source[f]]
            clock.SetText(0, f"t = {times[f]:.2f} s")  # corner 0: lower left
            if trail_pts is not None:
                if trail_actor is not None:
                    plotter.remove_actor(trail_actor, render=False)
                    trail_actor = None
                upto = trail_pts[: int(np.searchsorted(t, times[f], side="right"))]
                upto = upto[np.all(np.isfinite(upto), axis=1)]
                if len(upto) >= 2:
                    trail_actor = plotter.add_mesh(pv.lines_from_points(upto),
                                                   color=TRAIL_COLOR, line_width=2,
                                                   lighting=False, reset_camera=False, render=False)
            frames.append(_screenshot(plotter))
    finally:
        plotter.close()
    _atomic_write(path, lambda tmp: _write_movie(tmp, frames, fps))
    return {"path": path, "n_frames": n_frames, "fps": fps,
            "seconds": _time.perf_counter() - t_start}


def render_run(run_dir, out_dir, *, instance=0, movie_format="gif", make_movie=True,
               n_snapshots=6, view="side", fps=30) -> list[Path]:
    """Pictures of one instance of a run folder: ``strobe_<i>.png`` (and ``movie_<i>.<fmt>``).

    The snapshots are chosen by :func:`pick_frames` over the recorded frames up to the last
    finite one (a diverged instance is drawn until it diverged); the hand path and the target
    are drawn, and the run's obstacle. ``out_dir`` is created if it does not exist. Returns the
    paths written.
    """
    from .models import get_model
    from .runfolder import load_run

    try:
        meta, traj = load_run(run_dir)
    except InputError as err:
        raise InputError("run_dir", str(run_dir), err.why) from None
    try:
        model = get_model(meta["model"]["name"], **(meta["model"].get("options") or {}))
    except (KeyError, TypeError) as err:
        raise InputError("run_dir", str(run_dir), f"run.json has no usable model ({err})") from None
    n_inst = len(traj)
    if isinstance(instance, bool) or not isinstance(instance, (int, np.integer)) \
            or not 0 <= int(instance) < n_inst:
        raise InputError("instance", instance, f"must be an instance index 0 .. {n_inst - 1}")
    instance = int(instance)
    if make_movie and ("." + str(movie_format).lstrip(".")) not in MOVIE_SUFFIXES:
        raise InputError("movie_format", movie_format, f"must be one of {['gif', 'mp4']}")
    out = _check_out_dir("out_dir", out_dir)

    q = np.asarray(traj.q[instance], dtype=float)
    finite = np.all(np.isfinite(q), axis=1)
    if not finite.any():
        raise InputError("instance", instance, "has no finite posture to draw")
    last = int(np.flatnonzero(finite)[-1])
    t, q = np.asarray(traj.t, float)[: last + 1], q[: last + 1]
    hand = np.asarray(traj.hand[instance], float)[: last + 1]
    obstacle = (meta.get("options") or {}).get("obstacle")
    obstacles = [obstacle] if obstacle else []
    inst = meta["instances"][instance] if instance < len(meta.get("instances", [])) else {}
    target = inst.get("target")
    targets = None if target is None else np.asarray(target, float)[None, :]
    status = inst.get("status", traj.status_names[instance])
    err = (inst.get("scores") or {}).get("final_error")
    label = f"{model.name}, instance {instance} ({status}"
    label += f", final error {1000 * err:.3g} mm)" if isinstance(err, (int, float)) else ")"

    frames = pick_frames(model, q, n_snapshots)
    cylinder = _run_cylinder(inst, traj, instance, last)
    snapshot_obstacles = list(obstacles)
    moving = []
    if cylinder is not None:  # a grasp run: the free cylinder at each snapshot, and moving
        from .objects import pose_matrices, quat_axis

        pose = cylinder.pop("pose")
        for f in frames:
            snapshot_obstacles.append({"kind": "cylinder", "center": pose[f, :3],
                                       "direction": quat_axis(pose[f, 3:]), **cylinder})
        moving = [{"kind": "cylinder", "transform": pose_matrices(pose), **cylinder}]
    written = [strobe(model, q[frames], out / f"strobe_{instance:04d}.png",
                      obstacles=snapshot_obstacles, view=view, title=label, times=t[frames],
                      trail=hand, targets=targets)]
    if make_movie:
        info = movie(model, t, q, out / f"movie_{instance:04d}.{str(movie_format).lstrip('.')}",
                     fps=fps, obstacles=obstacles, view=view, trail=hand, targets=targets,
                     title=label, moving=moving)
        written.append(info["path"])
    return written


def _run_cylinder(inst: dict, traj, instance: int, last: int) -> dict | None:
    """radius, height and recorded pose (frames 0..last) of a grasp run's free cylinder."""
    pose = np.asarray(getattr(traj, "object_pose", np.zeros((0, 0, 7))), dtype=float)
    if pose.size == 0 or not np.all(np.isfinite(pose[instance, : last + 1])):
        return None
    cyl = inst.get("cylinder") or {}
    return {"radius": float(cyl.get("radius", 0.02)), "height": float(cyl.get("height", 0.12)),
            "pose": pose[instance, : last + 1]}


def pick_frames(model: Model, q, k: int, *, mode="path") -> np.ndarray:
    """``k`` frame indices of ``q`` (F, n) for a strobe picture, first and last frame included.

    ``mode="path"`` spaces them evenly along the distance travelled by the capsule end points
    (so a reach that settles early is not drawn as a pile of final postures; the last index is the
    first frame within 0.5 % of the end of the motion); ``mode="time"`` evenly in frames.
    """
    q = _check_q("q", q, model, ndim=2)
    if isinstance(k, bool) or not isinstance(k, (int, np.integer)) or k < 1:
        raise InputError("k", k, "must be a positive int")
    n = q.shape[0]
    if mode not in ("path", "time"):
        raise InputError("mode", mode, "must be 'path' or 'time'")
    if k == 1:
        return np.array([n - 1])
    if mode == "time" or n <= k:
        return np.unique(np.rint(np.linspace(0, n - 1, k)).astype(int))
    rot, pos = body_transforms(model, q)
    pts = _CapsuleSet.endpoints(model, rot, pos)  # (F, m, 3)
    s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(pts, axis=0), axis=-1).sum(-1))])
    if s[-1] <= 0:
        return np.unique(np.rint(np.linspace(0, n - 1, k)).astype(int))
    end = int(np.searchsorted(s, 0.995 * s[-1]))
    idx = np.searchsorted(s[: end + 1], np.linspace(0.0, s[end], k))
    idx = np.clip(idx, 0, end)
    idx[0], idx[-1] = 0, end
    return np.unique(idx)


def rendering_backend() -> str:
    """The OpenGL window class and renderer used off screen, e.g. ``vtkEGLRenderWindow (llvmpipe
    ...)``; raises :class:`RenderError` if nothing can be rendered."""
    pv = _pyvista()
    plotter = pv.Plotter(off_screen=True, window_size=(32, 32))
    try:
        plotter.add_mesh(pv.Sphere(), color="black")
        _screenshot(plotter)
        win = plotter.ren_win
        renderer = ""
        for line in win.ReportCapabilities().splitlines():
            if "renderer string" in line:
                renderer = line.split(":", 1)[1].strip()
        return f"{win.GetClassName()} ({renderer})" if renderer else win.GetClassName()
    finally:
        plotter.close()


# ---- rendering plumbing -----------------------------------------------------------------------

def _screenshot(plotter) -> np.ndarray:
    try:
        plotter.render()
        image = plotter.screenshot(None, return_img=True)
    except Exception as exc:  # VTK raises assorted errors when it has no OpenGL context
        raise RenderError(_no_gl(f"{type(exc).__name__}: {exc}")) from exc
    image = np.asarray(image)
    if image.ndim != 3 or image.size == 0 or float(image.std()) == 0.0:
        raise RenderError(_no_gl("the rendered picture is blank"))
    return image[..., :3].copy()


def _stack_rows(rows: list[np.ndarray]) -> np.ndarray:
    """Stack pictures top to bottom, each centred on a background-coloured canvas."""
    if len(rows) == 1:
        return rows[0]
    width = max(r.shape[1] for r in rows)
    bg = (np.asarray(BACKGROUND) * 255).astype(np.uint8)
    out = []
    for r in rows:
        canvas = np.empty((r.shape[0], width, 3), dtype=np.uint8)
        canvas[:] = bg
        left = (width - r.shape[1]) // 2
        canvas[:, left:left + r.shape[1]] = r
        out.append(canvas)
    return np.concatenate(out, axis=0)


def _crop(image: np.ndarray, margin: float = 0.03) -> np.ndarray:
    """Trim rows and columns of pure background colour, keeping a margin."""
    bg = np.asarray(BACKGROUND) * 255
    ink = np.any(np.abs(image.astype(float) - bg) > 8, axis=-1)
    rows, cols = np.flatnonzero(ink.any(axis=1)), np.flatnonzero(ink.any(axis=0))
    if not len(rows):
        return image
    pad = int(round(margin * max(image.shape[:2])))
    r0, r1 = max(rows[0] - pad, 0), min(rows[-1] + pad + 1, image.shape[0])
    c0, c1 = max(cols[0] - pad, 0), min(cols[-1] + pad + 1, image.shape[1])
    return np.ascontiguousarray(image[r0:r1, c0:c1])


def _no_gl(why: str) -> str:
    return (f"off-screen rendering failed ({why}); pyvista/VTK needs an OpenGL driver: on Debian "
            "install libegl1 libegl-mesa0 libgl1-mesa-dri libgbm1 (EGL, CPU rendering) or "
            "libosmesa6, or run under a display")


def _write_image(tmp: str, image: np.ndarray) -> None:
    import imageio.v3 as iio

    ext = os.path.splitext(tmp)[1]
    iio.imwrite(tmp, image, extension=ext)


def _write_movie(tmp: str, frames: list[np.ndarray], fps: float) -> None:
    ext = os.path.splitext(tmp)[1]
    if ext == ".gif":
        from PIL import Image

        images = [Image.fromarray(f).quantize(colors=255, method=Image.Quantize.MEDIANCUT,
                                              dither=Image.Dither.NONE) for f in frames]
        images[0].save(tmp, format="GIF", save_all=True, append_images=images[1:],
                       duration=max(10, int(round(1000 / fps))), loop=0, optimize=False)
    else:
        import imageio.v2 as iio2

        with iio2.get_writer(tmp, format="FFMPEG", mode="I", fps=fps, codec="libx264",
                             quality=7, pixelformat="yuv420p", macro_block_size=16) as writer:
            for f in frames:
                writer.append_data(f)


def _ffmpeg() -> None:
    try:
        import imageio_ffmpeg  # noqa: F401
    except ImportError:
        raise InputError("path", ".mp4", "MP4 needs the imageio-ffmpeg package (pip install "
                                         "imageio-ffmpeg); write a .gif instead") from None


def _atomic_write(path: Path, write) -> None:
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=path.suffix)
    os.close(fd)
    try:
        write(tmp)
        os.chmod(tmp, 0o644)  # mkstemp makes it private
        os.replace(tmp, path)
    except OSError as exc:
        raise InputError("path", str(path), f"could not write: {exc}") from None
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)
