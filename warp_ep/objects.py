"""The free cylinder of the grasp task and its contact laws (host side).

:class:`Cylinder` describes one solid cylinder per instance (every field a scalar or one value
per instance), :class:`HandContact` the contact law of the hand's capsules against it, scaled
per capsule by the mass of the body it sits on (kernels/object_contacts.py), and
:func:`default_table` the table plane it stands on. :func:`object_structs` turns them into the
kernels' ``FreeBody`` and ``ObjectContact`` structs.

Why per-capsule laws: the distal phalanges weigh 3-4 g, and a contact spring that suits the
0.3 kg palm (or the 0.4 kg cylinder on the table) makes such a light body's explicit integration
unstable at dt = 1 ms (the ground stiction spring of kernels/simd_contacts.py did diverge there).
Each capsule's springs are therefore set from a target frequency with the reduced mass
``m = m_body m_obj / (m_body + m_obj)`` of the pair (``m_obj`` a fixed nominal 0.4 kg, so that
no instance's law depends on the rest of its batch): the normal spring's linearised stiffness
at the reference penetration ``delta_ref`` is ``m omega_n^2`` (Hunt-Crossley
``k = m omega_n^2 / (1.5 sqrt(delta_ref))``, damping ``c_d = 3 zeta_n / (omega_n delta_ref)``,
which is ``zeta_n`` of critical there), the stiction spring ``k_t = m omega_t^2`` with
``b_t = 2 zeta_t m omega_t``.
"""

from __future__ import annotations

from dataclasses import dataclass, fields

import numpy as np

from .ground import Ground
from .boxes import model_capsules
from .errors import InputError
from .models import Model


@dataclass(frozen=True)
class Cylinder:
    """A solid cylinder (axis = its body z axis) per instance. Scalars or one value per
    instance (``position`` etc. (3,) or (N, 3); ``orientation`` a unit quaternion x, y, z, w,
    body to world)."""

    mass: object = 0.4  # kg
    radius: object = 0.03  # m
    height: object = 0.12  # m
    position: object = (0.0, 0.0, 0.06)  # centre of mass, world, m
    orientation: object = (0.0, 0.0, 0.0, 1.0)
    velocity: object = (0.0, 0.0, 0.0)  # m/s
    angular_velocity: object = (0.0, 0.0, 0.0)  # rad/s, world

    def __post_init__(self):
        for name in ("mass", "radius", "height"):
            value = np.asarray(getattr(self, name), dtype=float)
            bad = ~(np.isfinite(value) & (value > 0))
            if bad.any():
                v = value.flat[int(np.flatnonzero(bad.ravel())[0])]
                raise InputError(f"cylinder.{name}", float(v), "must be a finite number > 0")
        for name, size in (("position", 3), ("orientation", 4), ("velocity", 3),
                           ("angular_velocity", 3)):
            value = np.asarray(getattr(self, name), dtype=float)
            if value.shape[-1:] != (size,) or not np.all(np.isfinite(value)):
                raise InputError(f"cylinder.{name}", getattr(self, name),
                                 f"must be {size} finite numbers (or one row per instance)")
        norms = np.linalg.norm(np.asarray(self.orientation, dtype=float), axis=-1)
        if np.any(np.abs(norms - 1.0) > 1e-6):
            raise InputError("cylinder.orientation", self.orientation,
                             "must be a unit quaternion (x, y, z, w)")

    def per_instance(self, n: int) -> dict:
        """Every field broadcast to n instances."""
        out = {}
        for f in fields(self):
            value = np.asarray(getattr(self, f.name), dtype=float)
            shape = (n,) if value.ndim == 0 or f.name in ("mass", "radius", "height") \
                else (n, value.shape[-1])
            try:
                out[f.name] = np.array(np.broadcast_to(value, shape))
            except ValueError:
                raise InputError(f"cylinder.{f.name}", value.shape,
                                 f"cannot be broadcast to {shape}") from None
        return out

    def select(self, index, n: int) -> "Cylinder":
        """The cylinders of instances ``index`` of a batch of ``n``."""
        return Cylinder(**{k: v[index] for k, v in self.per_instance(n).items()})

    def inertia(self) -> np.ndarray:
        """Principal moments (Ix, Iy, Iz) about the centre of mass, per instance (N, 3)."""
        m, r, h = (np.atleast_1d(np.asarray(getattr(self, k), dtype=float))
                   for k in ("mass", "radius", "height"))
        side = m * (3 * r ** 2 + h ** 2) / 12.0
        return np.stack(np.broadcast_arrays(side, side, 0.5 * m * r ** 2), axis=-1)


