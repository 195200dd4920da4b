"""The static description of a body: a tree of 1-DOF joints, rigid bodies and damped springs.

A :class:`Model` is built once (by a builder in :mod:`warp_ep.models.builder`), lives on the host
as plain NumPy arrays, and is shared by every simulated instance. Only per-instance parameters and
state grow with the batch (see :mod:`warp_ep.batch`), as in MuJoCo's mjModel / mjData split.

Conventions
-----------
* Every body ``i`` is joined to its parent ``parent[i]`` (``-1`` = the world) by exactly one
  joint, so body index == joint index == degree-of-freedom index. Parents precede children.
* The body frame at ``q_i = 0`` sits at ``joint_pos[i]`` in the parent frame, rotated by
  ``joint_rot[i]``; the joint then rotates about (revolute) or slides along (prismatic) the unit
  ``joint_axis[i]``, given in the body frame. Multi-DOF joints are chains of bodies through
  massless frames.
* Centre of mass, inertia (about the centre of mass), capsule and spring attachment points are
  expressed in the body frame. Units are SI (m, kg, s, N).
* Spring ``s`` joins ``spring_point_a[s]`` on body ``spring_body_a[s]`` (``-1`` = a point fixed in
  the world) to ``spring_point_b[s]`` on body ``spring_body_b[s]``; its force is paper Eq. 6,
  ``F = K (l - l_r) + B dl/dt``, pulling the two points together when ``F > 0``.
* ``joint_armature[i]`` (kg m^2 for a revolute joint, kg for a prismatic one) is added to the
  joint's diagonal entry of the joint-space mass matrix, as MuJoCo's joint ``armature``: the
  reflected inertia of a rotor, or simply more inertia on a light joint. Default 0.
"""

from __future__ import annotations

from dataclasses import dataclass, field, fields

import numpy as np

from ..errors import InputError

REVOLUTE = 0
PRISMATIC = 1
JOINT_TYPE_NAMES = {REVOLUTE: "revolute", PRISMATIC: "prismatic"}


