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
  I_b, I^A_b = I_b + sum of the children's shares, U_b = I^A_b S_b, D_b = S_b . U_b,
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
                   spring_force, add_to_parent, apply_springs) -> SimpleNamespace:
    """The link-frame forward dynamics over lanes (any width; warp_ep/simd.py runs it at one
    lane per thread), built on simd.py's structs and its spring and accumulation helpers."""
    f32 = wp.float32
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
    def sym33(I: lane_inertia, o: int):
        """The symmetric block of I at row offset o (0: A, 15: M) as a full 3x3 matrix."""
        return wp.matrix_from_rows(I[o], I[o + 3], I[o + 4], I[o + 3], I[o + 1], I[o + 5],
                                   I[o + 4], I[o + 5], I[o + 2])

    @wp.func
    def set_sym33(I: lane_inertia, o: int, A: lane33):
        """I with its symmetric block at row offset o set from the symmetric 3x3 matrix A."""
        out = I
        out[o] = A[0]
        out[o + 1] = A[4]
        out[o + 2] = A[8]
        out[o + 3] = A[1]
        out[o + 4] = A[2]
        out[o + 5] = A[5]
        return out

    @wp.func
    def transpose33(A: lane33):
        return wp.matrix_from_rows(A[0], A[3], A[6], A[1], A[4], A[7], A[2], A[5], A[8])

    @wp.func
    def skew33(r: lane3):
        """[r]x, so that [r]x a = r x a."""
        zero = lane()
        return wp.matrix_from_rows(zero, -r[2], r[1], r[2], zero, -r[0], -r[1], r[0], zero)

    @wp.func
    def inertia_to_parent(rot: lane33, offset: lane3, I: lane_inertia):
        """X^T I X: a spatial inertia [[A, B], [B^T, M]] from the child's frame to the parent's.
        Rotated, A' = R A R^T, B' = R B R^T, M' = R M R^T; moved by r, M'' = M',
        B'' = B' + [r]x M' and A'' = A' - B' [r]x + [r]x B''^T."""
        rot_t = transpose33(rot)
        A = L.matmul33(rot, L.matmul33(sym33(I, 0), rot_t))
        B = L.matmul33(rot, L.matmul33(wp.matrix_from_rows(I[6], I[7], I[8], I[9], I[10], I[11],
                                                           I[12], I[13], I[14]), rot_t))
        M = L.matmul33(rot, L.matmul33(sym33(I, 15), rot_t))
        r_x = skew33(offset)
        B = B + L.matmul33(r_x, M)
        A = A - L.matmul33(B - L.matmul33(r_x, M), r_x) + L.matmul33(r_x, transpose33(B))
        out = lane_inertia()
        for e in range(9):
            out[6 + e] = B[e]
        return set_sym33(set_sym33(out, 0, A), 15, M)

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
        body frames, stored in s), root to leaves; tau cleared for the joint springs."""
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
                if parent >= 0:
                    L.store3(s.f_n, g, parent, parent_f_n - L.cross3(a, force_on_b))
                    L.store3(s.f_f, g, parent, parent_f_f - force_on_b)
            L.store3(s.f_n, g, b, f_n)
            L.store3(s.f_f, g, b, f_f)
            if p.spring_mode != 0:
                s.tau[g, b] = lane()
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
    def articulated_body(m: ModelArrays, p: LaneParams, g: int, q: wp.array2d(dtype=lane),
                         qd: wp.array2d(dtype=lane), s: LaneScratch):
        """Passes 2 and 3 in body frames (module docstring); writes s.qdd."""
        carry_inertia = lane_inertia()
        carry_n = lane3()
        carry_f = lane3()
        for r in range(m.n_dof):
            b = m.n_dof - 1 - r
            w, v, bias_w, bias_v = velocity_product(m, g, b, qd, s)
            inertia = body_inertia(m, b)
            mom_top, mom_bottom = L.inertia_apply(inertia, w, v)
            force_n, force_f = L.cross_force(w, v, mom_top, mom_bottom)
            force_n = force_n - L.load3(s.f_n, g, b)
            force_f = force_f - L.load3(s.f_f, g, b)
            if p.chain_child[b] != 0:
                inertia = inertia + carry_inertia
                force_n = force_n + carry_n
                force_f = force_f + carry_f
            elif m.has_children[b] != 0:
                inertia = inertia + L.load_inertia(s.art_inertia, g, b)
                force_n = force_n + L.load3(s.art_n, g, b)
                force_f = force_f + L.load3(s.art_f, g, b)
            s_top, s_bottom = motion_subspace(m, b)
            U_top, U_bottom = L.inertia_apply(inertia, s_top, s_bottom)
            d_inv = wp.cw_div(lane(f32(1.0)), L.dot3(s_top, U_top) + L.dot3(s_bottom, U_bottom))
            u = -L.dot3(s_top, force_n) - L.dot3(s_bottom, force_f)
            if p.spring_mode != 0:
                u = u + s.tau[g, b]
            L.store3(s.u_top, g, b, U_top)
            L.store3(s.u_bottom, g, b, U_bottom)
            s.d_inv[g, b] = d_inv
            s.u[g, b] = u
            parent = m.parent[b]
            if parent >= 0:
                inertia_a = L.inertia_minus_outer(inertia, U_top, U_bottom, d_inv)
                pass_n, pass_f = L.inertia_apply(inertia_a, bias_w, bias_v)
                u_d = L.mul(u, d_inv)
                pass_n = force_n + pass_n + L.scale3(U_top, u_d)
                pass_f = force_f + pass_f + L.scale3(U_bottom, u_d)
                rot, offset = joint_transform(m, p, b, q[g, b])
                inertia_a = inertia_to_parent(rot, offset, inertia_a)
                pass_n, pass_f = force_to_parent(rot, offset, pass_n, pass_f)
                if p.chain_child[parent] != 0:
                    carry_inertia = inertia_a
                    carry_n = pass_n
                    carry_f = pass_f
                else:
                    add_to_parent(m, g, b, inertia_a, pass_n, pass_f, s)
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
        articulated_body(m, p, g, q, qd, s)

    return SimpleNamespace(forward_dynamics=forward_dynamics, joint_transform=joint_transform,
                           inertia_to_parent=inertia_to_parent)
