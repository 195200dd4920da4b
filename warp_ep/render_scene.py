"""Scene geometry of warp_ep.render: the segment capsules of a posture, obstacles, the ground
slab, snapshot colours, captions and the camera placement."""

from __future__ import annotations

import os

import numpy as np

from .errors import InputError
from .models.kinematics import point_world
from .models.model import Model
from .render_checks import (
    _MARGIN,
    BACKGROUND,
    GROUND_COLOR,
    LIGHT_DARK,
    TARGET_COLOR,
    TRAIL_COLOR,
    VIEW_ANGLE,
)
from .validate import finite_float as _finite_float


def _pyvista():
    if not os.environ.get("DISPLAY") and not os.environ.get("WAYLAND_DISPLAY"):
        os.environ.setdefault("VTK_DEFAULT_OPENGL_WINDOW", "vtkEGLRenderWindow")
    import pyvista as pv

    pv.OFF_SCREEN = True
    return pv



class _CapsuleSet:
    """The capsules of every body as one triangle mesh in body frames, moved per posture."""

    def __init__(self, model: Model, resolution: int):
        pv = _pyvista()
        self.model = model
        points, normals, faces, bodies = [], [], [], []
        n_points = 0
        for i in range(model.n_dof):
            r = float(model.capsule_radius[i])
            if r <= 0:
                continue
            a = np.asarray(model.capsule_from[i], float)
            b = np.asarray(model.capsule_to[i], float)
            d = b - a
            length = float(np.linalg.norm(d))
            direction = d / length if length > 0 else np.array([1.0, 0.0, 0.0])
            cap = pv.Capsule(center=(a + b) / 2, direction=direction, radius=r,
                             cylinder_length=length, resolution=resolution)
            cap = cap.triangulate().clean().compute_normals(auto_orient_normals=True,
                                                             split_vertices=False)
            tri = np.asarray(cap.faces).reshape(-1, 4)[:, 1:]
            points.append(np.asarray(cap.points, float))
            normals.append(np.asarray(cap.point_data["Normals"], float))
            faces.append(tri + n_points)
            bodies.append(np.full(cap.n_points, i))
            n_points += cap.n_points
        if not points:
            raise InputError("model", model.name, "has no body with a capsule to draw")
        self.points = np.concatenate(points)
        self.normals = np.concatenate(normals)
        self.body = np.concatenate(bodies)
        tri = np.concatenate(faces)
        self.faces = np.column_stack([np.full(len(tri), 3), tri]).ravel()
        self._pv = pv

    def world_points(self, rot: np.ndarray, pos: np.ndarray) -> np.ndarray:
        """Mesh points (..., P, 3) for body rotations (..., n, 3, 3) and origins (..., n, 3)."""
        r = rot[..., self.body, :, :]
        return np.einsum("...pij,pj->...pi", r, self.points) + pos[..., self.body, :]

    def mesh(self, rot: np.ndarray, pos: np.ndarray, offset=None, inflate: float = 0.0):
        mesh = self._pv.PolyData(self.points.copy(), self.faces.copy())
        self.update(mesh, rot, pos, offset, inflate)
        return mesh

    def update(self, mesh, rot: np.ndarray, pos: np.ndarray, offset=None,
               inflate: float = 0.0) -> None:
        normals = np.einsum("pij,pj->pi", rot[self.body], self.normals)
        pts = self.world_points(rot, pos) + inflate * normals
        if offset is not None:
            pts = pts + np.asarray(offset, float)
        mesh.points = pts
        mesh.point_data["Normals"] = normals
        mesh.point_data.active_normals_name = "Normals"

    @staticmethod
    def endpoints(model: Model, rot: np.ndarray, pos: np.ndarray) -> np.ndarray:
        """World capsule end points (..., 2 m, 3) of the m bodies with geometry."""
        out = []
        for i in np.flatnonzero(model.capsule_radius > 0):
            out.append(point_world(rot, pos, int(i), model.capsule_from[i]))
            out.append(point_world(rot, pos, int(i), model.capsule_to[i]))
        return np.stack(out, axis=-2)


def _obstacle_mesh(pv, o: dict):
    c = o["center"]
    if o["kind"] == "box":
        s = o["size"]
        return pv.Box(bounds=(c[0] - s[0] / 2, c[0] + s[0] / 2, c[1] - s[1] / 2, c[1] + s[1] / 2,
                              c[2] - s[2] / 2, c[2] + s[2] / 2))
    if o["kind"] == "cylinder":
        axis = o.get("direction", np.eye(3)["XYZ".index(o["axis"])])
        return pv.Cylinder(center=c, direction=axis, radius=o["radius"], height=o["height"],
                           resolution=48)
    return pv.Sphere(center=c, radius=o["radius"], theta_resolution=36, phi_resolution=24)


def _obstacle_corners(o: dict) -> np.ndarray:
    c = o["center"]
    if o["kind"] == "box":
        half = o["size"] / 2
    elif o["kind"] == "cylinder" and "direction" in o:
        half = np.full(3, np.hypot(o["radius"], o["height"] / 2))
    elif o["kind"] == "cylinder":
        half = np.full(3, o["radius"])
        half["XYZ".index(o["axis"])] = o["height"] / 2
    else:
        half = np.full(3, o["radius"])
    signs = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)])
    return c + signs * half