@dataclass(frozen=True)
class HandContact:
    """Contact law of the hand capsules against the cylinder (module docstring)."""

    friction: float = 1.0  # mu of skin on the object (dry skin on plastic/metal: 0.5-1.2)
    frequency_hz: float = 80.0  # omega_n / 2 pi at the reference penetration
    reference_penetration: float = 2e-3  # m
    damping_ratio: float = 0.5
    tangential_frequency_hz: float = 60.0
    tangential_damping_ratio: float = 0.7
    #: the object mass (kg) the reduced masses are taken with: a fixed nominal value, so that
    #: an instance's contact law does not depend on the other cylinders of its batch
    object_mass: float = 0.4

    def __post_init__(self):
        for f in fields(self):
            value = getattr(self, f.name)
            if not (np.isfinite(value) and value >= 0):
                raise InputError(f"hand_contact.{f.name}", value, "must be finite and >= 0")
        for name in ("frequency_hz", "reference_penetration", "object_mass"):
            if not getattr(self, name) > 0:
                raise InputError(f"hand_contact.{name}", getattr(self, name), "must be > 0")

    def shapes(self, model: Model) -> dict:
        """The hand's capsules: every body with geometry (capsule radius > 0), or those of
        them named in ``model.meta["grasp_bodies"]`` (the humanoid: right forearm and hand)."""
        capsules = model_capsules(model)
        if "grasp_bodies" not in model.meta:
            return capsules
        keep = np.isin(capsules["names"], model.meta["grasp_bodies"])
        return {k: (np.asarray(v)[keep] if k != "names" else
                    [n for n, kept in zip(v, keep) if kept]) for k, v in capsules.items()}

    def laws(self, model: Model) -> dict:
        """Per-capsule contact constants (against an object of ``object_mass``)."""
        bodies = self.shapes(model)["body"]
        m_body = np.maximum(model.body_mass[bodies], 1e-4)
        m = m_body * self.object_mass / (m_body + self.object_mass)
        w_n = 2 * np.pi * self.frequency_hz
        w_t = 2 * np.pi * self.tangential_frequency_hz
        d_ref = self.reference_penetration
        n = len(bodies)
        return {"stiffness": m * w_n ** 2 / (1.5 * np.sqrt(d_ref)),
                "damping": np.full(n, 3.0 * self.damping_ratio / (w_n * d_ref)),
                "friction": np.full(n, self.friction),
                "tangential_stiffness": m * w_t ** 2,
                "tangential_damping": 2.0 * self.tangential_damping_ratio * m * w_t}


def default_table(height: float = 0.0, friction: float = 0.6) -> Ground:
    """A horizontal table top at ``height`` m. Its stiction spring (per rim point) is softer
    than the ground's default, which is made for a 70 kg body's feet: with 16 rim points the
    0.4 kg cylinder's tangential modes stay well inside the stability region at dt = 1 ms."""
    return Ground(offset=height, stiffness=2e6, damping=3.0, friction=friction,
                  tangential_stiffness=2e3, tangential_damping=10.0)


def pose_matrices(pose: np.ndarray) -> np.ndarray:
    """(F, 4, 4) column-vector transforms of poses (F, 7): position and quaternion x, y, z, w."""
    x, y, z, w = pose[:, 3], pose[:, 4], pose[:, 5], pose[:, 6]
    T = np.zeros((len(pose), 4, 4))
    T[:, 0] = np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w),
                        pose[:, 0]], -1)
    T[:, 1] = np.stack([2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w),
                        pose[:, 1]], -1)
    T[:, 2] = np.stack([2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y),
                        pose[:, 2]], -1)
    T[:, 3, 3] = 1.0
    return T


