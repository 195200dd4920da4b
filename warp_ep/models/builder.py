"""ModelBuilder: add bodies, joints and springs in Python, get a validated :class:`Model`.

Builders are the only way models are made, so every model gets the same checks: parents
precede children, masses and inertias are physical, joint limits are ordered, and each spring's
length is strictly monotone in the joint it spans over that joint's whole range (a spring whose
line passes through the joint axis has no moment arm there and cannot hold the joint).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import ModelError
from . import kinematics
from .model import PRISMATIC, REVOLUTE, Model


@dataclass
class _Body:
    name: str
    parent: int
    joint_type: int
    axis: np.ndarray
    pos: np.ndarray
    rot: np.ndarray
    lower: float
    upper: float
    mass: float
    com: np.ndarray
    inertia: np.ndarray
    capsule: tuple[np.ndarray, np.ndarray, float] | None
    q_initial: float
    armature: float = 0.0


@dataclass
class _Spring:
    name: str
    body_a: int
    point_a: np.ndarray
    body_b: int
    point_b: np.ndarray
    stiffness: float
    damping: float


def _vec3(value, what: str) -> np.ndarray:
    arr = np.asarray(value, dtype=float)
    if arr.shape != (3,) or not np.all(np.isfinite(arr)):
        raise ModelError(f"{what} must be three finite numbers, got {value!r}")
    return arr


class ModelBuilder:
    """Collects bodies and springs, then :meth:`build` validates and freezes them."""

    def __init__(self, name: str, gravity=(0.0, 0.0, -9.81)):
        self.name = name
        self.gravity = _vec3(gravity, "gravity")
        self._bodies: list[_Body] = []
        self._springs: list[_Spring] = []
        self._contacts: list[tuple] = []

    # ---- bodies --------------------------------------------------------------------------
    def add_body(self, name: str, parent: int, *, joint_type: int = REVOLUTE,
                 axis=(0.0, 0.0, 1.0), pos=(0.0, 0.0, 0.0), rot=None,
                 limits=(-np.pi, np.pi), mass: float = 0.0, com=(0.0, 0.0, 0.0),
                 inertia=None, capsule=None, q_initial: float = 0.0,
                 armature: float = 0.0) -> int:
        """Add a body joined to ``parent`` (-1 = world) by one joint; returns its index.

        ``inertia`` is a 3-vector of principal moments or a 3x3 matrix about the centre of mass
        in the body frame; ``capsule`` is ``(from, to, radius)`` in the body frame;
        ``armature`` (kg m^2, or kg for a prismatic joint) is added to the joint's diagonal
        entry of the mass matrix (Model.joint_armature).
        """
        if name in (b.name for b in self._bodies):
            raise ModelError(f"body name {name!r} is used twice in model {self.name!r}")
        if not -1 <= parent < len(self._bodies):
            raise ModelError(f"body {name!r}: parent {parent} must be -1 or an earlier body")
        if joint_type not in (REVOLUTE, PRISMATIC):
            raise ModelError(f"body {name!r}: joint_type {joint_type!r} is not revolute/prismatic")
        axis = _vec3(axis, f"body {name!r} axis")
        norm = np.linalg.norm(axis)
        if norm < 1e-12:
            raise ModelError(f"body {name!r}: joint axis {axis.tolist()} is zero")
        rot = np.eye(3) if rot is None else np.asarray(rot, dtype=float)
        if rot.shape != (3, 3) or not np.allclose(rot @ rot.T, np.eye(3), atol=1e-9) \
                or np.linalg.det(rot) < 0:
            raise ModelError(f"body {name!r}: rot must be a proper 3x3 rotation matrix")
        lower, upper = float(limits[0]), float(limits[1])
        if not lower < upper:
            raise ModelError(f"body {name!r}: joint limits {limits!r} must satisfy lower < upper")
        if not (np.isfinite(mass) and mass >= 0.0):
            raise ModelError(f"body {name!r}: mass {mass!r} must be finite and >= 0")
        if not (np.isfinite(armature) and armature >= 0.0):
            raise ModelError(f"body {name!r}: armature {armature!r} must be finite and >= 0")
        if inertia is None:
            inertia = np.zeros((3, 3))
        inertia = np.asarray(inertia, dtype=float)
        if inertia.shape == (3,):
            inertia = np.diag(inertia)
        if inertia.shape != (3, 3) or not np.allclose(inertia, inertia.T) \
                or np.linalg.eigvalsh(inertia).min() < -1e-12:
            raise ModelError(f"body {name!r}: inertia must be symmetric positive semi-definite")
        if capsule is not None:
            c_from, c_to, radius = capsule
            capsule = (_vec3(c_from, f"body {name!r} capsule from"),
                       _vec3(c_to, f"body {name!r} capsule to"), float(radius))
            if not capsule[2] > 0:
                raise ModelError(f"body {name!r}: capsule radius {radius!r} must be > 0")
        self._bodies.append(_Body(name, parent, joint_type, axis / norm,
                                  _vec3(pos, f"body {name!r} pos"), rot, lower, upper,
                                  float(mass), _vec3(com, f"body {name!r} com"), inertia,
                                  capsule, float(q_initial), float(armature)))
        return len(self._bodies) - 1

    def body_index(self, name: str) -> int:
        for i, b in enumerate(self._bodies):
            if b.name == name:
                return i
        raise ModelError(f"model {self.name!r} has no body named {name!r}")

    # ---- springs -------------------------------------------------------------------------
    def add_spring(self, name: str, body_a: int, point_a, body_b: int, point_b,
                   stiffness: float, damping: float) -> int:
        """A damped spring (paper Eq. 6) from a point on body_a (-1: world) to one on body_b."""
        if not (np.isfinite(stiffness) and stiffness >= 0):
            raise ModelError(f"spring {name!r}: stiffness K={stiffness!r} must be finite and >= 0")
        if not (np.isfinite(damping) and damping >= 0):
            raise ModelError(f"spring {name!r}: damping B={damping!r} must be finite and >= 0")
        self._springs.append(_Spring(name, body_a, _vec3(point_a, f"spring {name!r} point_a"),
                                     body_b, _vec3(point_b, f"spring {name!r} point_b"),
                                     float(stiffness), float(damping)))
        return len(self._springs) - 1

    # ---- contact spheres ------------------------------------------------------------------
    def add_contact_sphere(self, name: str, body: int, point, radius: float) -> int:
        """A sphere fixed to ``body`` (centre in the body frame) that touches the ground and
        obstacles: heels, toes, fingertips."""
        if not 0 <= body < len(self._bodies):
            raise ModelError(f"contact {name!r}: body {body} out of range")
        if not (np.isfinite(radius) and radius > 0):
            raise ModelError(f"contact {name!r}: radius {radius!r} must be > 0")
        self._contacts.append((name, body, _vec3(point, f"contact {name!r} point"),
                               float(radius)))
        return len(self._contacts) - 1

    # ---- build ---------------------------------------------------------------------------
    def build(self, *, end_effector: tuple[str, tuple], planar_axes=None,
              description: str = "", meta: dict | None = None,
              check_springs: bool = True) -> Model:
        if not self._bodies:
            raise ModelError(f"model {self.name!r} has no bodies")
        bodies, springs = self._bodies, self._springs
        n = len(bodies)
        parent = np.array([b.parent for b in bodies], dtype=np.int32)
        spring_dof = []
        for s in springs:
            if not 0 <= s.body_b < n or not -1 <= s.body_a < n:
                raise ModelError(f"spring {s.name!r}: bodies ({s.body_a}, {s.body_b}) out of range")
            # The spring spans exactly the joints on the path from body_a down to body_b.
            path, j = [], s.body_b
            while j != s.body_a:
                if j < 0:
                    raise ModelError(f"spring {s.name!r}: body {s.body_a} is not an ancestor "
                                     f"of body {s.body_b}")
                path.append(j)
                j = int(parent[j])
            if len(path) != 1:
                raise ModelError(f"spring {s.name!r} spans joints {path}; each spring must span "
                                 "exactly one joint (attach it to the massless frame between)")
            spring_dof.append(path[0])
        ee_body = self.body_index(end_effector[0])
        model = Model(
            name=self.name,
            body_names=tuple(b.name for b in bodies),
            parent=parent,
            joint_type=np.array([b.joint_type for b in bodies], dtype=np.int32),
            joint_axis=np.array([b.axis for b in bodies]),
            joint_pos=np.array([b.pos for b in bodies]),
            joint_rot=np.array([b.rot for b in bodies]),
            joint_lower=np.array([b.lower for b in bodies]),
            joint_upper=np.array([b.upper for b in bodies]),
            body_mass=np.array([b.mass for b in bodies]),
            body_com=np.array([b.com for b in bodies]),
            body_inertia=np.array([b.inertia for b in bodies]),
            capsule_from=np.array([b.capsule[0] if b.capsule else np.zeros(3) for b in bodies]),
            capsule_to=np.array([b.capsule[1] if b.capsule else np.zeros(3) for b in bodies]),
            capsule_radius=np.array([b.capsule[2] if b.capsule else 0.0 for b in bodies]),
            spring_names=tuple(s.name for s in springs),
            spring_body_a=np.array([s.body_a for s in springs], dtype=np.int32),
            spring_point_a=np.array([s.point_a for s in springs]).reshape(-1, 3),
            spring_body_b=np.array([s.body_b for s in springs], dtype=np.int32),
            spring_point_b=np.array([s.point_b for s in springs]).reshape(-1, 3),
            spring_dof=np.array(spring_dof, dtype=np.int32),
            spring_stiffness=np.array([s.stiffness for s in springs]),
            spring_damping=np.array([s.damping for s in springs]),
            end_effector_body=ee_body,
            end_effector_point=_vec3(end_effector[1], "end_effector point"),
            gravity=self.gravity,
            q_initial=np.array([b.q_initial for b in bodies]),
            joint_armature=np.array([b.armature for b in bodies]),
            contact_body=np.array([c[1] for c in self._contacts], dtype=np.int32),
            contact_point=np.array([c[2] for c in self._contacts]).reshape(-1, 3),
            contact_radius=np.array([c[3] for c in self._contacts]),
            contact_names=tuple(c[0] for c in self._contacts),
            planar_axes=tuple(planar_axes) if planar_axes is not None else None,
            description=description,
            meta=dict(meta or {}),
        )
        q0 = model.q_initial
        bad = (q0 < model.joint_lower) | (q0 > model.joint_upper)
        if bad.any():
            i = int(np.flatnonzero(bad)[0])
            raise ModelError(f"model {self.name!r}: q_initial[{model.body_names[i]}]={q0[i]:.4g} "
                             f"is outside its limits [{model.joint_lower[i]:.4g}, "
                             f"{model.joint_upper[i]:.4g}]")
        if check_springs:
            check_spring_monotone(model)
        return model


def check_spring_monotone(model: Model, samples: int = 721) -> None:
    """Raise if a spring's length is not strictly monotone in its joint over the joint's limits.

    Along such a range each rest length picks out exactly one joint angle, so an EP in joint
    space maps to unique rest lengths and back (paper §II-C).
    """
    for s in range(model.n_springs):
        j = int(model.spring_dof[s])
        grid = np.linspace(model.joint_lower[j], model.joint_upper[j], samples)
        q = np.repeat(model.q_initial[None, :], samples, axis=0)
        q[:, j] = grid
        dl = np.diff(kinematics.spring_lengths(model, q)[:, s])
        if not (np.all(dl > 0) or np.all(dl < 0)):
            k = int(np.argmin(np.abs(dl)))
            raise ModelError(
                f"model {model.name!r}: spring {model.spring_names[s]!r} is not monotone in joint "
                f"{model.body_names[j]!r} over its limits [{model.joint_lower[j]:.3f}, "
                f"{model.joint_upper[j]:.3f}] (turns near q={grid[k]:.3f}); move its attachment "
                "points off the joint axis or narrow the limits")
