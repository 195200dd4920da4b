"""Forward kinematics of the joint tree, one instance per call, inside a thread.

Each body ``b`` carries, besides its own frame, a *joint frame*: the same origin, axes rotated by
the constant ``A_b = joint_frame_axes[b]`` (body frame) so that the joint axis is the joint
frame's z axis (``A_b e_z = joint_axis_b``). The dynamics work in joint frames, where the motion
subspace is the constant ``e_z`` (see dynamics.py); the model data (spring and contact points,
the end effector) stay in body frames. With the host-precomputed constants
``C_b = A_p^T joint_rot_b A_b`` and ``r_b = A_p^T joint_pos_b`` (``A_p = 1`` for the world), the
joint frame of ``b`` relative to that of its parent ``p`` is

* revolute:  ``E_b = C_b Rot_z(q_b)``,  offset ``r_b``
* prismatic: ``E_b = C_b``,             offset ``r_b + C_b e_z q_b``

and in the world ``Q_b = Q_p E_b``, ``x_b = x_p + Q_p (offset)``; the body frame is
``R_b = Q_b A_b^T``. This is the same map as ``R_b = R_p joint_rot_b Rot(joint_axis_b, q_b)``,
``x_b = x_p + R_p joint_pos_b`` (+ the slide for prismatic joints), written so that the joint
rotation acts on two columns only.

Scratch written: ``rot`` (R_b) and ``pos`` (x_b), the world pose that springs and contacts read;
``frame_rot`` (Q_b), ``rel_rot`` (E_b) and ``rel_pos`` (the offset) for the dynamics.
"""


from types import SimpleNamespace

import warp as wp


def make_kinematics(T: SimpleNamespace, sp: SimpleNamespace, st: SimpleNamespace):
    scalar, vec3, mat33 = T.scalar, T.vec3, T.mat33
    ModelArrays, Scratch = st.ModelArrays, st.Scratch

    @wp.func
    def rotate_about_z(C: mat33, c: scalar, s: scalar):
        """C Rot_z(angle) given c = cos(angle), s = sin(angle): only columns 0 and 1 change."""
        return mat33(c * C[0, 0] + s * C[0, 1], c * C[0, 1] - s * C[0, 0], C[0, 2],
                       c * C[1, 0] + s * C[1, 1], c * C[1, 1] - s * C[1, 0], C[1, 2],
                       c * C[2, 0] + s * C[2, 1], c * C[2, 1] - s * C[2, 0], C[2, 2])

    @wp.func
    def forward_kinematics(m: ModelArrays, i: int, q: wp.array2d(dtype=scalar), s: Scratch):
        """World pose (body and joint frames) and parent-relative joint frame of every body."""
        for b in range(m.n_dof):
            C = m.frame_offset_rot[b]
            offset = m.frame_offset_pos[b]
            rel = C
            if m.joint_type[b] == 0:
                rel = rotate_about_z(C, wp.cos(q[i, b]), wp.sin(q[i, b]))
            else:
                offset = offset + sp.column(C, 2) * q[i, b]
            frame = rel
            origin = offset
            p = m.parent[b]
            if p >= 0:
                parent_frame = s.frame_rot[i, p]
                frame = parent_frame * rel
                origin = s.pos[i, p] + parent_frame * offset
            s.rel_rot[i, b] = rel
            s.rel_pos[i, b] = offset
            s.frame_rot[i, b] = frame
            s.rot[i, b] = frame * wp.transpose(m.joint_frame_axes[b])
            s.pos[i, b] = origin

    @wp.func
    def world_axis(i: int, b: int, s: Scratch):
        """Joint b's axis in world coordinates (the joint frame's z axis)."""
        return sp.column(s.frame_rot[i, b], 2)

    @wp.func
    def world_motion(m: ModelArrays, i: int, b: int, s: Scratch):
        """Joint b's motion subspace S_b as a world spatial vector at the world origin:
        revolute (a, x_b x a), prismatic (0, a)."""
        axis = world_axis(i, b, s)
        if m.joint_type[b] == 0:
            return sp.join(axis, wp.cross(s.pos[i, b], axis))
        return sp.join(vec3(), axis)

    @wp.func
    def world_point(i: int, body: int, point: vec3, s: Scratch):
        """World position of a body-frame point (body < 0: the point is already in the world)."""
        if body < 0:
            return point
        return s.pos[i, body] + s.rot[i, body] * point

    @wp.func
    def world_com(m: ModelArrays, i: int, b: int, s: Scratch):
        return s.pos[i, b] + s.rot[i, b] * m.body_com[b]

    @wp.func
    def is_ancestor_or_self(m: ModelArrays, j: int, b: int):
        """True if joint ``j`` lies on the path from the root to body ``b``."""
        k = int(b)
        found = bool(False)
        while k >= 0:
            if k == j:
                found = True
                k = -1
            else:
                k = m.parent[k]
        return found

    @wp.func
    def point_jacobian_column(m: ModelArrays, i: int, j: int, x: vec3, s: Scratch):
        """d x / d q_j for a world point ``x`` fixed to a body below joint ``j``."""
        axis = world_axis(i, j, s)
        if m.joint_type[j] == 0:
            return wp.cross(axis, x - s.pos[i, j])
        return axis

    return SimpleNamespace(forward_kinematics=forward_kinematics, world_point=world_point,
                           world_com=world_com, world_axis=world_axis, world_motion=world_motion,
                           is_ancestor_or_self=is_ancestor_or_self,
                           point_jacobian_column=point_jacobian_column)
