"""Forward dynamics by the articulated-body algorithm (Featherstone 2008, Table 7.1), O(n).

Solves paper Eq. 7, ``tau = I(q) qdd + C(q, qd) qd + G(q)``, for ``qdd`` without forming I(q).
Everything is in world coordinates (spatial.py), so no per-body coordinate transforms appear:

pass 1, root to leaves:  v_i = v_p + S_i qd_i,   c_i = v_i x S_i qd_i
pass 2, leaves to root:  I^A_i = I_i + (children's terms),
                         p^A_i = v_i x* I_i v_i - f_ext_i + (children's terms),
                         U_i = I^A_i S_i,   D_i = S_i . U_i,   u_i = tau_i - S_i . p^A_i
                         I^A_p += I^A_i - U_i U_i^T / D_i
                         p^A_p += p^A_i + (I^A_i - U_i U_i^T / D_i) c_i + U_i u_i / D_i
pass 3, root to leaves:  a'_i = a_p + c_i,   qdd_i = (u_i - U_i . a'_i) / D_i,
                         a_i = a'_i + S_i qdd_i,  with a_world = (0, -g) (gravity as a base
                         acceleration).

The CPU SIMD fast path repeats this ABA over lanes of 8 instances (simd.py); a change here needs
the same change there (tests/test_simd.py holds the two to each other).
"""


from types import SimpleNamespace

import warp as wp


def make_dynamics(T: SimpleNamespace, sp: SimpleNamespace, st: SimpleNamespace,
                  kin: SimpleNamespace, springs: SimpleNamespace, contacts: SimpleNamespace):
    scalar, vec3, vec6 = T.scalar, T.vec3, T.vec6
    ModelArrays, Scratch = st.ModelArrays, st.Scratch
    Contact = contacts.Contact

    @wp.func
    def body_inertia_world(m: ModelArrays, i: int, b: int, s: Scratch):
        R = s.rot[i, b]
        inertia_world = R * m.body_inertia[b] * wp.transpose(R)
        return sp.rigid_inertia(m.body_mass[b], kin.world_com(m, i, b, s), inertia_world)

    @wp.func
    def body_velocities(m: ModelArrays, i: int, qd: wp.array2d(dtype=scalar), s: Scratch):
        """v_i and c_i for every body (needs forward kinematics)."""
        for b in range(m.n_dof):
            p = m.parent[b]
            v_parent = vec6()
            if p >= 0:
                v_parent = s.vel[i, p]
            joint_vel = s.motion[i, b] * qd[i, b]
            v = v_parent + joint_vel
            s.vel[i, b] = v
            s.bias_acc[i, b] = sp.cross_motion(v, joint_vel)

    @wp.func
    def clear_forces(m: ModelArrays, i: int, s: Scratch):
        for b in range(m.n_dof):
            s.f_ext[i, b] = vec6()
            s.tau[i, b] = scalar(0.0)

    @wp.func
    def articulated_body(m: ModelArrays, i: int, qdd: wp.array2d(dtype=scalar), s: Scratch):
        """Passes 1b-3 of the ABA given kinematics, velocities, f_ext and tau; writes qdd.

        Pass 1b is folded into pass 2: body b's own I_b and p_b are formed when b is reached
        and added to what its children passed up, so I^A_b is never written just to be read
        back. The first child to reach a parent (the highest-numbered one) writes the parent's
        sums instead of adding to them, so they need no clearing, and a body without children
        reads none. That cuts the articulated-inertia traffic (36 numbers per access) roughly in
        half, which is what a memory-bound GPU launch pays for."""
        for r in range(m.n_dof):
            b = m.n_dof - 1 - r
            inertia = body_inertia_world(m, i, b, s)
            v = s.vel[i, b]
            force = sp.cross_force(v, inertia * v) - s.f_ext[i, b]
            if m.has_children[b] != 0:
                inertia = inertia + s.art_inertia[i, b]
                force = force + s.art_force[i, b]
            S = s.motion[i, b]
            U = inertia * S
            d_inv = scalar(1.0) / wp.dot(S, U)
            u = s.tau[i, b] - wp.dot(S, force)
            s.u_vec[i, b] = U
            s.d_inv[i, b] = d_inv
            s.u_scalar[i, b] = u
            p = m.parent[b]
            if p >= 0:
                inertia_a = inertia - wp.outer(U * d_inv, U)
                force_a = force + inertia_a * s.bias_acc[i, b] + U * (u * d_inv)
                if m.first_child[b] != 0:
                    s.art_inertia[i, p] = inertia_a
                    s.art_force[i, p] = force_a
                else:
                    s.art_inertia[i, p] = s.art_inertia[i, p] + inertia_a
                    s.art_force[i, p] = s.art_force[i, p] + force_a
        base_acc = sp.join(vec3(), -m.gravity)
        for b in range(m.n_dof):
            p = m.parent[b]
            a_parent = base_acc
            if p >= 0:
                a_parent = s.acc[i, p]
            a = a_parent + s.bias_acc[i, b]
            acc_joint = (s.u_scalar[i, b] - wp.dot(s.u_vec[i, b], a)) * s.d_inv[i, b]
            qdd[i, b] = acc_joint
            s.acc[i, b] = a + s.motion[i, b] * acc_joint

    @wp.func
    def forward_dynamics(m: ModelArrays, i: int, q: wp.array2d(dtype=scalar),
                         qd: wp.array2d(dtype=scalar), rest: wp.array2d(dtype=scalar),
                         stiffness: wp.array2d(dtype=scalar), damping: wp.array2d(dtype=scalar),
                         spring_mode: int, contact: Contact, update_contacts: int, s: Scratch,
                         qdd: wp.array2d(dtype=scalar)):
        """qdd = I(q)^-1 (tau_springs + J^T f_contact - C qd - G) for instance i;
        ``update_contacts`` moves the stiction anchors (once per time step)."""
        kin.forward_kinematics(m, i, q, s)
        body_velocities(m, i, qd, s)
        clear_forces(m, i, s)
        springs.apply_springs(m, i, q, qd, rest, stiffness, damping, spring_mode, s)
        contacts.apply_contacts(m, i, contact, update_contacts, s)
        articulated_body(m, i, qdd, s)

    @wp.func
    def mechanical_energy(m: ModelArrays, i: int, q: wp.array2d(dtype=scalar),
                          qd: wp.array2d(dtype=scalar), rest: wp.array2d(dtype=scalar),
                          stiffness: wp.array2d(dtype=scalar), spring_mode: int, s: Scratch):
        """Kinetic + gravitational + elastic energy of instance i."""
        kin.forward_kinematics(m, i, q, s)
        body_velocities(m, i, qd, s)
        energy = scalar(0.0)
        for b in range(m.n_dof):
            v = s.vel[i, b]
            energy = energy + scalar(0.5) * wp.dot(v, body_inertia_world(m, i, b, s) * v)
            energy = energy - m.body_mass[b] * wp.dot(m.gravity, kin.world_com(m, i, b, s))
        return energy + springs.spring_energy(m, i, q, rest, stiffness, spring_mode, s)

    return SimpleNamespace(forward_dynamics=forward_dynamics, mechanical_energy=mechanical_energy,
                           body_velocities=body_velocities, articulated_body=articulated_body,
                           clear_forces=clear_forces, body_inertia_world=body_inertia_world)