def quat_axis(quat: np.ndarray) -> np.ndarray:
    """The body z axis (a cylinder's axis) of quaternions (..., 4) x, y, z, w."""
    x, y, z, w = np.moveaxis(np.asarray(quat, dtype=float), -1, 0)
    return np.stack([2 * (x * z + y * w), 2 * (y * z - x * w), 1 - 2 * (x * x + y * y)], -1)


RIM_POINTS = 8  # contact points on each rim of the cylinder against the table


def object_structs(precision: str, model: Model, n: int, device: str,
                   cylinder: Cylinder | None, table: Ground | None,
                   hand_contact: HandContact | None):
    """The kernels' (FreeBody, ObjectContact) structs for n instances (cylinder None: both
    disabled, with empty arrays)."""
    from . import simulator as sim

    wp, K = sim.warp(), sim.kernels(precision)
    T = K.types
    quat = K.free_body.quat
    b = K.free_body.FreeBody()
    c = K.object_contacts.ObjectContact()
    rows = n if cylinder is not None else 0
    values = cylinder.per_instance(n) if cylinder is not None else None

    def arr(key, dtype, width=0, scale=1.0):
        if values is None:
            return sim.to_device(np.zeros((0, width) if width else 0), dtype, device)
        return sim.to_device(values[key] * scale, dtype, device)

    b.enabled = 0 if cylinder is None else 1
    b.mass, b.radius = arr("mass", T.scalar), arr("radius", T.scalar)
    b.half_height = arr("height", T.scalar, scale=0.5)
    b.pos, b.rot = arr("position", T.vec3, 3), arr("orientation", quat, 4)
    b.vel, b.omega = arr("velocity", T.vec3, 3), arr("angular_velocity", T.vec3, 3)
    b.force = wp.zeros(rows, dtype=T.vec3, device=device)
    b.torque = wp.zeros(rows, dtype=T.vec3, device=device)

    c.enabled = b.enabled
    c.body = b
    hc = hand_contact or HandContact()
    shapes = hc.shapes(model) if cylinder is not None else None
    n_shapes = 0 if shapes is None else len(shapes["body"])
    c.n_shapes = n_shapes
    if shapes is None:
        shapes = {"body": np.zeros(0), "from": np.zeros((0, 3)), "to": np.zeros((0, 3)),
                  "radius": np.zeros(0)}
        laws = {k: np.zeros(0) for k in ("stiffness", "damping", "friction",
                                         "tangential_stiffness", "tangential_damping")}
    else:
        laws = hc.laws(model)
    c.shape_body = sim.to_device(shapes["body"], wp.int32, device)
    c.shape_from = sim.to_device(shapes["from"], T.vec3, device)
    c.shape_to = sim.to_device(shapes["to"], T.vec3, device)
    c.shape_radius = sim.to_device(shapes["radius"], T.scalar, device)
    for key, value in laws.items():
        setattr(c, key, sim.to_device(value, T.scalar, device))
    c.anchor = wp.zeros((rows, n_shapes), dtype=T.vec3, device=device)
    c.anchored = wp.zeros((rows, n_shapes), dtype=wp.int32, device=device)
    c.normal_force = wp.zeros((rows, n_shapes), dtype=T.scalar, device=device)
    c.hand_force = wp.zeros(rows, dtype=T.vec3, device=device)

    c.table_enabled = 0 if (table is None or cylinder is None) else 1
    g = table or default_table()
    normal = np.asarray(g.normal, dtype=float)
    c.table_normal = T.vec3(*(normal / np.linalg.norm(normal)))
    c.table_offset = T.scalar(g.offset)
    c.table_stiffness, c.table_damping = T.scalar(g.stiffness), T.scalar(g.damping)
    c.table_friction = T.scalar(g.friction)
    c.table_tangential_stiffness = T.scalar(g.tangential_stiffness)
    c.table_tangential_damping = T.scalar(g.tangential_damping)
    c.n_rim = RIM_POINTS
    c.table_anchor = wp.zeros((rows, 2 * RIM_POINTS), dtype=T.vec3, device=device)
    c.table_anchored = wp.zeros((rows, 2 * RIM_POINTS), dtype=wp.int32, device=device)
    c.table_force = wp.zeros(rows, dtype=T.scalar, device=device)
    return b, c
