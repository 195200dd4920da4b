"""The engine's dynamics: one Warp thread advances a *group* of W instances held in lanes.

Written once over the lane algebra of lanes.py and generated per width and precision (8 float32
lanes on the CPU, one lane per thread on CUDA, one float64 lane on either): revolute and
prismatic joints, muscle or joint springs, ground contact with stiction (simd_contacts.py), the
free cylinder and static boxes (simd_objects.py, in the kernels built with them), the walking
balance rule (simd_gait.py); the time step, schedule and integrators are simd_step.py's.

Per step: forward kinematics R_b, x_b, S_b = (a, x_b x a); velocities v_b = v_p + S_b qd_b,
c_b = v_b x S_b qd_b; spring forces (paper Eq. 4-6) as world spatial forces; then forward
dynamics by the articulated-body algorithm (Featherstone 2008, Table 7.1), solving paper Eq. 7,
``tau = I(q) qdd + C(q, qd) qd + G(q)``, for ``qdd`` without forming I(q), in world coordinates
(no per-body transforms), each articulated inertia stored as its 21 independent entries:

pass 2, leaves to root:  I^A_i = I_i + (children's terms),
                         p^A_i = v_i x* I_i v_i - f_ext_i + (children's terms),
                         U_i = I^A_i S_i,   D_i = S_i . U_i + a_i,   u_i = tau_i - S_i . p^A_i
                         I^A_p += I^A_i - U_i U_i^T / D_i
                         p^A_p += p^A_i + (I^A_i - U_i U_i^T / D_i) c_i + U_i u_i / D_i
pass 3, root to leaves:  a'_i = a_p + c_i,   qdd_i = (u_i - U_i . a'_i) / D_i,
                         a_i = a'_i + S_i qdd_i,  with a_world = (0, -g) (gravity as a base
                         acceleration).

a_i is joint i's armature (Model.joint_armature): a diagonal term of the joint-space mass
matrix, which the ABA takes in D_i (it is the recursion's joint-space pivot). The integrator
"eulerdamp" (simd_step.py) adds h D_i, its implicit damping, there too (make_dynamics).

Springs (muscle mode, the paper's): spring ``s`` joins point ``a`` on body ``A`` to point ``b``
on body ``B``; with ``u = (b - a) / l`` the tension ``F = K (l - l_r) + B dl/dt`` pulls ``b`` by
``-F u`` and ``a`` by ``+F u``, as external spatial forces exactly the generalised force
``J^T f``. Joint mode (for comparison, DESIGN §6): ``tau_j = -K (q_j - q_r) - B dq_j/dt``, the
"rest length" array holding rest angles ``q_r``.

At one lane per thread (CUDA), models without ground contact, fall test, walking rule or
objects take the same dynamics in link coordinates instead (simd_link.py), which moves fewer
numbers per body through the scratch; everything else here is shared by both. The oracles
(tests/test_dynamics.py: the NumPy Lagrangian; tests/test_mujoco_parity.py: MuJoCo on the
exported MJCF; tests/test_invariants.py: energy and period) run on these kernels.

Lanes never mix: every operation is elementwise over the W instances, so a NaN in one lane
stays there. Arrays are indexed [group, ...] and hold one lane per element; warp_ep/simd.py
converts from and to the instance-major layout and pads the last group with copies of a real
instance, never written out.
"""


from functools import lru_cache
from types import SimpleNamespace

import warp as wp

from .simd_contacts import make_simd_contacts
from .simd_gait import make_simd_gait
from .simd_link import make_simd_link
from .simd_objects import make_simd_objects


