"""Host-side (NumPy) forward kinematics, vectorised over any leading batch shape.

The simulator's own kinematics run inside the Warp kernels (:mod:`warp_ep.kernels.kinematics`);
this module is the host copy used for export, rendering, model checks, and as an independent
oracle in the tests. Both follow the conventions of :mod:`warp_ep.models.model`.
"""

from __future__ import annotations

import numpy as np

from .model import PRISMATIC, Model


def axis_angle_matrix(axis: np.ndarray, angle: np.ndarray) -> np.ndarray:
    """Rodrigues: R = I cos a + sin a [k]x + (1 - cos a) k k^T, for angle of shape (...)."""
    k = np.asarray(axis, dtype=float)
    angle = np.asarray(angle, dtype=float)
    c, s = np.cos(angle)[..., None, None], np.sin(angle)[..., None, None]
    kx = np.array([[0.0, -k[2], k[1]], [k[2], 0.0, -k[0]], [-k[1], k[0], 0.0]])
    return c * np.eye(3) + s * kx + (1.0 - c) * np.outer(k, k)


def body_transforms(model: Model, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """World rotations (..., n, 3, 3) and origins (..., n, 3) of every body for postures q (..., n)."""
    q = np.asarray(q, dtype=float)
    batch = q.shape[:-1]
    n = model.n_dof
    rot = np.empty(batch + (n, 3, 3))
    pos = np.empty(batch + (n, 3))
    for i in range(n):
        p = model.parent[i]
        if model.joint_type[i] == PRISMATIC:
            joint_r = np.broadcast_to(np.eye(3), batch + (3, 3))
            joint_t = q[..., i, None] * model.joint_axis[i]
        else:
            joint_r = axis_angle_matrix(model.joint_axis[i], q[..., i])
            joint_t = np.zeros(batch + (3,))
        if p < 0:
            parent_r = np.broadcast_to(np.eye(3), batch + (3, 3))
            parent_p = np.zeros(batch + (3,))
        else:
            parent_r, parent_p = rot[..., p, :, :], pos[..., p, :]
        frame_r = parent_r @ model.joint_rot[i]
        frame_p = parent_p + np.einsum("...ij,j->...i", parent_r, model.joint_pos[i])
        rot[..., i, :, :] = frame_r @ joint_r
        pos[..., i, :] = frame_p + np.einsum("...ij,...j->...i", frame_r, joint_t)
    return rot, pos


def point_world(rot: np.ndarray, pos: np.ndarray, body: int, point: np.ndarray) -> np.ndarray:
    """World position of a body-frame point; body -1 means the point is already in the world."""
    if body < 0:
        return np.broadcast_to(np.asarray(point, dtype=float), pos.shape[:-2] + (3,)).copy()
    return pos[..., body, :] + np.einsum("...ij,j->...i", rot[..., body, :, :], point)


def end_effector(model: Model, q: np.ndarray) -> np.ndarray:
    """World end-effector (hand tip) position (..., 3)."""
    rot, pos = body_transforms(model, q)
    return point_world(rot, pos, model.end_effector_body, model.end_effector_point)


def spring_lengths(model: Model, q: np.ndarray) -> np.ndarray:
    """Length of every spring (..., s) at postures q (..., n)."""
    rot, pos = body_transforms(model, q)
    out = []
    for s in range(model.n_springs):
        a = point_world(rot, pos, int(model.spring_body_a[s]), model.spring_point_a[s])
        b = point_world(rot, pos, int(model.spring_body_b[s]), model.spring_point_b[s])
        out.append(np.linalg.norm(b - a, axis=-1))
    return np.stack(out, axis=-1)


def centre_of_mass(model: Model, q: np.ndarray) -> np.ndarray:
    """Whole-model centre of mass (..., 3)."""
    rot, pos = body_transforms(model, q)
    com = pos + np.einsum("...nij,nj->...ni", rot, model.body_com)
    return np.einsum("n,...ni->...i", model.body_mass, com) / model.total_mass


def potential_energy(model: Model, q: np.ndarray) -> np.ndarray:
    """Gravitational potential energy -sum m_i g . c_i (paper Eq. 3, first term), shape (...)."""
    return -model.total_mass * centre_of_mass(model, q) @ model.gravity
