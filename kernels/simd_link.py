"""The one-lane (CUDA) time step's ABA in link coordinates: every body quantity in its own frame.

simd.py's world-frame ABA stores, per body and step, the world rotation and origin, the motion
subspace, the velocity, the velocity-product term and the spring forces for the later passes
(37 numbers) and reads them back twice: at one lane per thread on a GPU those round trips to
DRAM are what a step waits for (docs/performance.md). In link coordinates (Featherstone,
*Rigid Body Dynamics Algorithms*, 2008, ch. 7, the body-frame form) the motion subspace and
each body's own spatial inertia are constants of the model, and the joint transform is rebuilt
from q_b where a pass needs it, so the tree pass stores only the velocity and the spring
forces (12 numbers) and the velocity-product term is recomputed from them. Same dynamics, other
rounding: held to the world-frame kernel at float32 tolerance (tests/test_simd_link.py).

Per body b with parent p (a root's parent is the world), in b's frame:

* joint transform: R_pb = joint_rot_b Rot(k_b, q_b) (revolute) or joint_rot_b (prismatic) holds
  b's axes in p's frame, r_pb = joint_pos_b (+ joint_rot_b k_b q_b, prismatic) b's origin there;
  the motion subspace S_b = (k_b, 0) (revolute: b's origin is on its axis) or (0, k_b);
* tree pass (root to leaves): v_b = X_b v_p + S_b qd_b with X_b (w, v) = (R^T w, R^T (v + w x r)),
  and each muscle spring joining b to p (Eq. 6) in p's frame, its force on b taken to b's frame
  (f_b = R^T F, n_b = point_b x f_b) and on p kept in p's (-F, -point_a x F);
* pass 2 (leaves to root): c_b = v_b x S_b qd_b, p_b = v_b x* I_b v_b - f_b with the constant
  I_b, I^A_b = I_b + sum of the children's shares, U_b = I^A_b S_b, D_b = S_b . U_b + armature
  (+ h sum B r^2 under "eulerdamp", simd.py),
  u_b = tau_b - S_b . p^A_b, and b's share of p's sums X_b^T I^a X_b and X_b^T p^a with
  I^a = I^A - U U^T / D and p^a = p^A + I^a c + U u / D;
* pass 3 (root to leaves): a_b = X_b a_p + c_b (a_world = -g), qdd_b = (u_b - U_b . a_b) / D_b,
  a_b += S_b qdd_b.

Used where nothing else needs the world pose during the step: models without ground contact or
a fall test whose muscle springs each join a body to its parent (warp_ep/simd.py decides; the
rest take the world-frame kernel). The chain hand-over of simd.py (body b + 1 is b's only
child: values passed in registers, not through scratch) is kept in all three passes. In the
scratch (simd.LaneScratch) vel_w / vel_v and f_n / f_f hold body-frame values on this path,
and rot, pos, s_top, s_bottom, bias_w, bias_v are not used.
"""


from types import SimpleNamespace

import warp as wp


