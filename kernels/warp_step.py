"""One warp per instance: block_step.py's kernel with every per-body quantity in shared memory.

The block kernel of block_step.py gives each body a lane and keeps its state in registers; for
the 33-body humanoid that is a 64-lane block whose second warp holds one body, and ~254
registers per lane, so only ~4 instances fit on an SM and the level-by-level passes, a chain of
dependent steps, leave the SM mostly waiting. Here one warp (32 lanes) advances one instance:
lane ``l`` handles bodies ``l, l + 32, ...`` (``SLOTS`` of them, a compile-time constant), and
everything that lives longer than one phase of the step sits in shared-memory tiles, one slot per
body, so registers hold only a phase's temporaries:

* ``bodies[b]``: q_b, qd_b, the ramp's start and target rest length of spring b, EP posture, K, B
* ``locals_[b]``: R_local = joint_rot Rot(axis, q_b) and the joint axis in the parent frame
* ``frames[b]``: R_b, x_b, v_b, S_b, c_b (pass 1)
* ``messages[b]``: first the body's own I_b, p_b and the spring's reaction on the parent, then
  (pass 2) what it passes to its parent, with U_b, 1/D_b and u_b for pass 3
* ``accs[b]``: a_b and qdd_b (pass 3)

The equations, their order and the schedule rules are block_step.py's; the barriers are the same
(one per tile write, inside ``wp.tile_scatter_masked``), times ``SLOTS``. A barrier of a
one-warp block is cheap. Measured on an H200 (docs/performance.md): the compiler still uses
~255 registers per lane, so a block takes half the registers of the 64-lane one and twice as
many instances fit on an SM, but every phase now reads its inputs from shared memory; the
net gain is ~5-10 %.
"""


from types import SimpleNamespace

import warp as wp

from .step import DIVERGED, FALLEN

LANES = 32