def make_simd(L: SimpleNamespace, K: SimpleNamespace, objects: bool = False,
              integrator: str = "euler") -> SimpleNamespace:
    """The lane dynamics over ``L`` with the posture kernels ``K`` of the same precision (their
    model struct; with ``objects``, their cylinder and box structs and contact laws,
    simd_objects.py), for the time steps of ``integrator`` (RK4's stage arrays and
    eulerdamp's damping sums are fields of the scratch only in their own variants, so that
    the Euler kernels' structs carry nothing they do not use). Each variant is a Warp module
    of its own."""
    st = K.structs
    W = L.width
    real = L.real
    lane, ilane, lane3, lane33, lane_inertia = L.lane, L.ilane, L.lane3, L.lane33, L.lane_inertia
    ModelArrays = st.ModelArrays  # the model struct (kernels/structs.py), same precision
    # one Warp module per (width, precision); float32 keeps the plain name
    module = f"warp_ep_simd{W}" + ("" if L.precision == "float32" else "_" + L.precision) + \
        ("_objects" if objects else "") + ("" if integrator == "euler" else "_" + integrator)

    @wp.struct
    class LaneScratch:
        # [group, body, component] arrays of lanes (L.Comp; read and written through
        # L.load3 / L.store3 and their 3x3 and inertia versions), [group, body] for one number
        rot: L.Comp  # body world rotation
        pos: L.Comp  # body world origin
        s_top: L.Comp  # motion subspace S_b = (s_top, s_bottom)
        s_bottom: L.Comp
        vel_w: L.Comp  # body spatial velocity v_b = (vel_w, vel_v)
        vel_v: L.Comp
        bias_w: L.Comp  # velocity-product acceleration c_b
        bias_v: L.Comp
        art_inertia: L.Comp  # children's share of I^A_b
        art_n: L.Comp  # children's share of p^A_b
        art_f: L.Comp
        u_top: L.Comp  # U_b = I^A_b S_b
        u_bottom: L.Comp
        d_inv: wp.array2d(dtype=lane)  # 1 / (S_b . U_b)
        u: wp.array2d(dtype=lane)  # tau_b - S_b . p^A_b
        acc_w: L.Comp  # body spatial acceleration a_b
        acc_v: L.Comp
        f_n: L.Comp  # external spatial force on body b (springs)
        f_f: L.Comp
        tau: wp.array2d(dtype=lane)  # generalised force at joint b (joint springs)
        qdd: wp.array2d(dtype=lane)
        if integrator == "eulerdamp":
            # h * sum of B (dl/dq_b)^2 over the springs at joint b, [group, body]
            damping_h: wp.array2d(dtype=lane)
        if integrator == "rk4":  # the stage state and weighted sums, [group, dof]
            q_stage: wp.array2d(dtype=lane)
            qd_stage: wp.array2d(dtype=lane)
            sum_v: wp.array2d(dtype=lane)
            sum_a: wp.array2d(dtype=lane)

    @wp.func
    def world_point(g: int, body: int, point: L.vec3, s: LaneScratch):
        if body < 0:
            return L.broadcast3(point)
        return L.load3(s.pos, g, body) + L.rotate_const(L.load33(s.rot, g, body), point)

    lane_objects = make_simd_objects(L, K, LaneScratch) if objects else None
    contacts = make_simd_contacts(L, ModelArrays, LaneScratch, world_point, lane_objects)
    LaneContact = contacts.LaneContact
    gait = make_simd_gait(L, ModelArrays, LaneScratch, LaneContact)
    LaneGait = gait.LaneGait

    @wp.struct
    class LaneParams:
        joint_rot_identity: wp.array(dtype=wp.int32)  # 1 where joint_rot is the identity
        body_spring: wp.array(dtype=wp.int32)  # [body] muscle spring to its parent (-1: none)
        spring_in_pass: wp.array(dtype=wp.int32)  # [spring] 1: applied by tree_pass
        stiffness: wp.array2d(dtype=lane)  # [group, spring]
        damping: wp.array2d(dtype=lane)
        ep_rest: wp.array3d(dtype=lane)  # [group, ep, spring]
        ep_q: wp.array3d(dtype=lane)  # [group, ep, dof]
        ramp_steps: wp.array2d(dtype=ilane)  # [group, ep] T of Eq. 8
        n_eps: wp.array(dtype=ilane)
        switch_tol: wp.array(dtype=lane)
        spring_mode: int
        dt: real
        max_speed: real
        fall_body: int  # body whose origin height decides FALLEN (-1: never)
        fall_height: real
        ep_hold_steps: wp.array2d(dtype=ilane)  # [group, ep] >0: switch after this many steps
        cycle_start: wp.array(dtype=ilane)  # EP after the last one (>= 0: a cyclic gait)
        push_contact: wp.array2d(dtype=ilane)  # [group, ep] touchdown that fires a push
        push_spring: wp.array2d(dtype=ilane)  # [group, ep] spring the push lengthens
        push_amount: wp.array(dtype=lane)  # m added to that rest length during a push
        push_steps: wp.array(dtype=ilane)  # duration of a push, steps
        recentre_dof: int  # floating origin along this world slide (-1: none; simd_step.py)
        recentre_span: real  # m, the origin moves by this much at a time
        recentre_axis: L.vec3  # the slide's world axis
        gait: LaneGait  # state-dependent walking EPs (simd_gait.py; enabled = 0: none)
        chain_child: wp.array(dtype=wp.int32)  # [body] 1: body b + 1 is b's only child

    @wp.struct
    class LaneState:
        q: wp.array2d(dtype=lane)
        qd: wp.array2d(dtype=lane)
        rest: wp.array2d(dtype=lane)  # rest lengths in force
        ramp_from: wp.array2d(dtype=lane)  # rest lengths when the current EP was set
        ramp_to: wp.array2d(dtype=lane)  # the current EP's rest lengths
        target_q: wp.array2d(dtype=lane)  # the current EP's posture
        ramp_len: wp.array(dtype=lane)  # the current EP's T, as a float
        ep_index: wp.array(dtype=ilane)
        ramp_step: wp.array(dtype=ilane)
        ep_start_step: wp.array2d(dtype=ilane)  # [group, ep]
        step: wp.array(dtype=wp.int32)  # steps taken by the group's running lanes
        status: wp.array(dtype=ilane)
        push_left: wp.array(dtype=ilane)  # steps left of the push in force
        push_fired: wp.array(dtype=ilane)  # 1 once the current EP's push has fired
        origin: wp.array(dtype=lane)  # floating origin: the slide's shift so far, m

    @wp.struct
    class LaneRecorder:
        every: int
        n_frames: int
        q: wp.array3d(dtype=lane)  # [group, frame, dof]
        qd: wp.array3d(dtype=lane)
        rest: wp.array3d(dtype=lane)  # [group, frame, spring]: energy is formed from it later
        record_qd: int  # 0: qd and rest are not needed (simulate(outputs=...)), not written
        record_rest: int
        contact_force: wp.array3d(dtype=lane)  # [group, frame, sphere] normal force, N
        if objects:  # instance-major, [instance, frame, ...] (simd_objects.py)
            object_pose: wp.array3d(dtype=real)  # centre (m) and quaternion x, y, z, w
            object_velocity: wp.array3d(dtype=real)  # linear, angular (world)
            object_force: wp.array3d(dtype=real)  # [.., shape] each hand shape's f_n, N
            hand_force: wp.array3d(dtype=real)  # the hand's total force on it, N
            table_force: wp.array2d(dtype=real)  # the table's total normal force, N
            box_force: wp.array3d(dtype=real)  # [.., box] the body's normal force on it, N

    # ---- kinematics, velocities, springs, ABA --------------------------------------------------
    @wp.func
    def body_frame(m: ModelArrays, p: LaneParams, g: int, b: int, parent_rot: lane33,
                   parent_pos: lane3, q: wp.array2d(dtype=lane), s: LaneScratch):
        """kinematics.forward_kinematics for body b: its world rotation R_b, origin x_b and
        motion subspace S_b = (s_top, s_bottom) from its parent's rotation and origin (ignored
        for a root) and q_b, stored in s and returned."""
        frame_rot = L.broadcast33(m.joint_rot[b])
        frame_pos = L.broadcast3(m.joint_pos[b])
        if m.parent[b] >= 0:
            frame_pos = parent_pos + L.rotate_const(parent_rot, m.joint_pos[b])
            if p.joint_rot_identity[b] != 0:
                frame_rot = parent_rot
            else:
                frame_rot = L.matmul33_const(parent_rot, m.joint_rot[b])
        axis = L.rotate_const(frame_rot, m.joint_axis[b])
        rot = frame_rot
        pos = frame_pos
        s_top = lane3()
        s_bottom = axis
        if m.joint_type[b] == 0:
            sn, c = L.sincos(q[g, b])
            rot = L.matmul33(frame_rot, L.axis_angle(m.joint_axis[b], c, sn))
            s_top = axis
            s_bottom = L.cross3(frame_pos, axis)
        else:
            pos = frame_pos + L.scale3(axis, q[g, b])
        L.store33(s.rot, g, b, rot)
        L.store3(s.pos, g, b, pos)
        L.store3(s.s_top, g, b, s_top)
        L.store3(s.s_bottom, g, b, s_bottom)
        return rot, pos, s_top, s_bottom

    @wp.func
    def body_velocity(g: int, b: int, parent_w: lane3, parent_v: lane3, s_top: lane3,
                      s_bottom: lane3, qd: wp.array2d(dtype=lane), s: LaneScratch):
        """Body b's spatial velocity v_b = v_parent + S_b qd_b and velocity-product term
        c_b = v_b x S_b qd_b (dynamics.body_velocities for one body), stored and returned."""
        joint_w = L.scale3(s_top, qd[g, b])
        joint_v = L.scale3(s_bottom, qd[g, b])
        w = parent_w + joint_w
        v = parent_v + joint_v
        L.store3(s.vel_w, g, b, w)
        L.store3(s.vel_v, g, b, v)
        bias_w, bias_v = L.cross_motion(w, v, joint_w, joint_v)
        L.store3(s.bias_w, g, b, bias_w)
        L.store3(s.bias_v, g, b, bias_v)
        return w, v

    @wp.func
    def parent_velocity(m: ModelArrays, g: int, b: int, s: LaneScratch):
        """The spatial velocity of body b's parent (zero for a root)."""
        w = lane3()
        v = lane3()
        parent = m.parent[b]
        if parent >= 0:
            w = L.load3(s.vel_w, g, parent)
            v = L.load3(s.vel_v, g, parent)
        return w, v

    @wp.func
    def forward_kinematics(m: ModelArrays, p: LaneParams, g: int, q: wp.array2d(dtype=lane),
                           s: LaneScratch):
        """kinematics.forward_kinematics over lanes: body_frame for every body, written out here
        because calling body_frame from this loop made the 8-lane step about 7 % slower (its
        six returned values; the one-lane tree_pass calls it)."""
        for b in range(m.n_dof):
            parent = m.parent[b]
            frame_rot = L.broadcast33(m.joint_rot[b])
            frame_pos = L.broadcast3(m.joint_pos[b])
            if parent >= 0:
                parent_rot = L.load33(s.rot, g, parent)
                frame_pos = L.load3(s.pos, g, parent) + L.rotate_const(parent_rot, m.joint_pos[b])
                if p.joint_rot_identity[b] != 0:
                    frame_rot = parent_rot
                else:
                    frame_rot = L.matmul33_const(parent_rot, m.joint_rot[b])
            axis = L.rotate_const(frame_rot, m.joint_axis[b])
            if m.joint_type[b] == 0:
                sn, c = L.sincos(q[g, b])
                L.store33(s.rot, g, b, L.matmul33(frame_rot, L.axis_angle(m.joint_axis[b], c, sn)))
                L.store3(s.pos, g, b, frame_pos)
                L.store3(s.s_top, g, b, axis)
                L.store3(s.s_bottom, g, b, L.cross3(frame_pos, axis))
            else:
                L.store33(s.rot, g, b, frame_rot)
                L.store3(s.pos, g, b, frame_pos + L.scale3(axis, q[g, b]))
                L.store3(s.s_top, g, b, lane3())
                L.store3(s.s_bottom, g, b, axis)

    @wp.func
    def spring_force(p: LaneParams, g: int, k: int, a: lane3, b: lane3, va: lane3, vb: lane3,
                     rest: wp.array2d(dtype=lane)):
        """The force on body b of muscle spring k from point a to point b (velocities va, vb):
        -F u with the tension F = K (l - l_r) + B dl/dt (Eq. 6), u = (b - a) / l."""
        delta = b - a
        length = L.sqrt(L.dot3(delta, delta))
        unit = L.scale3(delta, wp.cw_div(lane(real(1.0)), length))
        length_rate = L.dot3(unit, vb - va)
        tension = L.mul(p.stiffness[g, k], length - rest[g, k]) + L.mul(p.damping[g, k],
                                                                          length_rate)
        return L.scale3(unit, -tension)

    # ---- implicit damping ("eulerdamp", simd_step.py) ---------------------------------------
    # The step solves (M + h D) qdd = f: the damping forces stay in f as they are, and each
    # joint's D_i, a diagonal term of the joint-space mass matrix like the armature, goes into
    # the ABA's D_i = S_i . U_i. A spring that joins body b to its parent changes length only
    # with q_b, so its damping force -B (dl/dt) (dl/dq_b) is -B r^2 qd_b with r = dl/dq_b: its
    # term of D is B r^2 at joint b alone. The sums, times h, are in s.damping_h.
    @wp.func
    def unit_vector(a: lane3, b: lane3):
        """(b - a) / |b - a| (the spring's direction, as in spring_force)."""
        delta = b - a
        return L.scale3(delta, wp.cw_div(lane(real(1.0)), L.sqrt(L.dot3(delta, delta))))

    @wp.func
    def moment_arm(unit: lane3, point: lane3, s_top: lane3, s_bottom: lane3):
        """r = dl/dq_j for a spring along ``unit`` pulling at ``point`` on a body that joint j
        moves with motion subspace (s_top, s_bottom), all in one frame: the point moves at
        (s_bottom + s_top x point) qd_j, so dl/dt = u . (s_bottom + s_top x point) qd_j."""
        return L.dot3(unit, s_bottom + L.cross3(s_top, point))

    @wp.func
    def implicit_damping(p: LaneParams, g: int, k: int, arm: lane):
        """h B_k r^2: spring k's term of h D at its joint, for moment arm r (1 for a joint
        spring, whose torque is -B qd)."""
        return p.dt * L.mul(p.damping[g, k], L.mul(arm, arm))

    @wp.func
    def body_momentum(m: ModelArrays, g: int, b: int, s: LaneScratch):
        """Body b's spatial inertia I_b at the world origin, world centre of mass, spatial
        velocity (w, v) and momentum I_b (w, v) (dynamics.body_inertia_world over lanes)."""
        R = L.load33(s.rot, g, b)
        com = L.load3(s.pos, g, b) + L.rotate_const(R, m.body_com[b])
        inertia = L.rigid_inertia(m.body_mass[b], com, R, m.body_inertia[b])
        w = L.load3(s.vel_w, g, b)
        v = L.load3(s.vel_v, g, b)
        mom_top, mom_bottom = L.inertia_apply(inertia, w, v)
        return inertia, com, w, v, mom_top, mom_bottom

    @wp.func
    def own_articulated(m: ModelArrays, g: int, b: int, s: LaneScratch):
        """Body b's own part of I^A_b and p^A_b: its rigid inertia and v x* I v - f_ext."""
        inertia, com, w, v, mom_top, mom_bottom = body_momentum(m, g, b, s)
        force_n, force_f = L.cross_force(w, v, mom_top, mom_bottom)
        force_n = force_n - L.load3(s.f_n, g, b)
        force_f = force_f - L.load3(s.f_f, g, b)
        return inertia, force_n, force_f

    @wp.func
    def add_to_parent(m: ModelArrays, g: int, b: int, inertia_a: lane_inertia, pass_n: lane3,
                      pass_f: lane3, s: LaneScratch):
        """Adds body b's share to its parent's sums in s (the first child to get there sets them)."""
        parent = m.parent[b]
        if m.first_child[b] != 0:
            L.store_inertia(s.art_inertia, g, parent, inertia_a)
            L.store3(s.art_n, g, parent, pass_n)
            L.store3(s.art_f, g, parent, pass_f)
        else:
            L.store_inertia(s.art_inertia, g, parent,
                            L.load_inertia(s.art_inertia, g, parent) + inertia_a)
            L.store3(s.art_n, g, parent, L.load3(s.art_n, g, parent) + pass_n)
            L.store3(s.art_f, g, parent, L.load3(s.art_f, g, parent) + pass_f)

    @wp.func
    def body_acceleration(g: int, b: int, a_w: lane3, a_v: lane3, s: LaneScratch):
        """Pass 3 at body b from its parent's acceleration (a_w, a_v):
        qdd_b = (u_b - U_b . (a_p + c_b)) / D_b (stored) and a_b = a_p + c_b + S_b qdd_b."""
        a_w = a_w + L.load3(s.bias_w, g, b)
        a_v = a_v + L.load3(s.bias_v, g, b)
        qdd = L.mul(s.u[g, b] - L.dot3(L.load3(s.u_top, g, b), a_w)
                    - L.dot3(L.load3(s.u_bottom, g, b), a_v),
                    s.d_inv[g, b])
        s.qdd[g, b] = qdd
        return a_w + L.scale3(L.load3(s.s_top, g, b), qdd), a_v + L.scale3(L.load3(s.s_bottom, g, b), qdd)

    def make_dynamics(eulerdamp: bool) -> SimpleNamespace:
        """The passes that differ with the integrator: with ``eulerdamp`` the spring code also
        sums h B r^2 per joint into s.damping_h and pass 2 adds it to D_i (linearly implicit
        damping, module docstring of simd_step.py); without, not a line of either is
        generated (``wp.static``). The armature is in D_i in both. Each call makes its own
        Warp functions, so the two never share generated code."""
        @wp.func
        def body_velocities(m: ModelArrays, g: int, qd: wp.array2d(dtype=lane), s: LaneScratch):
            """dynamics.body_velocities over lanes; also clears the body forces (and, eulerdamp,
            the damping sums)."""
            for b in range(m.n_dof):
                parent_w, parent_v = parent_velocity(m, g, b, s)
                _w, _v = body_velocity(g, b, parent_w, parent_v, L.load3(s.s_top, g, b),
                                       L.load3(s.s_bottom, g, b), qd, s)
                L.store3(s.f_n, g, b, lane3())
                L.store3(s.f_f, g, b, lane3())
                s.tau[g, b] = lane()
                if wp.static(eulerdamp):
                    s.damping_h[g, b] = lane()

        @wp.func
        def tree_pass(m: ModelArrays, p: LaneParams, g: int, q: wp.array2d(dtype=lane),
                      qd: wp.array2d(dtype=lane), rest: wp.array2d(dtype=lane), s: LaneScratch):
            """forward_kinematics, body_velocities and the muscle springs that join a body to its
            parent (p.body_spring) in one root-to-leaves pass, with the same arithmetic in the same
            order: a body's rotation, origin, motion subspace and velocity stay in registers for
            its velocity and its spring, and its force sums start there, so that the spring reloads
            nothing but its parent's forces (on a GPU the lane kernel is DRAM-bound:
            docs/performance.md). A body whose parent is the body just done (b - 1: the links of a
            chain) takes the parent's pose, velocity and forces from registers, not from s. The
            other springs follow in apply_springs."""
            prev_rot = lane33()
            prev_pos = lane3()
            prev_w = lane3()
            prev_v = lane3()
            prev_f_n = lane3()
            prev_f_f = lane3()
            for b in range(m.n_dof):
                parent = m.parent[b]
                parent_rot = prev_rot
                parent_pos = prev_pos
                parent_w = prev_w
                parent_v = prev_v
                parent_f_n = prev_f_n
                parent_f_f = prev_f_f
                if parent < 0:
                    parent_w = lane3()
                    parent_v = lane3()
                elif parent != b - 1:
                    parent_rot = L.load33(s.rot, g, parent)
                    parent_pos = L.load3(s.pos, g, parent)
                    parent_w = L.load3(s.vel_w, g, parent)
                    parent_v = L.load3(s.vel_v, g, parent)
                    parent_f_n = L.load3(s.f_n, g, parent)
                    parent_f_f = L.load3(s.f_f, g, parent)
                rot, pos, s_top, s_bottom = body_frame(m, p, g, b, parent_rot, parent_pos, q, s)
                w, v = body_velocity(g, b, parent_w, parent_v, s_top, s_bottom, qd, s)
                f_n = lane3()
                f_f = lane3()
                if wp.static(eulerdamp):
                    damping_h = lane()
                k = p.body_spring[b]
                if k >= 0:
                    a = L.broadcast3(m.spring_point_a[k])
                    va = lane3()
                    if parent >= 0:
                        a = parent_pos + L.rotate_const(parent_rot, m.spring_point_a[k])
                        va = L.point_velocity(parent_w, parent_v, a)
                    point_b = pos + L.rotate_const(rot, m.spring_point_b[k])
                    force_on_b = spring_force(p, g, k, a, point_b, va,
                                              L.point_velocity(w, v, point_b), rest)
                    if wp.static(eulerdamp):
                        damping_h = implicit_damping(p, g, k, moment_arm(
                            unit_vector(a, point_b), point_b, s_top, s_bottom))
                    f_n = f_n + L.cross3(point_b, force_on_b)
                    f_f = f_f + force_on_b
                    if parent >= 0:
                        L.store3(s.f_n, g, parent, parent_f_n - L.cross3(a, force_on_b))
                        L.store3(s.f_f, g, parent, parent_f_f - force_on_b)
                L.store3(s.f_n, g, b, f_n)
                L.store3(s.f_f, g, b, f_f)
                s.tau[g, b] = lane()
                if wp.static(eulerdamp):
                    s.damping_h[g, b] = damping_h
                prev_rot = rot
                prev_pos = pos
                prev_w = w
                prev_v = v
                prev_f_n = f_n
                prev_f_f = f_f

        @wp.func
        def apply_springs(m: ModelArrays, p: LaneParams, g: int, q: wp.array2d(dtype=lane),
                          qd: wp.array2d(dtype=lane), rest: wp.array2d(dtype=lane), s: LaneScratch):
            """springs.apply_springs over lanes (at one lane only the springs tree_pass left):
            tension K (l - l_r) + B dl/dt (Eq. 6) pulling b by -F u and a by +F u, or the joint
            spring -K (q - q_r) - B qd. With eulerdamp each adds h B r^2 to its joint's sum; a
            muscle spring that does not join body b to b's parent (none of a ModelBuilder's: it
            allows one joint per spring) moves with several joints, and its damping stays
            explicit (only the diagonal D is implicit)."""
            for k in range(m.n_springs):
                if wp.static(W == 1):
                    if p.spring_in_pass[k] != 0:
                        continue
                K = p.stiffness[g, k]
                B = p.damping[g, k]
                if p.spring_mode == 0:
                    body_a = m.spring_body_a[k]
                    body_b = m.spring_body_b[k]
                    a = world_point(g, body_a, m.spring_point_a[k], s)
                    b = world_point(g, body_b, m.spring_point_b[k], s)
                    va = lane3()
                    if body_a >= 0:
                        va = L.point_velocity(L.load3(s.vel_w, g, body_a),
                                              L.load3(s.vel_v, g, body_a), a)
                    vb = L.point_velocity(L.load3(s.vel_w, g, body_b),
                                          L.load3(s.vel_v, g, body_b), b)
                    force_on_b = spring_force(p, g, k, a, b, va, vb, rest)
                    if wp.static(eulerdamp):
                        if body_a == m.parent[body_b]:
                            arm = moment_arm(unit_vector(a, b), b, L.load3(s.s_top, g, body_b),
                                             L.load3(s.s_bottom, g, body_b))
                            s.damping_h[g, body_b] = s.damping_h[g, body_b] + implicit_damping(
                                p, g, k, arm)
                    L.store3(s.f_n, g, body_b, L.load3(s.f_n, g, body_b) + L.cross3(b, force_on_b))
                    L.store3(s.f_f, g, body_b, L.load3(s.f_f, g, body_b) + force_on_b)
                    if body_a >= 0:
                        L.store3(s.f_n, g, body_a,
                                 L.load3(s.f_n, g, body_a) - L.cross3(a, force_on_b))
                        L.store3(s.f_f, g, body_a, L.load3(s.f_f, g, body_a) - force_on_b)
                else:
                    j = m.spring_dof[k]
                    s.tau[g, j] = s.tau[g, j] - L.mul(K, q[g, j] - rest[g, k]) - L.mul(B, qd[g, j])
                    if wp.static(eulerdamp):
                        s.damping_h[g, j] = s.damping_h[g, j] + implicit_damping(
                            p, g, k, lane(real(1.0)))

        @wp.func
        def hand_to_parent(m: ModelArrays, g: int, b: int, inertia: lane_inertia, force_n: lane3,
                           force_f: lane3, s: LaneScratch):
            """Pass 2 at body b from the complete I^A_b, p^A_b: stores U_b = I^A_b S_b,
            1/D_b = 1 / (S_b . U_b + a_b (+ h D_b)) with the armature a_b (and, eulerdamp, the
            implicit damping h D_b: both diagonal terms of the mass matrix, which the ABA adds
            to D_b) and u_b = tau_b - S_b . p^A_b, and returns b's share of its parent's sums,
            I^a = I^A - U U^T / D and p^a = p^A + I^a c + U u / D (meaningless for a root, whose
            caller ignores it)."""
            S_top = L.load3(s.s_top, g, b)
            S_bottom = L.load3(s.s_bottom, g, b)
            U_top, U_bottom = L.inertia_apply(inertia, S_top, S_bottom)
            D = L.dot3(S_top, U_top) + L.dot3(S_bottom, U_bottom) + lane(m.joint_armature[b])
            if wp.static(eulerdamp):
                D = D + s.damping_h[g, b]
            d_inv = wp.cw_div(lane(real(1.0)), D)
            u = s.tau[g, b] - L.dot3(S_top, force_n) - L.dot3(S_bottom, force_f)
            L.store3(s.u_top, g, b, U_top)
            L.store3(s.u_bottom, g, b, U_bottom)
            s.d_inv[g, b] = d_inv
            s.u[g, b] = u
            inertia_a = L.inertia_minus_outer(inertia, U_top, U_bottom, d_inv)
            pass_n, pass_f = L.inertia_apply(inertia_a, L.load3(s.bias_w, g, b),
                                             L.load3(s.bias_v, g, b))
            u_d = L.mul(u, d_inv)
            pass_n = force_n + pass_n + L.scale3(U_top, u_d)
            pass_f = force_f + pass_f + L.scale3(U_bottom, u_d)
            return inertia_a, pass_n, pass_f

        @wp.func
        def articulated_body(m: ModelArrays, g: int, s: LaneScratch):
            """dynamics.articulated_body over lanes (passes 2 and 3 of the ABA); writes s.qdd."""
            for r in range(m.n_dof):
                b = m.n_dof - 1 - r
                inertia, force_n, force_f = own_articulated(m, g, b, s)
                if m.has_children[b] != 0:
                    inertia = inertia + L.load_inertia(s.art_inertia, g, b)
                    force_n = force_n + L.load3(s.art_n, g, b)
                    force_f = force_f + L.load3(s.art_f, g, b)
                inertia_a, pass_n, pass_f = hand_to_parent(m, g, b, inertia, force_n, force_f, s)
                if m.parent[b] >= 0:
                    add_to_parent(m, g, b, inertia_a, pass_n, pass_f, s)
            for b in range(m.n_dof):
                parent = m.parent[b]
                a_w = lane3()
                a_v = L.broadcast3(-m.gravity)  # gravity as a base acceleration
                if parent >= 0:
                    a_w = L.load3(s.acc_w, g, parent)
                    a_v = L.load3(s.acc_v, g, parent)
                a_w, a_v = body_acceleration(g, b, a_w, a_v, s)
                L.store3(s.acc_w, g, b, a_w)
                L.store3(s.acc_v, g, b, a_v)

        @wp.func
        def articulated_body_chained(m: ModelArrays, p: LaneParams, g: int, s: LaneScratch):
            """articulated_body at one lane per thread (CUDA): where body b + 1 is b's only child
            (p.chain_child[b], a link of a chain), pass 2 hands b + 1's share of I^A_b and p^A_b to
            b, and pass 3 b's acceleration to b + 1, in registers instead of through s. Pass 2 runs
            one chain at a time (bodies first..last, each the only child of the one before): the
            tip takes its children's sums from s, the base adds its share to its parent's in s,
            and inside the chain the hand-over needs no branch per body (in one loop over the
            bodies, the branch on the 27 carried numbers kept about 80 more registers live;
            simd_link.py does the same). The same arithmetic in the same order
            (tests/test_simd.py holds one lane to eight)."""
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
                    b = last - i
                    inertia, force_n, force_f = own_articulated(m, g, b, s)
                    carry_inertia, carry_n, carry_f = hand_to_parent(
                        m, g, b, inertia + carry_inertia, force_n + carry_n, force_f + carry_f, s)
                if m.parent[first] >= 0:
                    add_to_parent(m, g, first, carry_inertia, carry_n, carry_f, s)
                last = first - 1
            prev_a_w = lane3()
            prev_a_v = lane3()
            for b in range(m.n_dof):
                parent = m.parent[b]
                a_w = lane3()
                a_v = L.broadcast3(-m.gravity)  # gravity as a base acceleration
                if parent >= 0:
                    if p.chain_child[parent] != 0:
                        a_w = prev_a_w
                        a_v = prev_a_v
                    else:
                        a_w = L.load3(s.acc_w, g, parent)
                        a_v = L.load3(s.acc_v, g, parent)
                a_w, a_v = body_acceleration(g, b, a_w, a_v, s)
                if p.chain_child[b] == 0:  # else only b + 1 reads it, from prev_a
                    L.store3(s.acc_w, g, b, a_w)
                    L.store3(s.acc_v, g, b, a_v)
                prev_a_w = a_w
                prev_a_v = a_v

        @wp.func
        def forward_dynamics(m: ModelArrays, p: LaneParams, g: int, q: wp.array2d(dtype=lane),
                             qd: wp.array2d(dtype=lane), rest: wp.array2d(dtype=lane),
                             c: LaneContact, update_contacts: int, s: LaneScratch):
            """dynamics.forward_dynamics over lanes; ``update_contacts`` moves the anchors."""
            if wp.static(W == 1):
                # one lane per thread (CUDA): the fused pass, about 20 % fewer bytes per step
                tree_pass(m, p, g, q, qd, rest, s)
            else:
                # 8 lanes (CPU): separate passes; fused, the live lane values spill the vector
                # registers and the step is about 20 % slower (docs/performance.md)
                forward_kinematics(m, p, g, q, s)
                body_velocities(m, g, qd, s)
            apply_springs(m, p, g, q, qd, rest, s)
            contacts.apply_contacts(m, g, c, update_contacts, s)
            if wp.static(W == 1):
                articulated_body_chained(m, p, g, s)
            else:
                articulated_body(m, g, s)

        link = make_simd_link(L, ModelArrays, LaneParams, LaneScratch, LaneContact,
                              spring_force, add_to_parent, apply_springs, eulerdamp=eulerdamp,
                              unit_vector=unit_vector, moment_arm=moment_arm,
                              implicit_damping=implicit_damping)
        return SimpleNamespace(forward_dynamics=forward_dynamics, link=link,
                               body_velocities=body_velocities)

    dynamics = lru_cache(maxsize=None)(make_dynamics)  # one set of functions per flag
    explicit = dynamics(False)
    return SimpleNamespace(LaneScratch=LaneScratch, LaneParams=LaneParams, LaneState=LaneState,
                           LaneRecorder=LaneRecorder, LaneContact=LaneContact,
                           forward_dynamics=explicit.forward_dynamics,
                           forward_kinematics=forward_kinematics, link=explicit.link,
                           dynamics=dynamics,
                           body_velocities=explicit.body_velocities, world_point=world_point,
                           body_momentum=body_momentum, gait=gait, objects=lane_objects,
                           integrator=integrator, module=module)
