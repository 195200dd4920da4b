"""One block per instance: the step kernel with one lane per body and the scratch in shared memory.

The thread-per-instance kernel (step.py) keeps every body's scratch (frames, velocities,
articulated inertias, ...) in global memory, ~39 kB of traffic per humanoid step, which bounds it
by DRAM bandwidth on a GPU. Here a block of ``block_dim >= n_bodies`` lanes advances one instance;
lane ``b`` owns body ``b`` (and spring ``b``) and keeps that body's q, qd, rest length and
kinematic/ABA quantities in registers for the whole launch. Only what one lane hands to another
goes through shared-memory tiles, one slot per body:

* ``frames[b] = (R_b, x_b, v_b)`` for the children of ``b`` (kinematics, velocities, springs),
* ``messages[b] = (I^A_b - U_b U_b^T / D_b,  p^A_b + I^a_b c_b + U_b u_b / D_b + f_reaction)``
  for the parent of ``b`` (the ABA's leaves-to-root pass),
* ``accs[b] = a_b`` for the children of ``b`` (root-to-leaves pass).

The tree passes run level by level (tree depth, precomputed on the host): the lanes whose body
is at the current depth work, every lane then meets at the barrier inside
``wp.tile_scatter_masked``, so a body reads its parent's (or children's) slot only after it was
written. What needs neither parent nor children (the joint's local rotation, the spring, each
body's own inertia and bias force) runs on all lanes at once outside the level loops, which
shortens the chain of dependent work. Per step: 3 passes x n_levels barriers, one for the
all-lane phase, one block reduction (divergence) and, while another EP follows, one more (the
switch distance).

Springs: the block kernel needs spring ``b`` to join a point of body ``parent(b)`` (or the
world) to a point of body ``b`` (true of the humanoid). Its tension ``F`` (paper Eq. 6) acts on
body ``b`` as the spatial force ``f_b = (x_b x f, f)``, ``f = -F u``, and on the parent as
``-(a x f, f)``; the parent's share is folded into the message of ``b``: since
``p^A_p = v_p x* I_p v_p - f_ext,p + ...``, the child adds ``+(a x f, f)`` to what it passes up.
That is the ABA of dynamics.py (the same equations); f_ext is summed in another order and a few
products associate differently (R_p (J Rot) for (R_p J) Rot), so the two kernels agree to float
round-off, not bit for bit.

Per instance the lanes keep identical copies of the EP schedule (EP index, ramp step, step):
every lane computes the same update from the same block-reduced values, so control flow stays
uniform across the block, as the barriers require.

Only what ``warp-ep bench --model humanoid`` exercises: a fixed-base tree, muscle springs, no
contact, no free object, no gait rule or push, semi-implicit Euler, no recording but the final
state (warp_ep/gpu_block.py refuses anything else).
"""


from types import SimpleNamespace

import warp as wp

from .step import DIVERGED, FALLEN


