"""Independent NumPy reference physics for the tests: the Lagrangian form of paper Eq. 7,
``I(q) qdd + C(q, qd) qd + G(q) = tau``, with the mass matrix from body Jacobians,
``I = sum_b m_b Jv_b^T Jv_b + Jw_b^T I_b Jw_b``, and the Coriolis term from Christoffel symbols
of finite-differenced ``I(q)``. Nothing here shares code with the Warp kernels."""

import numpy as np

from warp_ep.models import PRISMATIC, ModelBuilder
from warp_ep.models.kinematics import body_transforms, point_world


def _ancestors(model, b):
    chain = []
    while b >= 0:
        chain.append(b)
        b = int(model.parent[b])
    return chain


def point_jacobian(model, rot, pos, body, x):
    """d x / d q (3, n) for a world point x fixed to ``body``."""
    J = np.zeros((3, model.n_dof))
    for j in _ancestors(model, body):
        axis = rot[j] @ model.joint_axis[j]
        if model.joint_type[j] == PRISMATIC:
            J[:, j] = axis
        else:
            J[:, j] = np.cross(axis, x - pos[j])
    return J


def angular_jacobian(model, rot, body):
    J = np.zeros((3, model.n_dof))
    for j in _ancestors(model, body):
        if model.joint_type[j] != PRISMATIC:
            J[:, j] = rot[j] @ model.joint_axis[j]
    return J


def mass_matrix(model, q):
    rot, pos = body_transforms(model, q)
    M = np.zeros((model.n_dof, model.n_dof))
    for b in range(model.n_dof):
        com = pos[b] + rot[b] @ model.body_com[b]
        Jv = point_jacobian(model, rot, pos, b, com)
        Jw = angular_jacobian(model, rot, b)
        inertia = rot[b] @ model.body_inertia[b] @ rot[b].T
        M += model.body_mass[b] * Jv.T @ Jv + Jw.T @ inertia @ Jw
    return M


def generalized_forces(model, q, qd, rest, K, B):
    """Gravity plus muscle-spring generalised forces J^T f."""
    rot, pos = body_transforms(model, q)
    tau = np.zeros(model.n_dof)
    for b in range(model.n_dof):
        com = pos[b] + rot[b] @ model.body_com[b]
        tau += point_jacobian(model, rot, pos, b, com).T @ (model.body_mass[b] * model.gravity)
    for s in range(model.n_springs):
        ba, bb = int(model.spring_body_a[s]), int(model.spring_body_b[s])
        a = point_world(rot, pos, ba, model.spring_point_a[s])
        b = point_world(rot, pos, bb, model.spring_point_b[s])
        Ja = point_jacobian(model, rot, pos, ba, a) if ba >= 0 else np.zeros((3, model.n_dof))
        Jb = point_jacobian(model, rot, pos, bb, b)
        length = np.linalg.norm(b - a)
        unit = (b - a) / length
        rate = unit @ ((Jb - Ja) @ qd)
        tension = K[s] * (length - rest[s]) + B[s] * rate
        tau += Jb.T @ (-tension * unit) + Ja.T @ (tension * unit)
    return tau


def coriolis(model, q, qd, eps=1e-6):
    """C(q, qd) qd = Mdot qd - 1/2 [qd^T dM/dq_i qd]_i, by central differences of M."""
    n = model.n_dof
    dM = np.zeros((n, n, n))
    for k in range(n):
        step = np.zeros(n)
        step[k] = eps
        dM[k] = (mass_matrix(model, q + step) - mass_matrix(model, q - step)) / (2 * eps)
    mdot = np.einsum("kij,k->ij", dM, qd)
    return mdot @ qd - 0.5 * np.einsum("ijk,j,k->i", dM, qd, qd)


