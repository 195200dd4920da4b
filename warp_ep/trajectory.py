"""Recorded trajectories of a batch, and their ``trajectory.npz`` file format.

``trajectory.npz`` (NumPy ``.npz``, read with ``np.load``), N instances, F frames, n dofs,
S springs, E EPs per instance:

=====================  ============  ==========================================================
key                    shape         meaning (SI units)
=====================  ============  ==========================================================
``t``                  (F,)          time of each frame, s (frame k is after k*record_every steps)
``q``                  (N, F, n)     joint angles, rad (prismatic: m); NaN after divergence
``qd``                 (N, F, n)     joint velocities, rad/s
``hand``               (N, F, 3)     end-effector (hand tip) position in the world, m
``energy``             (N, F)        kinetic + gravitational + elastic energy, J
``status``             (N,)          int8: 0 running, 1 settled, 2 diverged, 3 fallen
``ep_start_step``      (N, E)        time step at which each EP was set, -1 if never
``ep_rest_length``     (N, E, S)     spring rest length at each EP, m (joint springs: rad)
``initial_rest_length`` (N, S)       rest lengths before the first ramp
``contact_force``      (N, F, C)     normal force of each contact sphere, N (NaN: no contact run)
``object_pose``        (N, F, 7)     free cylinder's centre (m) and quaternion x, y, z, w (NaN: none)
``object_velocity``    (N, F, 6)     its velocity (m/s) and angular velocity (rad/s), world
``object_force``       (N, F, H)     normal force of each hand capsule on the cylinder, N
``hand_force``         (N, F, 3)     the hand's total contact force on the cylinder (world), N
``table_force``        (N, F)        the table's total normal force on the cylinder, N
``box_force``          (N, F, B)     total normal force of the body's capsules on each solid box,
                                     N (NaN: no such box for that instance; B = 0: no boxes)
``dt``, ``record_every`` scalars     time step (s) and frames' step stride
=====================  ============  ==========================================================

A per-frame array with 0 frames, (N, 0, ...), was not asked for (``simulate(outputs=...)``).
"""

from __future__ import annotations

import os
import tempfile
from dataclasses import dataclass, field, fields

import numpy as np

from .errors import InputError

STATUS_NAMES = ("running", "settled", "diverged", "fallen")
OPTIONAL = ("object_pose", "object_velocity", "object_force", "hand_force",
            "table_force", "box_force")  # absent from older files


def not_recorded(N: int, *shape, dtype=np.float32) -> np.ndarray:
    """A per-frame array the caller did not ask for: N instances, 0 frames."""
    return np.zeros((N, 0, *shape), dtype=dtype)


@dataclass
class Trajectory:
    model_name: str
    dt: float
    record_every: int
    t: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    hand: np.ndarray
    energy: np.ndarray
    status: np.ndarray
    ep_start_step: np.ndarray
    ep_rest_length: np.ndarray
    initial_rest_length: np.ndarray
    contact_force: np.ndarray  # (N, F, C) normal force of each contact sphere, N
    precision: str = "float32"
    device: str = "cpu"
    integrator: str = "euler"
    # the free cylinder of a grasp run (NaN when there is none; empty in older files)
    object_pose: np.ndarray = field(default_factory=lambda: np.zeros((0, 0, 7)))
    object_velocity: np.ndarray = field(default_factory=lambda: np.zeros((0, 0, 6)))
    object_force: np.ndarray = field(default_factory=lambda: np.zeros((0, 0, 0)))
    hand_force: np.ndarray = field(default_factory=lambda: np.zeros((0, 0, 3)))
    table_force: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)))
    # the solid boxes' normal forces (kernels/box_contacts.py; B = 0 in runs without boxes)
    box_force: np.ndarray = field(default_factory=lambda: np.zeros((0, 0, 0)))

    def __len__(self) -> int:
        return int(self.q.shape[0])

    @property
    def status_names(self) -> list[str]:
        return [STATUS_NAMES[s] for s in self.status]

    @property
    def diverged(self) -> np.ndarray:
        return self.status == 2

    @classmethod
    def concatenate(cls, parts: list["Trajectory"]) -> "Trajectory":
        first = parts[0]
        merged = {}
        for f in fields(cls):
            value = getattr(first, f.name)
            if f.name == "box_force":  # parts may have different numbers of boxes: NaN-pad
                width = max(p.box_force.shape[-1] for p in parts)
                merged[f.name] = np.concatenate(
                    [np.pad(p.box_force, ((0, 0), (0, 0), (0, width - p.box_force.shape[-1])),
                            constant_values=np.nan) for p in parts], axis=0)
            elif isinstance(value, np.ndarray) and f.name != "t":
                merged[f.name] = np.concatenate([getattr(p, f.name) for p in parts], axis=0)
            else:
                merged[f.name] = value
        return cls(**merged)

    def save(self, path) -> None:
        """Write ``trajectory.npz`` atomically (a temp file renamed into place)."""
        arrays = {f.name: getattr(self, f.name) for f in fields(self)}
        directory = os.path.dirname(os.path.abspath(path))
        fd, tmp = tempfile.mkstemp(dir=directory, suffix=".npz.tmp")
        try:
            with os.fdopen(fd, "wb") as fh:
                np.savez_compressed(fh, **{k: np.asarray(v) for k, v in arrays.items()})
            os.chmod(tmp, 0o644)  # mkstemp makes it private
            os.replace(tmp, path)
        except BaseException:
            if os.path.exists(tmp):
                os.unlink(tmp)
            raise

    @classmethod
    def load(cls, path) -> "Trajectory":
        if not os.path.exists(path):
            raise InputError("trajectory", str(path), "file does not exist")
        with np.load(path, allow_pickle=False) as data:
            values = {}
            for f in fields(cls):
                if f.name not in data:
                    if f.name in OPTIONAL:
                        continue
                    raise InputError("trajectory", str(path), f"has no {f.name!r} array")
                v = data[f.name]
                values[f.name] = v.item() if v.ndim == 0 else v
        values["model_name"] = str(values["model_name"])
        values["record_every"] = int(values["record_every"])
        return cls(**values)