@dataclass(frozen=True, eq=False)
class Model:
    """A static body model. All arrays are read-only NumPy arrays; see the module docstring."""

    name: str
    body_names: tuple[str, ...]
    parent: np.ndarray  # (n,) int32, -1 = world
    joint_type: np.ndarray  # (n,) int32, REVOLUTE or PRISMATIC
    joint_axis: np.ndarray  # (n, 3) unit axis in the body frame
    joint_pos: np.ndarray  # (n, 3) joint origin in the parent frame
    joint_rot: np.ndarray  # (n, 3, 3) body frame relative to the parent frame at q = 0
    joint_lower: np.ndarray  # (n,) rad or m
    joint_upper: np.ndarray  # (n,)
    body_mass: np.ndarray  # (n,) kg
    body_com: np.ndarray  # (n, 3) m, body frame
    body_inertia: np.ndarray  # (n, 3, 3) kg m^2 about the centre of mass, body frame
    capsule_from: np.ndarray  # (n, 3) capsule axis start, body frame
    capsule_to: np.ndarray  # (n, 3) capsule axis end, body frame
    capsule_radius: np.ndarray  # (n,) m; 0 = the body has no geometry (massless frame)
    spring_names: tuple[str, ...]
    spring_body_a: np.ndarray  # (s,) int32, -1 = world
    spring_point_a: np.ndarray  # (s, 3)
    spring_body_b: np.ndarray  # (s,) int32
    spring_point_b: np.ndarray  # (s, 3)
    spring_dof: np.ndarray  # (s,) int32: the one joint the spring spans
    spring_stiffness: np.ndarray  # (s,) default K, N/m
    spring_damping: np.ndarray  # (s,) default B, N s/m
    end_effector_body: int
    end_effector_point: np.ndarray  # (3,) body frame
    gravity: np.ndarray  # (3,) m/s^2, world frame
    q_initial: np.ndarray  # (n,) default initial posture
    # contact spheres (heels, toes, fingertips): body, centre in the body frame, radius
    contact_body: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int32))
    contact_point: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    contact_radius: np.ndarray = field(default_factory=lambda: np.zeros(0))
    contact_names: tuple[str, ...] = ()
    planar_axes: tuple[int, int] | None = None  # world axes of the task plane (x, z) for 2-D tasks
    description: str = ""
    meta: dict = field(default_factory=dict)
    # (n,) kg m^2 (revolute) or kg (prismatic), added to the mass matrix's diagonal; empty:
    # zeros (so that models built before armature existed keep their constructor calls)
    joint_armature: np.ndarray = field(default_factory=lambda: np.zeros(0))

    def __post_init__(self) -> None:
        armature = np.asarray(self.joint_armature, dtype=float).reshape(-1)
        if armature.size == 0:
            armature = np.zeros(self.n_dof)
        if armature.shape != (self.n_dof,) or not np.all(np.isfinite(armature)) \
                or np.any(armature < 0):
            raise InputError("joint_armature", self.joint_armature,
                             f"must be {self.n_dof} finite numbers >= 0 (one per joint)")
        object.__setattr__(self, "joint_armature", armature)  # (frozen dataclass)
        for f in fields(self):
            value = getattr(self, f.name)
            if isinstance(value, np.ndarray):
                value.setflags(write=False)

    # ---- sizes -------------------------------------------------------------------------------
    @property
    def n_dof(self) -> int:
        return int(self.parent.shape[0])

    @property
    def n_bodies(self) -> int:
        return self.n_dof

    @property
    def n_springs(self) -> int:
        return int(self.spring_body_b.shape[0])

    @property
    def n_contacts(self) -> int:
        return int(self.contact_body.shape[0])

    @property
    def total_mass(self) -> float:
        return float(self.body_mass.sum())

    @property
    def task_dim(self) -> int:
        """Dimension of the end-effector task space: 2 for planar models, else 3."""
        return 2 if self.planar_axes is not None else 3

    def dof_index(self, name: str) -> int:
        try:
            return self.body_names.index(name)
        except ValueError:
            raise KeyError(f"model {self.name!r} has no joint named {name!r}; "
                           f"joints are {list(self.body_names)}") from None

    def summary(self) -> dict:
        """A JSON-friendly description, written into every run folder."""
        return {
            "name": self.name,
            "description": self.description,
            "n_dof": self.n_dof,
            "n_springs": self.n_springs,
            "total_mass_kg": self.total_mass,
            "joints": [
                {
                    "name": self.body_names[i],
                    "parent": int(self.parent[i]),
                    "type": JOINT_TYPE_NAMES[int(self.joint_type[i])],
                    "axis": self.joint_axis[i].tolist(),
                    "pos": self.joint_pos[i].tolist(),
                    "limits": [float(self.joint_lower[i]), float(self.joint_upper[i])],
                    "mass": float(self.body_mass[i]),
                    "com": self.body_com[i].tolist(),
                    "inertia_diag": np.diag(self.body_inertia[i]).tolist(),
                    "armature": float(self.joint_armature[i]),
                }
                for i in range(self.n_dof)
            ],
            "springs": [
                {
                    "name": self.spring_names[s],
                    "body_a": int(self.spring_body_a[s]),
                    "point_a": self.spring_point_a[s].tolist(),
                    "body_b": int(self.spring_body_b[s]),
                    "point_b": self.spring_point_b[s].tolist(),
                    "dof": int(self.spring_dof[s]),
                    "K": float(self.spring_stiffness[s]),
                    "B": float(self.spring_damping[s]),
                }
                for s in range(self.n_springs)
            ],
            "end_effector": {"body": self.end_effector_body,
                             "point": self.end_effector_point.tolist()},
            "gravity": self.gravity.tolist(),
            **self.meta,
        }