def make_simd_link(L: SimpleNamespace, ModelArrays, LaneParams, LaneScratch, LaneContact,
                   spring_force, add_to_parent, apply_springs, *, eulerdamp: bool = False,
                   unit_vector=None, moment_arm=None, implicit_damping=None) -> SimpleNamespace:
    """The link-frame forward dynamics over lanes (any width; warp_ep/simd.py runs it at one
    lane per thread), built on simd.py's structs and its spring and accumulation helpers;
    ``eulerdamp``: with simd.py's implicit damping (its helpers unit_vector, moment_arm and
    implicit_damping; apply_springs must be its eulerdamp version too)."""
    real = L.real
    lane, lane3, lane33, lane_inertia = L.lane, L.lane3, L.lane33, L.lane_inertia

    # ---- frames and transforms ----------------------------------------------------------------
    @wp.func
    def joint_transform(m: ModelArrays, p: LaneParams, b: int, q_b: lane):
        """(R_pb, r_pb): body b's axes and origin in its parent's frame."""
        k = m.joint_axis[b]
        if m.joint_type[b] == 0:
            sn, c = L.sincos(q_b)
            rot = L.axis_angle(k, c, sn)
            if p.joint_rot_identity[b] == 0:
                rot = L.const_matmul33(m.joint_rot[b], rot)
            return rot, L.broadcast3(m.joint_pos[b])
        frame_rot = L.broadcast33(m.joint_rot[b])
        return frame_rot, L.broadcast3(m.joint_pos[b]) + L.scale3(L.rotate_const(frame_rot, k), q_b)

    @wp.func
    def motion_subspace(m: ModelArrays, b: int):
        """S_b in b's frame: (k, 0) for a revolute joint, (0, k) for a prismatic one."""
        axis = L.broadcast3(m.joint_axis[b])
        if m.joint_type[b] == 0:
            return axis, lane3()
        return lane3(), axis

    @wp.func
    def motion_to_child(rot: lane33, offset: lane3, w: lane3, v: lane3):
        """A motion vector from the parent's frame to the child's: (R^T w, R^T (v + w x r))."""
        return L.rotate_t(rot, w), L.rotate_t(rot, v + L.cross3(w, offset))

    @wp.func
    def force_to_parent(rot: lane33, offset: lane3, n: lane3, f: lane3):
        """A force vector from the child's frame to the parent's: (R n + r x R f, R f)."""
        f_parent = L.rotate(rot, f)
        return L.rotate(rot, n) + L.cross3(offset, f_parent), f_parent

    @wp.func
    def rows3(R: lane33, i: int):
        """Row i of R as a lane3."""
        return L.v3(R[3 * i], R[3 * i + 1], R[3 * i + 2])

    @wp.func
    def block_apply(I: lane_inertia, x: lane3):
        """The off-diagonal block B of I times x."""
        return L.v3(L.fma(I[8], x[2], L.fma(I[7], x[1], L.mul(I[6], x[0]))),
                    L.fma(I[11], x[2], L.fma(I[10], x[1], L.mul(I[9], x[0]))),
                    L.fma(I[14], x[2], L.fma(I[13], x[1], L.mul(I[12], x[0]))))

    @wp.func
    def sym_rotate(I: lane_inertia, o: int, R: lane33, out: lane_inertia):
        """out with its symmetric block at offset o set to R S R^T, S the block of I at o:
        (R S R^T)_ij = r_i . (S r_j) for the rows r_i of R."""
        r0 = rows3(R, 0)
        r1 = rows3(R, 1)
        r2 = rows3(R, 2)
        t0 = L.sym_apply(I, o, r0)
        t1 = L.sym_apply(I, o, r1)
        t2 = L.sym_apply(I, o, r2)
        result = out
        result[o] = L.dot3(r0, t0)
        result[o + 1] = L.dot3(r1, t1)
        result[o + 2] = L.dot3(r2, t2)
        result[o + 3] = L.dot3(r0, t1)
        result[o + 4] = L.dot3(r0, t2)
        result[o + 5] = L.dot3(r1, t2)
        return result

    @wp.func
    def inertia_to_parent(rot: lane33, offset: lane3, I: lane_inertia):
        """X^T I X: a spatial inertia [[A, B], [B^T, M]] from the child's frame to the parent's.
        Rotated, A' = R A R^T, B' = R B R^T, M' = R M R^T; moved by r, M'' = M',
        B'' = B' + [r]x M' and A'' = A' - B' [r]x + [r]x B''^T, i.e. column j of B'' is
        B'_j + r x M'_j and A''_ij = A'_ij + (r x B'_row i)_j + (r x B''_row j)_i.
        Written as 3-vector products so that few values are live at once (registers)."""
        out = sym_rotate(I, 15, rot, sym_rotate(I, 0, rot, lane_inertia()))
        # B' = R B R^T, row by row: B'_ij = r_i . (B r_j)
        r0 = rows3(rot, 0)
        r1 = rows3(rot, 1)
        r2 = rows3(rot, 2)
        u0 = block_apply(I, r0)
        u1 = block_apply(I, r1)
        u2 = block_apply(I, r2)
        b0 = L.v3(L.dot3(r0, u0), L.dot3(r0, u1), L.dot3(r0, u2))  # row 0 of B'
        b1 = L.v3(L.dot3(r1, u0), L.dot3(r1, u1), L.dot3(r1, u2))
        b2 = L.v3(L.dot3(r2, u0), L.dot3(r2, u1), L.dot3(r2, u2))
        # B'' columns: B'_j + r x M'_j (M' symmetric: its column j is its row j)
        m0 = L.v3(out[15], out[18], out[19])
        m1 = L.v3(out[18], out[16], out[20])
        m2 = L.v3(out[19], out[20], out[17])
        c0 = L.cross3(offset, m0)
        c1 = L.cross3(offset, m1)
        c2 = L.cross3(offset, m2)
        n0 = L.v3(b0[0] + c0[0], b0[1] + c1[0], b0[2] + c2[0])  # rows of B''
        n1 = L.v3(b1[0] + c0[1], b1[1] + c1[1], b1[2] + c2[1])
        n2 = L.v3(b2[0] + c0[2], b2[1] + c1[2], b2[2] + c2[2])
        x0 = L.cross3(offset, b0)
        x1 = L.cross3(offset, b1)
        x2 = L.cross3(offset, b2)
        y0 = L.cross3(offset, n0)
        y1 = L.cross3(offset, n1)
        y2 = L.cross3(offset, n2)
        out[0] = out[0] + x0[0] + y0[0]
        out[1] = out[1] + x1[1] + y1[1]
        out[2] = out[2] + x2[2] + y2[2]
        out[3] = out[3] + x0[1] + y1[0]
        out[4] = out[4] + x0[2] + y2[0]
        out[5] = out[5] + x1[2] + y2[1]
        for c in range(3):
            out[6 + c] = n0[c]
            out[9 + c] = n1[c]
            out[12 + c] = n2[c]
        return out

    @wp.func
    def body_inertia(m: ModelArrays, b: int):
        """I_b in b's frame about its origin: [[Ic + m (|c|^2 1 - c c^T), m [c]x], [., m 1]]
        with the COM c and the inertia Ic about it (both in b's frame): constants."""
        return L.rigid_inertia(m.body_mass[b], L.broadcast3(m.body_com[b]), L.identity33(),
                               m.body_inertia[b])

    # ---- the three passes ---------------------------------------------------------------------
    @wp.func
    def tree_pass(m: ModelArrays, p: LaneParams, g: int, q: wp.array2d(dtype=lane),
                  qd: wp.array2d(dtype=lane), rest: wp.array2d(dtype=lane), s: LaneScratch):
        """Velocities v_b and the forces of the springs that join each body to its parent (in
        body frames, stored in s), root to leaves; tau cleared for the joint springs; with
        eulerdamp, each body's h B r^2 (simd.py) set, r taken in b's frame: the spring's
        direction R^T u there and the motion subspace S_b, at b's point."""
        prev_w = lane3()
        prev_v = lane3()
        prev_f_n = lane3()
        prev_f_f = lane3()
        for b in range(m.n_dof):
            parent = m.parent[b]
            parent_w = prev_w
            parent_v = prev_v
            parent_f_n = prev_f_n
            parent_f_f = prev_f_f
            if parent < 0:
                parent_w = lane3()
                parent_v = lane3()
            elif parent != b - 1:
                parent_w = L.load3(s.vel_w, g, parent)
                parent_v = L.load3(s.vel_v, g, parent)
                parent_f_n = L.load3(s.f_n, g, parent)
                parent_f_f = L.load3(s.f_f, g, parent)
            rot, offset = joint_transform(m, p, b, q[g, b])
            s_top, s_bottom = motion_subspace(m, b)
            w, v = motion_to_child(rot, offset, parent_w, parent_v)
            w = w + L.scale3(s_top, qd[g, b])
            v = v + L.scale3(s_bottom, qd[g, b])
            L.store3(s.vel_w, g, b, w)
            L.store3(s.vel_v, g, b, v)
            f_n = lane3()
            f_f = lane3()
            if wp.static(eulerdamp):
                damping_h = lane()
            k = p.body_spring[b]
            if k >= 0:
                # in the parent's frame (the world's for a root): the parent's point a is fixed
                # there, b's point is r + R point_b, moving at R (v + w x point_b)
                a = L.broadcast3(m.spring_point_a[k])
                va = lane3()
                if parent >= 0:
                    va = L.point_velocity(parent_w, parent_v, a)
                local_b = L.broadcast3(m.spring_point_b[k])
                point_b = offset + L.rotate(rot, local_b)
                vb = L.rotate(rot, L.point_velocity(w, v, local_b))
                force_on_b = spring_force(p, g, k, a, point_b, va, vb, rest)
                f_f = L.rotate_t(rot, force_on_b)
                f_n = L.cross3(local_b, f_f)
                if wp.static(eulerdamp):
                    damping_h = implicit_damping(p, g, k, moment_arm(
                        L.rotate_t(rot, unit_vector(a, point_b)), local_b, s_top, s_bottom))
                if parent >= 0:
                    L.store3(s.f_n, g, parent, parent_f_n - L.cross3(a, force_on_b))
                    L.store3(s.f_f, g, parent, parent_f_f - force_on_b)
            L.store3(s.f_n, g, b, f_n)
            L.store3(s.f_f, g, b, f_f)
            if p.spring_mode != 0:
                s.tau[g, b] = lane()
            if wp.static(eulerdamp):
                s.damping_h[g, b] = damping_h
            prev_w = w
            prev_v = v
            prev_f_n = f_n
            prev_f_f = f_f

    @wp.func
    def velocity_product(m: ModelArrays, g: int, b: int, qd: wp.array2d(dtype=lane),
                         s: LaneScratch):
        """(v_b, c_b = v_b x S_b qd_b) from the stored velocity."""
        w = L.load3(s.vel_w, g, b)
        v = L.load3(s.vel_v, g, b)
        s_top, s_bottom = motion_subspace(m, b)
        bias_w, bias_v = L.cross_motion(w, v, L.scale3(s_top, qd[g, b]),
                                        L.scale3(s_bottom, qd[g, b]))
        return w, v, bias_w, bias_v

    @wp.func
    def body_pass2(m: ModelArrays, p: LaneParams, g: int, b: int, q: wp.array2d(dtype=lane),
                   qd: wp.array2d(dtype=lane), children_inertia: lane_inertia,
                   children_n: lane3, children_f: lane3, s: LaneScratch):
        """Pass 2 at body b, given the sum of its children's shares: stores U_b, 1/D_b, u_b and
        returns b's share of its parent's sums, X^T I^a X and X^T p^a (for a root: unused)."""
        w, v, bias_w, bias_v = velocity_product(m, g, b, qd, s)
        inertia = body_inertia(m, b)
        mom_top, mom_bottom = L.inertia_apply(inertia, w, v)
        force_n, force_f = L.cross_force(w, v, mom_top, mom_bottom)
        force_n = force_n - L.load3(s.f_n, g, b) + children_n
        force_f = force_f - L.load3(s.f_f, g, b) + children_f
        inertia = inertia + children_inertia
        s_top, s_bottom = motion_subspace(m, b)
        U_top, U_bottom = L.inertia_apply(inertia, s_top, s_bottom)
        # + the armature (and, eulerdamp, h D_b): diagonal terms of the mass matrix (simd.py)
        D = L.dot3(s_top, U_top) + L.dot3(s_bottom, U_bottom) + lane(m.joint_armature[b])
        if wp.static(eulerdamp):
            D = D + s.damping_h[g, b]
        d_inv = wp.cw_div(lane(real(1.0)), D)
        u = -L.dot3(s_top, force_n) - L.dot3(s_bottom, force_f)
        if p.spring_mode != 0:
            u = u + s.tau[g, b]
        L.store3(s.u_top, g, b, U_top)
        L.store3(s.u_bottom, g, b, U_bottom)
        s.d_inv[g, b] = d_inv
        s.u[g, b] = u
        inertia_a = L.inertia_minus_outer(inertia, U_top, U_bottom, d_inv)
        pass_n, pass_f = L.inertia_apply(inertia_a, bias_w, bias_v)
        u_d = L.mul(u, d_inv)
        pass_n = force_n + pass_n + L.scale3(U_top, u_d)
        pass_f = force_f + pass_f + L.scale3(U_bottom, u_d)
        rot, offset = joint_transform(m, p, b, q[g, b])
        pass_n, pass_f = force_to_parent(rot, offset, pass_n, pass_f)
        return inertia_to_parent(rot, offset, inertia_a), pass_n, pass_f

    @wp.func
    def articulated_inertias(m: ModelArrays, p: LaneParams, g: int, q: wp.array2d(dtype=lane),
                             qd: wp.array2d(dtype=lane), s: LaneScratch):
        """Pass 2 in body frames (module docstring): U, 1/D and u of every body into s.
        Leaves to root, one chain at a time (bodies first..last, each the only child of the one
        before it: p.chain_child), so that a link's share goes to its parent in registers with
        no branch: the chain's tip takes its children's sums from s, the chain's base adds its
        share to its parent's sums in s. (Handing over inside one loop over the bodies needs a
        branch per body on the carried 27 numbers, which kept about 80 more registers live.)"""
        last = m.n_dof - 1
        while last >= 0:
            first = last
            while first > 0 and p.chain_child[first - 1] != 0:
                first = first - 1
            carry_inertia = lane_inertia()
            carry_n = lane3()
            carry_f = lane3()
            if m.has_children[last] != 0:
                carry_inertia = L.load_inertia(s.art_inertia, g, last)
                carry_n = L.load3(s.art_n, g, last)
                carry_f = L.load3(s.art_f, g, last)
            for i in range(last - first + 1):
                carry_inertia, carry_n, carry_f = body_pass2(m, p, g, last - i, q, qd,
                                                             carry_inertia, carry_n, carry_f, s)
            if m.parent[first] >= 0:
                add_to_parent(m, g, first, carry_inertia, carry_n, carry_f, s)
            last = first - 1

    @wp.func
    def accelerations(m: ModelArrays, p: LaneParams, g: int, q: wp.array2d(dtype=lane),
                      qd: wp.array2d(dtype=lane), s: LaneScratch):
        """Pass 3 in body frames (module docstring): qdd of every body into s.qdd."""
        prev_a_w = lane3()
        prev_a_v = lane3()
        for b in range(m.n_dof):
            parent = m.parent[b]
            a_w = lane3()
            a_v = L.broadcast3(-m.gravity)  # gravity as the world's acceleration
            if parent >= 0:
                if p.chain_child[parent] != 0:
                    a_w = prev_a_w
                    a_v = prev_a_v
                else:
                    a_w = L.load3(s.acc_w, g, parent)
                    a_v = L.load3(s.acc_v, g, parent)
            rot, offset = joint_transform(m, p, b, q[g, b])
            a_w, a_v = motion_to_child(rot, offset, a_w, a_v)
            _w, _v, bias_w, bias_v = velocity_product(m, g, b, qd, s)
            a_w = a_w + bias_w
            a_v = a_v + bias_v
            qdd = L.mul(s.u[g, b] - L.dot3(L.load3(s.u_top, g, b), a_w)
                        - L.dot3(L.load3(s.u_bottom, g, b), a_v), s.d_inv[g, b])
            s.qdd[g, b] = qdd
            s_top, s_bottom = motion_subspace(m, b)
            a_w = a_w + L.scale3(s_top, qdd)
            a_v = a_v + L.scale3(s_bottom, qdd)
            if p.chain_child[b] == 0:  # else only b + 1 reads it, from prev_a
                L.store3(s.acc_w, g, b, a_w)
                L.store3(s.acc_v, g, b, a_v)
            prev_a_w = a_w
            prev_a_v = a_v

    @wp.func
    def forward_dynamics(m: ModelArrays, p: LaneParams, g: int, q: wp.array2d(dtype=lane),
                         qd: wp.array2d(dtype=lane), rest: wp.array2d(dtype=lane),
                         c: LaneContact, update_contacts: int, s: LaneScratch):
        """qdd of every body into s.qdd: the tree pass, the joint springs (simd.apply_springs;
        the muscle springs are all in the tree pass here), passes 2 and 3. The signature of
        simd.forward_dynamics; c and update_contacts are unused (no ground on this path)."""
        tree_pass(m, p, g, q, qd, rest, s)
        if p.spring_mode != 0:
            apply_springs(m, p, g, q, qd, rest, s)
        articulated_inertias(m, p, g, q, qd, s)
        accelerations(m, p, g, q, qd, s)

    # inertia_to_parent: also for tests/test_simd_link.py, which holds it to X^T I X
    return SimpleNamespace(forward_dynamics=forward_dynamics, inertia_to_parent=inertia_to_parent)