def ground_forces(model, q, qd, ground):
    """Generalised forces J^T f of the contact spheres on the plane n . x = offset, anchors of
    the stiction springs at the world origin: per sphere in contact (penetration
    delta = r + offset - n . c > 0, contact point p = c - r n, its velocity v = J_p qd),
    Hunt-Crossley f_n = max(k s delta^1.5 (1 - c_d n . v), 0), tangential
    f_t = -k_t s (p - (n . p) n) - b_t s (v - (n . v) n) clipped to |f_t| <= mu f_n, with s the
    sphere's factor on the constants (ground.sphere_scale); no force where f_n = 0."""
    rot, pos = body_transforms(model, q)
    n = np.asarray(ground.normal, float)
    n = n / np.linalg.norm(n)
    scale = ground.sphere_scale(model)
    tau = np.zeros(model.n_dof)
    for k in range(model.n_contacts):
        body = int(model.contact_body[k])
        radius = float(model.contact_radius[k])
        centre = point_world(rot, pos, body, model.contact_point[k])
        delta = radius + ground.offset - n @ centre
        if delta <= 0:
            continue
        point = centre - radius * n
        J = point_jacobian(model, rot, pos, body, point)
        v = J @ qd
        f_n = max(ground.stiffness * scale[k] * delta ** 1.5 * (1 - ground.damping * (n @ v)),
                  0.0)
        if f_n <= 0:
            continue
        stretch = point - (n @ point) * n
        slip = v - (n @ v) * n
        f_t = -ground.tangential_stiffness * scale[k] * stretch \
            - ground.tangential_damping * scale[k] * slip
        size = np.linalg.norm(f_t)
        if size > ground.friction * f_n:
            f_t *= ground.friction * f_n / size
        tau += J.T @ (f_n * n + f_t)
    return tau


def damping_diagonal(model, q, B, spring_mode="muscle"):
    """The diagonal D that "eulerdamp" makes implicit: for a muscle spring joining body j to
    its parent, B (dl/dq_j)^2 with dl/dq = u . (Jb - Ja) from the point Jacobians; for a joint
    spring on joint j, B."""
    D = np.zeros(model.n_dof)
    if spring_mode == "joint":
        np.add.at(D, np.asarray(model.spring_dof), B)
        return D
    rot, pos = body_transforms(model, q)
    for s in range(model.n_springs):
        ba, bb = int(model.spring_body_a[s]), int(model.spring_body_b[s])
        if ba != int(model.parent[bb]):
            continue
        a = point_world(rot, pos, ba, model.spring_point_a[s])
        b = point_world(rot, pos, bb, model.spring_point_b[s])
        Ja = point_jacobian(model, rot, pos, ba, a) if ba >= 0 else np.zeros((3, model.n_dof))
        arm = (b - a) / np.linalg.norm(b - a) @ (point_jacobian(model, rot, pos, bb, b) - Ja)
        D[bb] += B[s] * arm[bb] ** 2
    return D


def forward_dynamics(model, q, qd, rest, K, B, ground=None):
    """qdd from (M + diag(armature)) qdd = tau - C qd."""
    tau = generalized_forces(model, q, qd, rest, K, B)
    if ground is not None:
        tau = tau + ground_forces(model, q, qd, ground)
    M = mass_matrix(model, q) + np.diag(model.joint_armature)
    return np.linalg.solve(M, tau - coriolis(model, q, qd))


def random_tree_model(seed=0, n_bodies=7):
    """A branching tree with random axes, offsets, masses, a prismatic joint and springs."""
    rng = np.random.default_rng(seed)
    b = ModelBuilder(f"random{seed}")
    for i in range(n_bodies):
        parent = -1 if i == 0 else int(rng.integers(-1 if i < 2 else 0, i))
        axis = rng.normal(size=3)
        A = rng.normal(size=(3, 3))
        inertia = A @ A.T * 0.01 + np.eye(3) * 0.005
        qr, _ = np.linalg.qr(rng.normal(size=(3, 3)))
        if np.linalg.det(qr) < 0:
            qr[:, 0] *= -1
        b.add_body(f"b{i}", parent, joint_type=PRISMATIC if i == 3 else 0, axis=axis,
                   pos=rng.normal(scale=0.2, size=3), rot=qr, mass=float(rng.uniform(0.3, 2)),
                   com=rng.normal(scale=0.1, size=3), inertia=inertia)
    for i in range(n_bodies):
        parent = int(b._bodies[i].parent)
        b.add_spring(f"s{i}", parent, rng.normal(scale=0.1, size=3), i,
                     rng.normal(scale=0.1, size=3) + 0.15, float(rng.uniform(50, 500)),
                     float(rng.uniform(1, 10)))
    return b.build(end_effector=(f"b{n_bodies - 1}", (0.1, 0, 0)), check_springs=False)