def make_block_step(T: SimpleNamespace, sp: SimpleNamespace, st: SimpleNamespace,
                    n_bodies: int, block_dim: int, min_blocks: int = 0):
    """The block kernel for trees of exactly ``n_bodies`` bodies (tile shapes are compile-time
    constants) launched with ``block_dim`` lanes per instance. ``min_blocks > 0`` asks CUDA for
    that many resident blocks per SM (``__launch_bounds__``), capping registers per thread at
    65536 / (block_dim * min_blocks); 0 leaves the register count to the compiler."""
    if block_dim < n_bodies:
        raise ValueError(f"block_dim {block_dim} < n_bodies {n_bodies}: one lane per body")
    scalar, vec3, vec6, mat33, mat66 = T.scalar, T.vec3, T.vec6, T.mat33, T.mat66
    ModelArrays = st.ModelArrays
    N_BODIES = wp.constant(n_bodies)

    @wp.struct
    class Tree:
        """Host-precomputed level schedule of the joint tree."""
        depth: wp.array(dtype=wp.int32)  # [body] 0 for a root
        n_levels: int  # max depth + 1
        child_start: wp.array(dtype=wp.int32)  # [body + 1] CSR offsets into child_list
        child_list: wp.array(dtype=wp.int32)  # children of each body, highest-numbered first

    @wp.struct
    class BlockParams:
        stiffness: wp.array2d(dtype=scalar)  # [instance, spring]
        damping: wp.array2d(dtype=scalar)
        ep_rest: wp.array3d(dtype=scalar)  # [instance, ep, spring]
        ep_q: wp.array3d(dtype=scalar)  # [instance, ep, dof]
        ramp_steps: wp.array2d(dtype=wp.int32)  # [instance, ep] T of Eq. 8
        n_eps: wp.array(dtype=wp.int32)
        switch_tol: wp.array(dtype=scalar)
        dt: scalar
        max_speed: scalar

    @wp.struct
    class BlockState:
        q: wp.array2d(dtype=scalar)
        qd: wp.array2d(dtype=scalar)
        rest: wp.array2d(dtype=scalar)
        ramp_from: wp.array2d(dtype=scalar)
        ep_index: wp.array(dtype=wp.int32)
        ramp_step: wp.array(dtype=wp.int32)
        ep_start_step: wp.array2d(dtype=wp.int32)
        step: wp.array(dtype=wp.int32)
        status: wp.array(dtype=wp.int32)

    @wp.struct
    class Frame:
        """What a body's children read: world rotation, origin and spatial velocity."""
        rot: mat33
        pos: vec3
        vel: vec6

    @wp.struct
    class Message:
        """What a body passes to its parent in the leaves-to-root pass."""
        inertia: mat66
        force: vec6

    @wp.func
    def joint_local(m: ModelArrays, b: int, q: scalar):
        """The parts of body b's forward kinematics (kinematics.py) that need no parent:
        its rotation in the parent frame, ``joint_rot_b Rot(joint_axis_b, q_b)`` (revolute) or
        ``joint_rot_b`` (prismatic), and the joint axis in the parent frame."""
        local_rot = m.joint_rot[b]
        if m.joint_type[b] == 0:
            local_rot = local_rot * sp.axis_angle(m.joint_axis[b], q)
        return local_rot, m.joint_rot[b] * m.joint_axis[b]

    @wp.func
    def body_frame(m: ModelArrays, b: int, parent_rot: mat33, parent_pos: vec3, q: scalar,
                   local_rot: mat33, local_axis: vec3):
        """R_b = R_p R_local, x_b = x_p + R_p joint_pos_b (+ a q_b if prismatic), and
        S_b = (a, x_b x a) (revolute) or (0, a) with the world axis a = R_p local_axis."""
        rot = parent_rot * local_rot
        pos = parent_pos + parent_rot * m.joint_pos[b]
        axis = parent_rot * local_axis
        motion = sp.join(vec3(), axis)
        if m.joint_type[b] == 0:
            motion = sp.join(axis, wp.cross(pos, axis))
        else:
            pos = pos + axis * q
        return rot, pos, motion

    @wp.func
    def world_inertia(m: ModelArrays, b: int, rot: mat33, pos: vec3):
        """Spatial inertia of body b at the world origin (dynamics.body_inertia_world)."""
        inertia_world = rot * m.body_inertia[b] * wp.transpose(rot)
        return sp.rigid_inertia(m.body_mass[b], pos + rot * m.body_com[b], inertia_world)

    @wp.func
    def block_any(flag: bool):
        """True on every lane if it is true on any lane (a block reduction with barriers)."""
        value = scalar(0.0)
        if flag:
            value = scalar(1.0)
        return wp.tile_max(wp.tile(value))[0] > scalar(0.0)

    @wp.func
    def block_sum(value: scalar):
        return wp.tile_sum(wp.tile(value))[0]

    bounds = (block_dim, min_blocks) if min_blocks > 0 else None

    @wp.kernel(enable_backward=False, launch_bounds=bounds,
               module=f"warp_ep_block_{T.precision}_{n_bodies}_{min_blocks}")
    def simulate_block(m: ModelArrays, tree: Tree, p: BlockParams, x: BlockState,
                       num_steps: int):
        i, lane = wp.tid()
        active = lane < N_BODIES
        b = wp.min(lane, N_BODIES - 1)  # a valid index for idle lanes' (unused) loads
        frames = wp.tile_zeros(shape=N_BODIES, dtype=Frame, storage="shared")
        messages = wp.tile_zeros(shape=N_BODIES, dtype=Message, storage="shared")
        accs = wp.tile_zeros(shape=N_BODIES, dtype=vec6, storage="shared")

        # this lane's body and spring b, in registers for the whole launch
        q = x.q[i, b]
        qd = x.qd[i, b]
        rest = x.rest[i, b]
        ramp_from = x.ramp_from[i, b]
        stiffness = p.stiffness[i, b]
        damping = p.damping[i, b]
        depth = tree.depth[b]
        parent = m.parent[b]
        point_a = m.spring_point_a[b]
        point_b = m.spring_point_b[b]
        # the instance's schedule: the same copy on every lane
        e = x.ep_index[i]
        ramp_step = x.ramp_step[i]
        step = x.step[i]
        status = x.status[i]
        n_eps = p.n_eps[i]
        tol = p.switch_tol[i]
        target_rest = p.ep_rest[i, e, b]
        target_q = p.ep_q[i, e, b]
        ramp_len = p.ramp_steps[i, e]
        base_acc = sp.join(vec3(), -m.gravity)

        running = status != DIVERGED and status != FALLEN
        for _k in range(num_steps):
            if not running:
                break
            # Eq. 8 ramp towards the current EP
            frac = wp.min(scalar(ramp_step + 1) / scalar(ramp_len), scalar(1.0))
            rest = ramp_from + (target_rest - ramp_from) * frac

            # pass 1, root to leaves: R_b, x_b, S_b, v_b = v_p + S_b qd_b, c_b = v_b x S_b qd_b;
            # what needs no parent is done first, on all lanes at once, to shorten the levels
            local_rot, local_axis = joint_local(m, b, q)
            rot = wp.identity(n=3, dtype=scalar)
            pos = vec3()
            motion = vec6()
            vel = vec6()
            bias_acc = vec6()
            for level in range(tree.n_levels):
                mine = active and depth == level
                frame_out = Frame()
                if mine:
                    parent_rot = wp.identity(n=3, dtype=scalar)
                    parent_pos = vec3()
                    parent_vel = vec6()
                    if parent >= 0:
                        pf = frames[parent]
                        parent_rot = pf.rot
                        parent_pos = pf.pos
                        parent_vel = pf.vel
                    rot, pos, motion = body_frame(m, b, parent_rot, parent_pos, q, local_rot,
                                                   local_axis)
                    joint_vel = motion * qd
                    vel = parent_vel + joint_vel
                    bias_acc = sp.cross_motion(vel, joint_vel)
                    frame_out.rot = rot
                    frame_out.pos = pos
                    frame_out.vel = vel
                wp.tile_scatter_masked(frames, b, frame_out, mine)

            # spring b (Eq. 6) from a point of the parent (or the world) to a point of body b
            at_a = point_a
            vel_a = vec3()
            if parent >= 0:
                pf = frames[parent]
                at_a = pf.pos + pf.rot * point_a
                vel_a = sp.point_velocity(pf.vel, at_a)
            at_b = pos + rot * point_b
            delta = at_b - at_a
            length = wp.length(delta)
            unit = delta / length
            length_rate = wp.dot(unit, sp.point_velocity(vel, at_b) - vel_a)
            tension = stiffness * (length - rest) + damping * length_rate
            force_on_b = -tension * unit
            f_ext = sp.force_at(at_b, force_on_b)
            reaction = sp.force_at(at_a, force_on_b)  # -(force on the parent), see docstring

            # pass 1b, all lanes at once: the body's own I_b and p_b = v_b x* I_b v_b - f_ext,b,
            # parked in its own message slot until its level of pass 2 replaces them
            own = Message()
            if active:
                own.inertia = world_inertia(m, b, rot, pos)
                own.force = sp.cross_force(vel, own.inertia * vel) - f_ext
            wp.tile_scatter_masked(messages, b, own, active)

            # pass 2, leaves to root: I^A, p^A, U = I^A S, D, u = -S . p^A (no joint torques)
            u_vec = vec6()
            d_inv = scalar(0.0)
            u_scalar = scalar(0.0)
            for r in range(tree.n_levels):
                mine = active and depth == tree.n_levels - 1 - r
                message_out = Message()
                if mine:
                    mine_own = messages[b]
                    inertia = mine_own.inertia
                    force = mine_own.force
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
                    u_vec = inertia * motion
                    d_inv = scalar(1.0) / wp.dot(motion, u_vec)
                    u_scalar = -wp.dot(motion, force)
                    inertia_a = inertia - wp.outer(u_vec * d_inv, u_vec)
                    message_out.inertia = inertia_a
                    message_out.force = force + inertia_a * bias_acc + u_vec * (u_scalar * d_inv) \
                        + reaction
                wp.tile_scatter_masked(messages, b, message_out, mine and parent >= 0)

            # pass 3, root to leaves: a' = a_p + c, qdd = (u - U . a') / D, a = a' + S qdd
            qdd = scalar(0.0)
            for level in range(tree.n_levels):
                mine = active and depth == level
                acc = vec6()
                if mine:
                    a_parent = base_acc
                    if parent >= 0:
                        a_parent = accs[parent]
                    a = a_parent + bias_acc
                    qdd = (u_scalar - wp.dot(u_vec, a)) * d_inv
                    acc = a + motion * qdd
                wp.tile_scatter_masked(accs, b, acc, mine)

            # semi-implicit Euler, then the checks of step.py on the whole instance
            qd = qd + p.dt * qdd
            q = q + p.dt * qd
            step = step + 1
            ramp_step = ramp_step + 1
            bad = False
            if active:
                if not (wp.isfinite(q) and wp.isfinite(qd)):
                    bad = True
                elif wp.abs(qd) > p.max_speed:
                    bad = True
            if block_any(bad):
                status = DIVERGED
                running = False
            else:
                nxt = e + 1
                if nxt < n_eps:  # no cyclic schedules here: after the last EP, none
                    d = scalar(0.0)
                    if active:
                        d = q - target_q
                    if block_sum(d * d) < tol * tol:
                        ramp_from = rest
                        e = nxt
                        ramp_step = 0
                        target_rest = p.ep_rest[i, e, b]
                        target_q = p.ep_q[i, e, b]
                        ramp_len = p.ramp_steps[i, e]
                        if lane == 0:
                            x.ep_start_step[i, e] = step

        if active:
            x.q[i, b] = q
            x.qd[i, b] = qd
            x.rest[i, b] = rest
            x.ramp_from[i, b] = ramp_from
        if lane == 0:
            x.ep_index[i] = e
            x.ramp_step[i] = ramp_step
            x.step[i] = step
            x.status[i] = status

    return SimpleNamespace(Tree=Tree, BlockParams=BlockParams, BlockState=BlockState,
                           simulate_block=simulate_block, block_dim=block_dim,
                           n_bodies=n_bodies, min_blocks=min_blocks, joint_local=joint_local,
                           body_frame=body_frame, world_inertia=world_inertia,
                           block_any=block_any, block_sum=block_sum)
