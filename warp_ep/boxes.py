"""Static axis-aligned boxes the body cannot pass through (host side of kernels/box_contacts.py).

:class:`SolidBox` is one box (centre, half extents, friction coefficient ``mu`` of every
(capsule, box) pair), :class:`BoxContactLaw` the contact constants of the body's capsules
against boxes, and :func:`box_struct` turns both into the kernels' ``BoxContact`` struct.

Boxes are given per run or per instance (:func:`instance_boxes`): ``None`` (no boxes: the
contact is switched off and costs nothing), one :class:`SolidBox` or a sequence of them (every
instance has the same boxes), or a sequence of N entries, each ``None``, a box or a sequence of
boxes (instance ``i`` has its own; instances may have different numbers of boxes).

Contact constants (as for the hand against the cylinder, ``warp_ep.objects.HandContact``, and
for the same reason: the 3-4 g distal phalanges cannot share the 2 kg upper arm's springs), per
capsule from target frequencies and the mass ``m`` of the capsule's body (the box is static, so
the pair's reduced mass is ``m`` itself): the normal spring's linearised stiffness at the
reference penetration ``delta_ref`` is ``m omega_n^2``, i.e. Hunt-Crossley
``k = m omega_n^2 / (1.5 sqrt(delta_ref))``, with ``c_d = 3 zeta_n / (omega_n delta_ref)``
(``zeta_n`` of critical there); the stiction spring ``k_t = m omega_t^2``,
``b_t = 2 zeta_t m omega_t``.
"""

from __future__ import annotations

from dataclasses import dataclass, fields

import numpy as np

from .errors import InputError
from .models import Model
from .models.kinematics import body_transforms, point_world


@dataclass(frozen=True)
class SolidBox:
    """An axis-aligned box in the world: centre (m), half extents (m, each > 0) and the
    friction coefficient of the body's capsules on it."""

    center: tuple
    half_extents: tuple
    friction: float = 0.8  # skin on wood or plastic: 0.5-1.0

    def __post_init__(self):
        center = np.asarray(self.center, dtype=float)
        if center.shape != (3,) or not np.all(np.isfinite(center)):
            raise InputError("box.center", self.center, "must be 3 finite numbers (m)")
        half = np.asarray(self.half_extents, dtype=float)
        if half.shape != (3,) or not np.all(np.isfinite(half)):
            raise InputError("box.half_extents", self.half_extents,
                             "must be 3 finite numbers (m)")
        if np.any(half <= 0):
            k = int(np.flatnonzero(half <= 0)[0])
            raise InputError(f"box.half_extents[{k}]", float(half[k]), "must be > 0 m")
        if not (np.isfinite(self.friction) and self.friction >= 0):
            raise InputError("box.friction", self.friction, "must be finite and >= 0")

    @classmethod
    def from_obstacle(cls, obstacle, friction: float = 0.8) -> "SolidBox":
        """The solid box of a planner obstacle (:class:`warp_ep.plan.Box`: centre, full size)."""
        return cls(center=tuple(float(v) for v in obstacle.center),
                   half_extents=tuple(0.5 * float(v) for v in obstacle.size), friction=friction)

    @property
    def lo(self) -> np.ndarray:
        return np.asarray(self.center, float) - np.asarray(self.half_extents, float)

    @property
    def hi(self) -> np.ndarray:
        return np.asarray(self.center, float) + np.asarray(self.half_extents, float)

    def signed_distance(self, x) -> np.ndarray:
        """sd(x) (..., 3) -> (...): distance from the surface, < 0 inside (kernels' formula)."""
        return _signed_distance(np.asarray(x, float), np.asarray(self.center, float),
                                np.asarray(self.half_extents, float))

    def as_dict(self) -> dict:
        return {"kind": "box", "center": [float(v) for v in self.center],
                "size": [2.0 * float(v) for v in self.half_extents],
                "friction": float(self.friction), "solid": True}


def model_capsules(model: Model) -> dict:
    """Every body with geometry (capsule radius > 0) as a capsule: its body, the segment's ends
    in the body frame, radius and body name (what the renderer draws, and what touches boxes
    and the grasped cylinder)."""
    bodies = np.flatnonzero(model.capsule_radius > 0).astype(np.int32)
    return {"body": bodies, "from": model.capsule_from[bodies],
            "to": model.capsule_to[bodies], "radius": model.capsule_radius[bodies],
            "names": [model.body_names[b] for b in bodies]}