def make_warp_step(T: SimpleNamespace, sp: SimpleNamespace, st: SimpleNamespace,
                   B: SimpleNamespace, n_bodies: int, min_blocks: int = 0):
    """The warp kernel for trees of exactly ``n_bodies`` bodies; ``B`` is
    :func:`make_block_step`'s namespace (structs and helpers shared with the block kernel);
    ``min_blocks`` as there (``__launch_bounds__(32, min_blocks)``, 0: none)."""
    scalar, vec3, vec6, mat33, mat66 = T.scalar, T.vec3, T.vec6, T.mat33, T.mat66
    ModelArrays = st.ModelArrays
    Tree, BlockParams, BlockState = B.Tree, B.BlockParams, B.BlockState
    N_BODIES = wp.constant(n_bodies)
    SLOTS = wp.constant((n_bodies + LANES - 1) // LANES)
    W = wp.constant(LANES)

    @wp.struct
    class Body:
        q: scalar
        qd: scalar
        ramp_from: scalar  # rest length of spring b when the current EP was set
        target_rest: scalar  # its rest length at the current EP
        target_q: scalar  # the current EP's q_b (switching)
        stiffness: scalar
        damping: scalar

    @wp.struct
    class Local:
        rot: mat33
        axis: vec3

    @wp.struct
    class Frame:
        rot: mat33
        pos: vec3
        vel: vec6
        motion: vec6
        bias_acc: vec6

    @wp.struct
    class Message:
        inertia: mat66
        force: vec6
        u_vec: vec6  # before pass 2: the spring's reaction (a x f, f) on the parent
        d_inv: scalar
        u_scalar: scalar

    @wp.struct
    class Acc:
        acc: vec6
        qdd: scalar

    @wp.func
    def body_of(lane: int, slot: int):
        """Body handled by ``lane`` in ``slot``, clamped to a valid index, and whether it exists."""
        b = lane + slot * W
        return wp.min(b, N_BODIES - 1), b < N_BODIES

    @wp.func
    def load_body(p: BlockParams, x: BlockState, i: int, e: int, b: int):
        out = Body()
        out.q = x.q[i, b]
        out.qd = x.qd[i, b]
        out.ramp_from = x.ramp_from[i, b]
        out.target_rest = p.ep_rest[i, e, b]
        out.target_q = p.ep_q[i, e, b]
        out.stiffness = p.stiffness[i, b]
        out.damping = p.damping[i, b]
        return out

    @wp.func
    def with_state(me: Body, q: scalar, qd: scalar, ramp_from: scalar, target_rest: scalar,
                   target_q: scalar):
        out = Body()
        out.q = q
        out.qd = qd
        out.ramp_from = ramp_from
        out.target_rest = target_rest
        out.target_q = target_q
        out.stiffness = me.stiffness
        out.damping = me.damping
        return out

    bounds = (LANES, min_blocks) if min_blocks > 0 else None

    @wp.kernel(enable_backward=False, launch_bounds=bounds,
               module=f"warp_ep_warp_{T.precision}_{n_bodies}_{min_blocks}")
    def simulate_warp(m: ModelArrays, tree: Tree, p: BlockParams, x: BlockState,
                      num_steps: int):
        i, lane = wp.tid()
        bodies = wp.tile_zeros(shape=N_BODIES, dtype=Body, storage="shared")
        locals_ = wp.tile_zeros(shape=N_BODIES, dtype=Local, storage="shared")
        frames = wp.tile_zeros(shape=N_BODIES, dtype=Frame, storage="shared")
        messages = wp.tile_zeros(shape=N_BODIES, dtype=Message, storage="shared")
        accs = wp.tile_zeros(shape=N_BODIES, dtype=Acc, storage="shared")

        e = x.ep_index[i]
        ramp_step = x.ramp_step[i]
        step = x.step[i]
        status = x.status[i]
        n_eps = p.n_eps[i]
        tol = p.switch_tol[i]
        ramp_len = p.ramp_steps[i, e]
        base_acc = sp.join(vec3(), -m.gravity)
        for slot in range(SLOTS):
            b, have = body_of(lane, slot)
            start = Body()
            if have:
                start = load_body(p, x, i, e, b)
            wp.tile_scatter_masked(bodies, b, start, have)

        frac = scalar(0.0)
        ran = bool(False)
        running = status != DIVERGED and status != FALLEN
        for _k in range(num_steps):
            if not running:
                break
            ran = True
            frac = wp.min(scalar(ramp_step + 1) / scalar(ramp_len), scalar(1.0))  # Eq. 8

            # kinematics that need no parent, every body at once
            for slot in range(SLOTS):
                b, have = body_of(lane, slot)
                loc = Local()
                if have:
                    local_rot, local_axis = B.joint_local(m, b, bodies[b].q)
                    loc.rot = local_rot
                    loc.axis = local_axis
                wp.tile_scatter_masked(locals_, b, loc, have)

            # pass 1, root to leaves: R_b, x_b, S_b, v_b, c_b
            for level in range(tree.n_levels):
                for slot in range(SLOTS):
                    b, have = body_of(lane, slot)
                    mine = have and tree.depth[b] == level
                    frame_out = Frame()
                    if mine:
                        parent_rot = wp.identity(n=3, dtype=scalar)
                        parent_pos = vec3()
                        parent_vel = vec6()
                        parent = m.parent[b]
                        if parent >= 0:
                            pf = frames[parent]
                            parent_rot = pf.rot
                            parent_pos = pf.pos
                            parent_vel = pf.vel
                        loc = locals_[b]
                        me = bodies[b]
                        rot, pos, motion = B.body_frame(m, b, parent_rot, parent_pos, me.q,
                                                        loc.rot, loc.axis)
                        joint_vel = motion * me.qd
                        vel = parent_vel + joint_vel
                        frame_out.rot = rot
                        frame_out.pos = pos
                        frame_out.vel = vel
                        frame_out.motion = motion
                        frame_out.bias_acc = sp.cross_motion(vel, joint_vel)
                    wp.tile_scatter_masked(frames, b, frame_out, mine)

            # spring b (Eq. 6), the body's own I_b and p_b = v x* I v - f_ext, every body at once
            for slot in range(SLOTS):
                b, have = body_of(lane, slot)
                own = Message()
                if have:
                    me = bodies[b]
                    f = frames[b]
                    parent = m.parent[b]
                    at_a = m.spring_point_a[b]
                    vel_a = vec3()
                    if parent >= 0:
                        pf = frames[parent]
                        at_a = pf.pos + pf.rot * m.spring_point_a[b]
                        vel_a = sp.point_velocity(pf.vel, at_a)
                    at_b = f.pos + f.rot * m.spring_point_b[b]
                    delta = at_b - at_a
                    length = wp.length(delta)
                    unit = delta / length
                    length_rate = wp.dot(unit, sp.point_velocity(f.vel, at_b) - vel_a)
                    rest = me.ramp_from + (me.target_rest - me.ramp_from) * frac
                    tension = me.stiffness * (length - rest) + me.damping * length_rate
                    force_on_b = -tension * unit
                    inertia = B.world_inertia(m, b, f.rot, f.pos)
                    own.inertia = inertia
                    own.force = sp.cross_force(f.vel, inertia * f.vel) \
                        - sp.force_at(at_b, force_on_b)
                    own.u_vec = sp.force_at(at_a, force_on_b)
                wp.tile_scatter_masked(messages, b, own, have)

            # pass 2, leaves to root
            for r in range(tree.n_levels):
                for slot in range(SLOTS):
                    b, have = body_of(lane, slot)
                    mine = have and tree.depth[b] == tree.n_levels - 1 - r
                    message_out = Message()
                    if mine:
                        own = messages[b]
                        inertia = own.inertia
                        force = own.force
                        first = tree.child_start[b]
                        last = tree.child_start[b + 1]
                        if last > first:
                            child = messages[tree.child_list[first]]
                            child_inertia = child.inertia
                            child_force = child.force
                            for c in range(first + 1, last):
                                more = messages[tree.child_list[c]]
                                child_inertia = child_inertia + more.inertia
                                child_force = child_force + more.force
                            inertia = inertia + child_inertia
                            force = force + child_force
                        f = frames[b]
                        u_vec = inertia * f.motion
                        d_inv = scalar(1.0) / wp.dot(f.motion, u_vec)
                        u_scalar = -wp.dot(f.motion, force)
                        message_out.u_vec = u_vec
                        message_out.d_inv = d_inv
                        message_out.u_scalar = u_scalar
                        if m.parent[b] >= 0:
                            inertia_a = inertia - wp.outer(u_vec * d_inv, u_vec)
                            message_out.inertia = inertia_a
                            message_out.force = force + inertia_a * f.bias_acc \
                                + u_vec * (u_scalar * d_inv) + own.u_vec
                    wp.tile_scatter_masked(messages, b, message_out, mine)

            # pass 3, root to leaves
            for level in range(tree.n_levels):
                for slot in range(SLOTS):
                    b, have = body_of(lane, slot)
                    mine = have and tree.depth[b] == level
                    acc_out = Acc()
                    if mine:
                        a = base_acc
                        parent = m.parent[b]
                        if parent >= 0:
                            a = accs[parent].acc
                        f = frames[b]
                        msg = messages[b]
                        a = a + f.bias_acc
                        qdd = (msg.u_scalar - wp.dot(msg.u_vec, a)) * msg.d_inv
                        acc_out.acc = a + f.motion * qdd
                        acc_out.qdd = qdd
                    wp.tile_scatter_masked(accs, b, acc_out, mine)

            # semi-implicit Euler and the checks of step.py
            bad = bool(False)
            for slot in range(SLOTS):
                b, have = body_of(lane, slot)
                nb = Body()
                if have:
                    me = bodies[b]
                    qd = me.qd + p.dt * accs[b].qdd
                    q = me.q + p.dt * qd
                    if not (wp.isfinite(q) and wp.isfinite(qd)):
                        bad = True
                    elif wp.abs(qd) > p.max_speed:
                        bad = True
                    nb = with_state(me, q, qd, me.ramp_from, me.target_rest, me.target_q)
                wp.tile_scatter_masked(bodies, b, nb, have)
            step = step + 1
            ramp_step = ramp_step + 1
            if B.block_any(bad):
                status = DIVERGED
                running = False
            else:
                nxt = e + 1
                if nxt < n_eps:
                    dist2 = scalar(0.0)
                    for slot in range(SLOTS):
                        b, have = body_of(lane, slot)
                        if have:
                            d = bodies[b].q - bodies[b].target_q
                            dist2 = dist2 + d * d
                    if B.block_sum(dist2) < tol * tol:
                        for slot in range(SLOTS):
                            b, have = body_of(lane, slot)
                            nb = Body()
                            if have:
                                me = bodies[b]
                                rest = me.ramp_from + (me.target_rest - me.ramp_from) * frac
                                nb = with_state(me, me.q, me.qd, rest, p.ep_rest[i, nxt, b],
                                                p.ep_q[i, nxt, b])
                            wp.tile_scatter_masked(bodies, b, nb, have)
                        e = nxt
                        ramp_step = 0
                        ramp_len = p.ramp_steps[i, e]
                        frac = scalar(0.0)  # the rest length in force is now ramp_from
                        if lane == 0:
                            x.ep_start_step[i, e] = step

        for slot in range(SLOTS):
            b, have = body_of(lane, slot)
            if have:
                me = bodies[b]
                x.q[i, b] = me.q
                x.qd[i, b] = me.qd
                x.ramp_from[i, b] = me.ramp_from
                if ran:
                    x.rest[i, b] = me.ramp_from + (me.target_rest - me.ramp_from) * frac
        if lane == 0:
            x.ep_index[i] = e
            x.ramp_step[i] = ramp_step
            x.step[i] = step
            x.status[i] = status

    return SimpleNamespace(simulate_warp=simulate_warp, block_dim=LANES, n_bodies=n_bodies,
                           min_blocks=min_blocks)
