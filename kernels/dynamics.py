"""Forward dynamics by the articulated-body algorithm (Featherstone 2008, Table 7.1), O(n).

Solves paper Eq. 7, ``tau = I(q) qdd + C(q, qd) qd + G(q)``, for ``qdd`` without forming I(q).

The ABA runs in joint frames (kinematics.py): body b's frame rotated so that its joint axis is
the local z axis. There every body's rigid inertia is a constant of the model, the motion
subspace is the constant ``S = e_z`` (revolute, angular z) or ``e_z`` in the linear part
(prismatic), so ``U = I^A S`` is a column of ``I^A`` and ``D`` one of its entries, and the
articulated inertia is kept as three 3x3 blocks (spatial.py) moved between neighbouring frames
by 3x3 rotations and a shift, never as a dense 6x6 transform. Writing ``X_b`` for the motion
transform from the parent's joint frame to b's, and ``X_b^T`` for the force transform back:

pass 1, root to leaves:  v_b = X_b v_p + S qd_b,   c_b = v_b x S qd_b,
                         I^A_b = I_b,   p^A_b = v_b x* I_b v_b - f_ext_b
pass 2, leaves to root:  U_b = I^A_b S,   D_b = S . U_b,   u_b = tau_b - S . p^A_b
                         I^a_b = I^A_b - U_b U_b^T / D_b
                         I^A_p += X_b^T I^a_b X_b,   p^A_p += X_b^T (p^A_b + I^a_b c_b + U_b u_b / D_b)
pass 3, root to leaves:  a'_b = X_b a_p + c_b,   qdd_b = (u_b - U_b . a'_b) / D_b,
                         a_b = a'_b + S qdd_b,  with a_world = (0, -g) (gravity as a base
                         acceleration).

Springs and contacts see the world: body velocities are formed in world coordinates at the world
origin (``s.vel``, from which every point velocity follows), and their forces arrive in ``s.f_ext``
in the same convention; both are brought into joint frames here.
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
        """Dense world-frame spatial inertia of body b at the world origin (energy only)."""
        R = s.rot[i, b]
        inertia_world = R * m.body_inertia[b] * wp.transpose(R)
        return sp.rigid_inertia(m.body_mass[b], kin.world_com(m, i, b, s), inertia_world)

    @wp.func
    def body_velocities(m: ModelArrays, i: int, qd: wp.array2d(dtype=scalar), s: Scratch):
        """World spatial velocity v_b of every body (needs forward kinematics)."""
        for b in range(m.n_dof):
            p = m.parent[b]
            v_parent = vec6()
            if p >= 0:
                v_parent = s.vel[i, p]
            s.vel[i, b] = v_parent + kin.world_motion(m, i, b, s) * qd[i, b]

    @wp.func
    def clear_forces(m: ModelArrays, i: int, s: Scratch):
        for b in range(m.n_dof):
            s.f_ext[i, b] = vec6()
            s.tau[i, b] = scalar(0.0)

    @wp.func
    def velocity_product(joint_type: int, v: vec6, rate: scalar):
        """c = v x S qd in the joint frame, where S qd has one non-zero entry."""
        if joint_type == 0:  # S qd = (0, 0, qd, 0, 0, 0)
            return rate * vec6(v[1], -v[0], scalar(0.0), v[4], -v[3], scalar(0.0))
        # S qd = (0, 0, 0, 0, 0, qd)
        zero = scalar(0.0)
        return rate * vec6(zero, zero, zero, v[1], -v[0], zero)

    @wp.func
    def rigid_bias_force(m: ModelArrays, b: int, v: vec6):
        """v x* I_b v for body b's rigid inertia, in its joint frame."""
        w = sp.top(v)
        com = m.frame_com[b]
        linear = m.body_mass[b] * (sp.bottom(v) - wp.cross(com, w))
        angular = m.frame_inertia[b] * w + wp.cross(com, linear)
        return sp.join(wp.cross(w, angular) + wp.cross(sp.bottom(v), linear),
                       wp.cross(w, linear))

    @wp.func
    def articulated_body(m: ModelArrays, i: int, qd: wp.array2d(dtype=scalar),
                         qdd: wp.array2d(dtype=scalar), s: Scratch):
        """Passes 1b-3 of the ABA given kinematics, world velocities, f_ext and tau; writes qdd."""
        for b in range(m.n_dof):
            frame = s.frame_rot[i, b]
            origin = s.pos[i, b]
            v = sp.motion_into(frame, origin, s.vel[i, b])
            s.bias_acc[i, b] = velocity_product(m.joint_type[b], v, qd[i, b])
            A, B, M = sp.rigid_inertia_blocks(m.body_mass[b], m.frame_com[b],
                                              m.frame_inertia[b])
            s.art_ang[i, b] = A
            s.art_cpl[i, b] = B
            s.art_lin[i, b] = M
            s.art_force[i, b] = rigid_bias_force(m, b, v) \
                - sp.force_into(frame, origin, s.f_ext[i, b])
        for r in range(m.n_dof):
            b = m.n_dof - 1 - r
            A = s.art_ang[i, b]
            B = s.art_cpl[i, b]
            M = s.art_lin[i, b]
            force = s.art_force[i, b]
            U_ang = vec3()
            U_lin = vec3()
            u = s.tau[i, b]
            if m.joint_type[b] == 0:  # S = (e_z, 0): U = I^A column 2
                U_ang = sp.column(A, 2)
                U_lin = B[2]  # row 2 of B = column 2 of B^T
                u = u - force[2]
            else:  # S = (0, e_z): U = I^A column 5
                U_ang = sp.column(B, 2)
                U_lin = sp.column(M, 2)
                u = u - force[5]
            U = sp.join(U_ang, U_lin)
            d_inv = scalar(1.0) / U[2]  # D = S . U
            if m.joint_type[b] != 0:
                d_inv = scalar(1.0) / U[5]
            s.u_vec[i, b] = U
            s.d_inv[i, b] = d_inv
            s.u_scalar[i, b] = u
            p = m.parent[b]
            if p >= 0:
                A = A - wp.outer(U_ang, U_ang) * d_inv
                B = B - wp.outer(U_ang, U_lin) * d_inv
                M = M - wp.outer(U_lin, U_lin) * d_inv
                c = s.bias_acc[i, b]
                c_ang = sp.top(c)
                c_lin = sp.bottom(c)
                force = force + sp.join(A * c_ang + B * c_lin,
                                        wp.transpose(B) * c_ang + M * c_lin) + U * (u * d_inv)
                rel = s.rel_rot[i, b]
                offset = s.rel_pos[i, b]
                A, B, M = sp.inertia_out_of(rel, offset, A, B, M)
                s.art_ang[i, p] = s.art_ang[i, p] + A
                s.art_cpl[i, p] = s.art_cpl[i, p] + B
                s.art_lin[i, p] = s.art_lin[i, p] + M
                s.art_force[i, p] = s.art_force[i, p] + sp.force_out_of(rel, offset, force)
        base_acc = sp.join(vec3(), -m.gravity)  # world frame = the roots' parent frame
        for b in range(m.n_dof):
            p = m.parent[b]
            a_parent = base_acc
            if p >= 0:
                a_parent = s.acc[i, p]
            a = sp.motion_into(s.rel_rot[i, b], s.rel_pos[i, b], a_parent) + s.bias_acc[i, b]
            acc_joint = (s.u_scalar[i, b] - wp.dot(s.u_vec[i, b], a)) * s.d_inv[i, b]
            qdd[i, b] = acc_joint
            if m.joint_type[b] == 0:
                a[2] = a[2] + acc_joint
            else:
                a[5] = a[5] + acc_joint
            s.acc[i, b] = a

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
        articulated_body(m, i, qd, qdd, s)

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