@dataclass(frozen=True)
class BoxContactLaw:
    """Contact constants of the body's capsules against boxes (module docstring)."""

    frequency_hz: float = 80.0  # omega_n / 2 pi at the reference penetration
    reference_penetration: float = 2e-3  # m
    damping_ratio: float = 0.5
    tangential_frequency_hz: float = 60.0
    tangential_damping_ratio: float = 0.7
    #: the contact acts at the two ends of the part of a capsule's axis that penetrates at least
    #: (1 - spread) of its deepest point (kernels/box_contacts.py); in (0, 1)
    spread: float = 0.5
    #: m: a capsule deeper than this in a box at the start posture is an input error
    max_start_penetration: float = 5e-3

    def __post_init__(self):
        for f in fields(self):
            value = getattr(self, f.name)
            if not (np.isfinite(value) and value >= 0):
                raise InputError(f"box_contact.{f.name}", value, "must be finite and >= 0")
        for name in ("frequency_hz", "reference_penetration", "spread"):
            if not getattr(self, name) > 0:
                raise InputError(f"box_contact.{name}", getattr(self, name), "must be > 0")
        if not self.spread < 1:
            raise InputError("box_contact.spread", self.spread, "must be < 1")

    @staticmethod
    def shapes(model: Model) -> dict:
        """The body's capsules (:func:`model_capsules`)."""
        return model_capsules(model)

    def laws(self, model: Model) -> dict:
        """Per-capsule constants k, c_d, k_t, b_t (module docstring)."""
        bodies = self.shapes(model)["body"]
        m = np.maximum(model.body_mass[bodies], 1e-4)
        w_n = 2 * np.pi * self.frequency_hz
        w_t = 2 * np.pi * self.tangential_frequency_hz
        d_ref = self.reference_penetration
        return {"stiffness": m * w_n ** 2 / (1.5 * np.sqrt(d_ref)),
                "damping": np.full(len(bodies), 3.0 * self.damping_ratio / (w_n * d_ref)),
                "tangential_stiffness": m * w_t ** 2,
                "tangential_damping": 2.0 * self.tangential_damping_ratio * m * w_t}


def instance_boxes(boxes, n: int) -> list[tuple[SolidBox, ...]]:
    """The boxes of each of ``n`` instances (see the module docstring for the forms)."""
    if boxes is None:
        return [()] * n
    if isinstance(boxes, SolidBox):
        return [(boxes,)] * n
    entries = list(boxes)
    per_instance = any(e is None or isinstance(e, (list, tuple)) for e in entries)
    if not per_instance:
        _check_boxes("boxes", entries)
        return [tuple(entries)] * n
    if len(entries) != n:
        raise InputError("boxes", len(entries),
                         f"per-instance boxes need one entry per instance ({n})")
    out = []
    for i, e in enumerate(entries):
        group = () if e is None else (e,) if isinstance(e, SolidBox) else tuple(e)
        _check_boxes(f"boxes[{i}]", group)
        out.append(group)
    return out


def _check_boxes(field: str, group) -> None:
    for j, box in enumerate(group):
        if not isinstance(box, SolidBox):
            raise InputError(f"{field}[{j}]", type(box).__name__,
                             "must be a warp_ep.boxes.SolidBox")


