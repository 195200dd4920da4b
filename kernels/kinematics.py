"""Forward kinematics of the joint tree, one instance per call, inside a thread.

For body ``i`` with parent ``p`` (world if ``p < 0``) the frame at ``q_i = 0`` is
``R_f = R_p joint_rot_i``, ``x_f = x_p + R_p joint_pos_i``; the joint then rotates about or slides
along the world axis ``a = R_f joint_axis_i``:

* revolute:  ``R_i = R_f Rot(joint_axis_i, q_i)``, ``x_i = x_f``, ``S_i = (a, x_i x a)``
* prismatic: ``R_i = R_f``, ``x_i = x_f + a q_i``, ``S_i = (0, a)``

``S_i`` is the joint's motion subspace as a world-frame spatial vector (see spatial.py).

These are the kinematics of single postures, for the statics and the planner (rest lengths,
gravity, the Eq. 3 gradient). The engine's kinematics during a simulation are simd.py's, over
lanes; both follow these equations, and the tests hold each to the NumPy kinematics of
warp_ep.models (tests/test_dynamics.py) or to MuJoCo (tests/test_mujoco_parity.py).
"""


from types import SimpleNamespace

import warp as wp


def make_kinematics(T: SimpleNamespace, sp: SimpleNamespace, st: SimpleNamespace):
    scalar, vec3 = T.scalar, T.vec3
    ModelArrays, Scratch = st.ModelArrays, st.Scratch

    @wp.func
    def forward_kinematics(m: ModelArrays, i: int, q: wp.array2d(dtype=scalar), s: Scratch):
        """World rotation, origin and motion subspace of every body of instance ``i``."""
        for b in range(m.n_dof):
            p = m.parent[b]
            parent_rot = wp.identity(n=3, dtype=scalar)
            parent_pos = vec3()
            if p >= 0:
                parent_rot = s.rot[i, p]
                parent_pos = s.pos[i, p]
            frame_rot = parent_rot * m.joint_rot[b]
            frame_pos = parent_pos + parent_rot * m.joint_pos[b]
            axis = frame_rot * m.joint_axis[b]
            if m.joint_type[b] == 0:
                s.rot[i, b] = frame_rot * sp.axis_angle(m.joint_axis[b], q[i, b])
                s.pos[i, b] = frame_pos
                s.motion[i, b] = sp.join(axis, wp.cross(frame_pos, axis))
            else:
                s.rot[i, b] = frame_rot
                s.pos[i, b] = frame_pos + axis * q[i, b]
                s.motion[i, b] = sp.join(vec3(), axis)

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
        while k >= j:  # parents precede children: above k < j, j cannot be found
            if k == j:
                found = True
                k = -1
            else:
                k = m.parent[k]
        return found

    @wp.func
    def point_jacobian_column(m: ModelArrays, i: int, j: int, x: vec3, s: Scratch):
        """d x / d q_j for a world point ``x`` fixed to a body below joint ``j``."""
        S = s.motion[i, j]
        return sp.point_velocity(S, x)

    return SimpleNamespace(forward_kinematics=forward_kinematics, world_point=world_point,
                           world_com=world_com, is_ancestor_or_self=is_ancestor_or_self,
                           point_jacobian_column=point_jacobian_column)
