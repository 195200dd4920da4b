"""Damped springs, paper Eq. 4-6: ``F = K (l - l_r) + B dl/dt``.

Muscle mode (the paper's): spring ``s`` joins point ``a`` on body ``A`` to point ``b`` on body
``B``. With ``u = (b - a) / l`` the tension ``F`` pulls ``b`` by ``-F u`` and ``a`` by ``+F u``;
as external spatial forces on the two bodies this is exactly the generalised force ``J^T f``
(for a spring spanning joint ``j`` alone, ``tau_j = ((b - o_j) x (-F u)) . axis_j``).

Joint mode (for comparison, DESIGN §6): a linear spring on the joint coordinate itself,
``tau_j = -K (q_j - q_r) - B dq_j/dt``, where the "rest length" array holds rest angles ``q_r``.

The CPU SIMD fast path repeats this spring law over lanes of 8 instances (simd.py); a change
here needs the same change there (tests/test_simd.py holds the two to each other).
"""


from types import SimpleNamespace

import warp as wp

MUSCLE = 0
JOINT = 1


def make_springs(T: SimpleNamespace, sp: SimpleNamespace, st: SimpleNamespace,
                 kin: SimpleNamespace):
    scalar, vec3 = T.scalar, T.vec3
    ModelArrays, Scratch = st.ModelArrays, st.Scratch

    @wp.func
    def spring_geometry(m: ModelArrays, i: int, k: int, s: Scratch):
        """World attachment points a, b of spring k (needs forward kinematics first)."""
        a = kin.world_point(i, m.spring_body_a[k], m.spring_point_a[k], s)
        b = kin.world_point(i, m.spring_body_b[k], m.spring_point_b[k], s)
        return a, b

    @wp.func
    def attachment_velocity(i: int, body: int, x: vec3, s: Scratch):
        if body < 0:
            return vec3()
        return sp.point_velocity(s.vel[i, body], x)

    @wp.func
    def spring_length(m: ModelArrays, i: int, k: int, s: Scratch):
        a, b = spring_geometry(m, i, k, s)
        return wp.length(b - a)

    @wp.func
    def apply_springs(m: ModelArrays, i: int, q: wp.array2d(dtype=scalar),
                      qd: wp.array2d(dtype=scalar),
                      rest: wp.array2d(dtype=scalar), stiffness: wp.array2d(dtype=scalar),
                      damping: wp.array2d(dtype=scalar), mode: int, s: Scratch):
        """Add every spring's force to s.f_ext (muscle mode) or s.tau (joint mode).
        Needs forward kinematics and body velocities."""
        for k in range(m.n_springs):
            K = stiffness[i, k]
            B = damping[i, k]
            if mode == 0:
                a, b = spring_geometry(m, i, k, s)
                delta = b - a
                length = wp.length(delta)
                unit = delta / length
                va = attachment_velocity(i, m.spring_body_a[k], a, s)
                vb = attachment_velocity(i, m.spring_body_b[k], b, s)
                length_rate = wp.dot(unit, vb - va)
                tension = K * (length - rest[i, k]) + B * length_rate  # Eq. 6
                force_on_b = -tension * unit
                body_b = m.spring_body_b[k]
                s.f_ext[i, body_b] = s.f_ext[i, body_b] + sp.force_at(b, force_on_b)
                body_a = m.spring_body_a[k]
                if body_a >= 0:
                    s.f_ext[i, body_a] = s.f_ext[i, body_a] - sp.force_at(a, force_on_b)
            else:
                j = m.spring_dof[k]
                s.tau[i, j] = s.tau[i, j] - K * (q[i, j] - rest[i, k]) - B * qd[i, j]

    @wp.func
    def spring_energy(m: ModelArrays, i: int, q: wp.array2d(dtype=scalar),
                      rest: wp.array2d(dtype=scalar), stiffness: wp.array2d(dtype=scalar),
                      mode: int, s: Scratch):
        """Elastic energy sum 1/2 K (l - l_r)^2 (needs forward kinematics)."""
        energy = scalar(0.0)
        for k in range(m.n_springs):
            stretch = scalar(0.0)
            if mode == 0:
                stretch = spring_length(m, i, k, s) - rest[i, k]
            else:
                stretch = q[i, m.spring_dof[k]] - rest[i, k]
            energy = energy + scalar(0.5) * stiffness[i, k] * stretch * stretch
        return energy

    return SimpleNamespace(spring_geometry=spring_geometry, spring_length=spring_length,
                           apply_springs=apply_springs, spring_energy=spring_energy)
