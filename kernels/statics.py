"""Batched statics: spring lengths at postures, gravity torques, and rest lengths that hold a
posture still against gravity.

Rest lengths at an EP (paper §II-C) come from forward kinematics at the EP posture:
``l_EP = l(q_EP)`` ("kinematic"). With gravity the body then settles below the EP. The
"hold" variant sets rest lengths so that the posture is an equilibrium under gravity: with
generalised gravity force ``Q_j = sum_b m_b g . dc_b/dq_j`` over the bodies below joint ``j``,
the springs spanning ``j`` must supply ``-Q_j``: ``K (l - l_r) dl/dq_j = Q_j`` for muscle springs,
``K (q_j - q_r) = Q_j`` for joint springs, shared equally by the springs of one joint.
"""


from types import SimpleNamespace

import warp as wp


def make_statics(T: SimpleNamespace, sp, st, kin, springs):
    scalar, vec3 = T.scalar, T.vec3
    ModelArrays, Scratch = st.ModelArrays, st.Scratch

    @wp.func
    def gravity_force(m: ModelArrays, i: int, j: int, s: Scratch):
        """Generalised gravity force on joint j (needs forward kinematics)."""
        total = scalar(0.0)
        for b in range(j, m.n_dof):  # (j's subtree: bodies after j, parents precede children)
            if kin.is_ancestor_or_self(m, j, b):
                com = kin.world_com(m, i, b, s)
                total = total + m.body_mass[b] * wp.dot(
                    m.gravity, kin.point_jacobian_column(m, i, j, com, s))
        return total

    @wp.func
    def spring_length_derivative(m: ModelArrays, i: int, k: int, s: Scratch):
        """dl_k / dq_j for spring k across joint j (its body_a side does not move with q_j)."""
        a, b = springs.spring_geometry(m, i, k, s)
        unit = wp.normalize(b - a)
        return wp.dot(unit, kin.point_jacobian_column(m, i, m.spring_dof[k], b, s))

    @T.kernel("statics")
    def spring_lengths(m: ModelArrays, q: wp.array2d(dtype=scalar), s: Scratch,
                       out: wp.array2d(dtype=scalar)):
        i = wp.tid()
        kin.forward_kinematics(m, i, q, s)
        for k in range(m.n_springs):
            out[i, k] = springs.spring_length(m, i, k, s)

    @T.kernel("statics")
    def hold_rest_lengths(m: ModelArrays, q: wp.array2d(dtype=scalar),
                          stiffness: wp.array2d(dtype=scalar), spring_mode: int,
                          s: Scratch, out: wp.array2d(dtype=scalar)):
        """Rest lengths (or rest angles) that make posture q an equilibrium under gravity."""
        i = wp.tid()
        kin.forward_kinematics(m, i, q, s)
        for k in range(m.n_springs):
            j = m.spring_dof[k]
            share = scalar(0.0)
            for k2 in range(m.n_springs):
                if m.spring_dof[k2] == j:
                    share = share + scalar(1.0)
            load = gravity_force(m, i, j, s) / share
            if spring_mode == 0:
                out[i, k] = springs.spring_length(m, i, k, s) \
                    - load / (stiffness[i, k] * spring_length_derivative(m, i, k, s))
            else:
                out[i, k] = q[i, j] - load / stiffness[i, k]

    @T.kernel("statics")
    def end_effector(m: ModelArrays, q: wp.array2d(dtype=scalar), s: Scratch,
                     out: wp.array(dtype=vec3)):
        i = wp.tid()
        kin.forward_kinematics(m, i, q, s)
        out[i] = kin.world_point(i, m.ee_body, m.ee_point, s)

    @T.kernel("statics")
    def generalized_gravity(m: ModelArrays, q: wp.array2d(dtype=scalar), s: Scratch,
                            out: wp.array2d(dtype=scalar)):
        i = wp.tid()
        kin.forward_kinematics(m, i, q, s)
        for j in range(m.n_dof):
            out[i, j] = gravity_force(m, i, j, s)

    return SimpleNamespace(spring_lengths=spring_lengths, hold_rest_lengths=hold_rest_lengths,
                           end_effector=end_effector, generalized_gravity=generalized_gravity,
                           gravity_force=gravity_force)