def box_arrays(per_instance: list) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Per-instance boxes as padded arrays: centre and half extents (N, W, 3), friction (N, W),
    and which slots hold a box (N, W); W = the most boxes of any instance."""
    n, width = len(per_instance), max((len(g) for g in per_instance), default=0)
    center, half = np.zeros((n, width, 3)), np.ones((n, width, 3))
    friction, used = np.zeros((n, width)), np.zeros((n, width), dtype=bool)
    for i, group in enumerate(per_instance):
        for j, box in enumerate(group):
            center[i, j], half[i, j], friction[i, j] = box.center, box.half_extents, box.friction
            used[i, j] = True
    return center, half, friction, used


def check_start_clear(model: Model, q_initial: np.ndarray, per_instance: list,
                      law: BoxContactLaw, samples: int = 129, chunk: int = 1024) -> None:
    """Raise :class:`InputError` if a capsule starts deeper than ``max_start_penetration`` in a
    box (its axis sampled at ``samples`` points, so a depth is found to within half a sample
    step: 1.7 mm on a 0.43 m thigh): the penalty spring would launch the body. Vectorised over
    the batch (``chunk`` instances at a time)."""
    if not any(per_instance):
        return
    shapes = law.shapes(model)
    center, half, _, used = box_arrays(per_instance)
    q_initial = np.asarray(q_initial, float)
    t = np.linspace(0.0, 1.0, samples)[:, None]
    for lo in range(0, len(per_instance), chunk):
        rows = slice(lo, lo + chunk)
        rot, pos = body_transforms(model, q_initial[rows])
        c_rows, h_rows, u_rows = center[rows], half[rows], used[rows]
        for k, b in enumerate(shapes["body"]):
            a = point_world(rot, pos, b, shapes["from"][k])  # (n, 3)
            c = point_world(rot, pos, b, shapes["to"][k])
            # only (instance, box) pairs the capsule's bounding sphere reaches are sampled
            reach = 0.5 * np.linalg.norm(c - a, axis=-1)[:, None] + shapes["radius"][k]
            near = u_rows & (_signed_distance(0.5 * (a + c)[:, None], c_rows, h_rows) < reach)
            if not near.any():
                continue
            i, j = np.nonzero(near)
            axis = a[i, None] + t * (c - a)[i, None]  # (pairs, T, 3)
            sd = _signed_distance(axis, c_rows[i, j][:, None], h_rows[i, j][:, None])
            depth = shapes["radius"][k] - sd.min(axis=-1)
            bad = np.flatnonzero(depth > law.max_start_penetration)
            if bad.size:
                i, j, d = lo + i[bad[0]], j[bad[0]], depth[bad[0]]
                raise InputError(f"boxes[{i}][{j}]", per_instance[i][j].as_dict(),
                                 f"overlaps body {shapes['names'][k]!r} by {d * 100:.1f} cm at "
                                 f"the start posture of instance {i} (at most "
                                 f"{law.max_start_penetration * 1000:g} mm)")


def _signed_distance(x, center, half):
    """sd of points x (..., 3) from boxes (center, half broadcast against x): < 0 inside."""
    q = np.abs(x - center) - half
    return np.linalg.norm(np.maximum(q, 0.0), axis=-1) + np.minimum(q.max(axis=-1), 0.0)


def box_struct(precision: str, model: Model, n: int, device: str, boxes=None,
               law: BoxContactLaw | None = None):
    """The kernels' BoxContact struct for n instances (no boxes anywhere: disabled, with empty
    arrays); ``boxes`` in any form of :func:`instance_boxes`."""
    from . import simulator as sim

    wp, K = sim.warp(), sim.kernels(precision)
    T = K.types
    per_instance = instance_boxes(boxes, n)
    width = max((len(g) for g in per_instance), default=0)
    bc = K.box_contacts
    c = bc.BoxContact()
    c.enabled = 1 if width > 0 else 0
    law = law or BoxContactLaw()
    c.spread = T.scalar(law.spread)
    rows = n if width > 0 else 0
    capsules = np.zeros(0, dtype=bc.Capsule.numpy_dtype())
    if width > 0:
        shapes = law.shapes(model)
        capsules = np.zeros(len(shapes["body"]), dtype=bc.Capsule.numpy_dtype())
        capsules["body"] = shapes["body"]
        capsules["start"], capsules["end"] = shapes["from"], shapes["to"]
        capsules["radius"] = shapes["radius"]
        for key, value in law.laws(model).items():
            capsules[key] = value
    c.capsules = wp.array(capsules, dtype=bc.Capsule, device=device)
    boxes_np = np.zeros((rows, width), dtype=bc.Box.numpy_dtype())
    if width > 0:  # (unused slots of instances with fewer boxes: never read)
        boxes_np["center"], boxes_np["half"], boxes_np["friction"], _ = box_arrays(per_instance)
    c.n_boxes = sim.to_device(np.array([len(g) for g in per_instance], np.int32)[:rows],
                              wp.int32, device)
    c.boxes = sim.instance_array(boxes_np, bc.Box, device)
    # two contact points (the ends of the touching interval) per (capsule, box)
    n_slots = 2 * len(capsules)
    c.anchor = sim.instance_zeros((rows, n_slots, width), T.vec3, device)
    c.anchored = sim.instance_zeros((rows, n_slots, width), wp.int32, device)
    c.normal_force = sim.instance_zeros((rows, width), T.scalar, device)
    return c, width