def _add_scene(plotter, pv, obs, trail, targets, extent, r_max, slab) -> None:
    for o in obs:
        plotter.add_mesh(_obstacle_mesh(pv, o), color=o["color"], specular=0.1, ambient=0.2,
                         smooth_shading=o["kind"] != "box", reset_camera=False, render=False)
    if trail is not None and len(trail) >= 2:
        plotter.add_mesh(pv.lines_from_points(trail), color=TRAIL_COLOR, line_width=2,
                         lighting=False, reset_camera=False, render=False)
    if targets is not None:
        radius = max(0.6 * r_max, 0.008 * extent)
        for p in targets:
            plotter.add_mesh(pv.Sphere(center=p, radius=radius), color=TARGET_COLOR,
                             smooth_shading=True, reset_camera=False, render=False)
    if slab is not None:
        plotter.add_mesh(pv.Box(bounds=slab), color=GROUND_COLOR, ambient=0.3, diffuse=0.7,
                         reset_camera=False, render=False)


def _ground_slab(cloud: np.ndarray, extent: float, ground_z: float) -> tuple:
    """Bounds of the ground slab: under everything drawn, a little wider; top face at ground_z."""
    lo, hi = cloud.min(axis=0), cloud.max(axis=0)
    pad, thick = 0.1 * extent, 0.01 * extent
    return (lo[0] - pad, hi[0] + pad, lo[1] - pad, hi[1] + pad, ground_z - thick, ground_z)


def _box_corners(bounds) -> np.ndarray:
    x0, x1, y0, y1, z0, z1 = bounds
    return np.array([[x, y, z] for x in (x0, x1) for y in (y0, y1) for z in (z0, z1)], float)


def _ground_z(model: Model, cloud: np.ndarray, ground_z) -> float:
    if ground_z is not None:
        return _finite_float("ground_z", ground_z)
    if "ground_z" in model.meta:
        return float(model.meta["ground_z"])
    lo, hi = cloud[:, 2].min(), cloud[:, 2].max()
    return float(lo - 0.03 * max(hi - lo, 1e-3))


def _time_colors(k: int) -> list[tuple[float, float, float]]:
    from matplotlib import colormaps

    cmap = colormaps["Blues"]
    values = np.linspace(*LIGHT_DARK, k) if k > 1 else [LIGHT_DARK[1]]
    return [tuple(float(c) for c in cmap(v)[:3]) for v in values]


def _times_caption(times) -> str:
    k = len(times)
    shown = [f"{t:.2f}" for t in times] if k <= 10 else \
        [f"{times[0]:.2f}", f"{times[1]:.2f}", "...", f"{times[-1]:.2f}"]
    return f"snapshots at t = {', '.join(shown)} s (light to dark)"


def _text_strip(text: str, width: int, height: int) -> np.ndarray:
    """A line of black text, centred on a strip of background colour ``height`` px tall (the
    text's cap height is about half of it), in matplotlib's DejaVu Sans."""
    from matplotlib import font_manager
    from PIL import Image, ImageDraw, ImageFont

    size = max(8, int(0.62 * height))
    try:
        font = ImageFont.truetype(font_manager.findfont("DejaVu Sans"), size)
    except OSError:
        font = ImageFont.load_default()
    bg = tuple(int(round(255 * c)) for c in BACKGROUND)
    probe = ImageDraw.Draw(Image.new("RGB", (1, 1)))
    box = probe.textbbox((0, 0), text, font=font)
    w = max(width, box[2] - box[0] + 2 * size)
    strip = Image.new("RGB", (w, int(1.5 * height)), bg)
    draw = ImageDraw.Draw(strip)
    draw.text((w / 2, strip.height / 2), text, font=font, fill=(0, 0, 0), anchor="mm")
    return np.asarray(strip)


def _looks_along_plane_normal(model: Model, direction, projection) -> bool:
    if model.planar_axes is None or projection != "parallel":
        return False
    normal = np.ones(3)
    normal[list(model.planar_axes)] = 0.0
    d = np.asarray(direction, float)
    return bool(abs(d @ normal) / np.linalg.norm(d) > 0.999)


def _place_camera(plotter, cloud, direction, up, projection, aspect) -> None:
    """Aim the current renderer's camera so that every point of ``cloud`` is in the picture."""
    back = np.asarray(direction, float)
    back = back / np.linalg.norm(back)
    forward = -back
    right = np.cross(forward, up)
    if np.linalg.norm(right) < 1e-9:  # looking straight up or down: pick another up
        right = np.cross(forward, (0.0, 1.0, 0.0))
    right /= np.linalg.norm(right)
    view_up = np.cross(right, forward)
    x, y, z = cloud @ right, cloud @ view_up, cloud @ forward
    cx, cy, cz = (x.min() + x.max()) / 2, (y.min() + y.max()) / 2, (z.min() + z.max()) / 2
    half_w = max((x.max() - x.min()) / 2, 1e-3)
    half_h = max((y.max() - y.min()) / 2, 1e-3)
    half_d = max((z.max() - z.min()) / 2, 1e-3)
    scale = max(half_h, half_w / aspect) / (1 - 2 * _MARGIN)
    focal = cx * right + cy * view_up + cz * forward
    cam = plotter.camera
    if projection == "parallel":
        cam.parallel_projection = True
        cam.parallel_scale = scale
        distance = 4 * half_d + 4 * scale
    else:
        cam.parallel_projection = False
        cam.view_angle = VIEW_ANGLE
        distance = scale / np.tan(np.radians(VIEW_ANGLE / 2)) + half_d
    cam.focal_point = tuple(focal)
    cam.position = tuple(focal + distance * back)
    cam.up = tuple(view_up)
    plotter.renderer.ResetCameraClippingRange()
