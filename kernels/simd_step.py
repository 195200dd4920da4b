"""The engine's time step: one thread advances a group of W instances many steps per launch.

Per step and lane: set the springs' rest lengths from the EP schedule (the Eq. 8 ramp), the
walking balance rule (simd_gait.py) and the push-off in force; qdd by the ABA (simd.py, or
simd_link.py at one lane); integrate, by semi-implicit Euler ``qd += dt qdd, q += dt qd``, by
classical RK4 (stages 1, 2, 2, 1) or by "eulerdamp" (below); advance the free cylinder if there
is one (free_body.py, with the hand's forces of the step's first evaluation and the table's);
move the floating origin;
test for divergence (non-finite state or |qd| > max_speed) and falls; fire a push-off at its
touchdown; switch to the next EP once ``||q - q_EP|| < tol`` (paper §III-A; or once its hold
time has passed and, for a gait phase ended by contact, its foot is down; after the last EP to
cycle_start); and record a frame every ``every`` steps.

"eulerdamp" is semi-implicit Euler with linearly implicit damping, as MuJoCo's Euler
integrator with its eulerdamp flag: qdd solves ``(M + h D) qdd = f`` with the same forces f as
"euler" (damping included, explicitly) and the diagonal ``D`` of the damping's velocity
Jacobian: ``B r^2`` at joint j for every muscle spring joining body j to its parent
(r = dl/dq_j), ``B`` for a joint spring (simd.py, "implicit damping"). That is one implicit
Euler step of ``M qdd = f - D (qd_new - qd)`` to first order: the damping's decay rate
B r^2 / I (I the joint's effective inertia), which explicit Euler keeps stable only while
h B r^2 / I < 2, no longer bounds h.
Contact damping and springs that do not join a body to its parent stay explicit.

Rest-length ramp (Eq. 8): during the ``r``-th step (r = 0, 1, ...) after EP ``e`` was set,
``l_r = l_from + (l_EP,e - l_from) * min((r + 1) / T_e, 1)``, where ``l_from`` is the rest length
in force when EP ``e`` was set. RK4 holds the rest lengths fixed within a step, as MuJoCo does
when ``tendon_lengthspring`` is updated between steps.

A lane whose state becomes non-finite or faster than ``max_speed`` is flagged DIVERGED and
stops (its state frozen, its later frames NaN); lanes never mix, so it cannot affect any other
instance.

Floating origin (``LaneParams.recentre_dof >= 0``, the planar base's forward slide): the
dynamics work in world-frame spatial quantities, whose terms grow with the distance from the
origin (``v + w x p``) and cancel; in float32 a walker 27 m out diverged. Whenever the slide
passes ``+-recentre_span`` the lane's world origin moves by that span along the slide's axis
(integer metres, exact in float32): the slide coordinate and every stiction anchor move back,
the shift is added to ``LaneState.origin``, and the recorder writes the slide as
``q + origin``. Not with world-fixed objects (the cylinder, boxes).

The bookkeeping that differs between lanes (counters, EP switches, pushes, origin shifts,
status) runs as short loops over the W lanes; the physics is elementwise. A group whose lanes
have all stopped returns.
"""


from types import SimpleNamespace

import warp as wp

from .status import DIVERGED, FALLEN, RUNNING


#: registers per thread allowed to the one-lane time steps on CUDA (0: the compiler's choice):
#: the link-frame kernel (simd_link.py: models without ground contact) and the world-frame one
#: (simd.py: models with ground contact, a fall test or springs across several joints). Fewer
#: registers let more warps share an SM (an H100 SM has 65536: 2 blocks of 256 threads at <= 128
#: each, 1 above) at the price of spills. Measured on an H100 (docs/performance.md, "Session 8"),
#: 131072 x 4000 steps, M/s: humanoid on the link frame, cap 128 (80 B spilled) 167.9; walker on
#: the world frame, no cap (160 registers) 82.6, cap 128 (64 B spilled) 88.6. (Session 7, before
#: pass 2 ran one chain at a time, the walker was best uncapped: 76.7 against 72.7.)
CUDA_MAX_REGISTERS = 128
CUDA_MAX_REGISTERS_WORLD = 128


def cuda_register_cap(world_frame: bool = False) -> int:
    """The register cap of a one-lane time step: :data:`CUDA_MAX_REGISTERS` (link frame) or
    :data:`CUDA_MAX_REGISTERS_WORLD` (world frame), read when the kernel is built, so a
    benchmark that sets them before the first :func:`warp_ep.kernels.get_simd_kernels` call
    times another cap."""
    return CUDA_MAX_REGISTERS_WORLD if world_frame else CUDA_MAX_REGISTERS


INTEGRATORS = ("euler", "rk4", "eulerdamp")


def make_simd_step(L: SimpleNamespace, st: SimpleNamespace, simd: SimpleNamespace,
                   link_frame: bool = False, integrator: str = "euler"):
    """The lane time step's kernels over the world-frame ABA (simd.py; module ``simd.module``,
    at one lane ``simd.module + "_world"``) or, ``link_frame``, over the link-frame ABA
    (simd_link.py; one lane only, module ``simd.module``), integrating by semi-implicit Euler
    or, ``integrator="rk4"``, by classical RK4, or, ``"eulerdamp"``, by semi-implicit Euler
    with linearly implicit damping; ``simd`` built for that integrator (its scratch carries
    the integrator's arrays; modules of their own, so the Euler kernels stay as measured)."""
    W = L.width
    if link_frame and W != 1:
        raise ValueError("the link-frame time step is built at one lane per thread only")
    if integrator not in INTEGRATORS:
        raise ValueError(f"integrator must be one of {INTEGRATORS}, got {integrator!r}")
    rk4 = integrator == "rk4"
    if integrator != simd.integrator:
        raise ValueError(f"the {integrator} time step needs the lane dynamics built for it, "
                         f"not for {simd.integrator}")
    module = simd.module + ("_world" if W == 1 and not link_frame else "")
    # eulerdamp: the passes that also form h D (simd.make_dynamics); the same Euler update
    passes = simd.dynamics(integrator == "eulerdamp")
    dynamics = passes.link.forward_dynamics if link_frame else passes.forward_dynamics
    objects = simd.objects  # the free cylinder and boxes (simd_objects.py), or None
    if link_frame and objects is not None:
        raise ValueError("the cylinder and boxes need the world-frame time step")
    real = L.real
    lane, ilane = L.lane, L.ilane
    ModelArrays = st.ModelArrays
    LaneParams, LaneState = simd.LaneParams, simd.LaneState
    LaneRecorder, LaneScratch = simd.LaneRecorder, simd.LaneScratch
    LaneContact = simd.LaneContact
    gait = simd.gait

    def kernel(f):
        return wp.kernel(f, enable_backward=False, module=module)

    def time_step_kernel(f):
        """The time-stepping kernel; at one lane per thread (CUDA) with the register cap of
        :func:`cuda_register_cap` (ignored on the CPU)."""
        cap = cuda_register_cap(not link_frame) if W == 1 else 0
        if cap == 0:
            return kernel(f)
        return wp.kernel(f, enable_backward=False, module=module, cuda_max_registers=cap)

    @wp.func
    def keep_stopped(new: lane, old: lane, running: ilane):
        """``new`` in the running lanes, ``old`` in the stopped ones."""
        out = new
        for l in range(W):
            if running[l] == 0:
                out[l] = old[l]
        return out

    @wp.func
    def update_rest_lengths(m: ModelArrays, p: LaneParams, x: LaneState, g: int):
        """step.update_rest_lengths: Eq. 8 ramp of every lane towards its current EP, the
        walking balance rule's state-dependent rest lengths (if enabled, simd_gait.py), plus a
        push-off in the lanes where one is in force."""
        ramp_step = x.ramp_step[g]
        steps_done = lane()
        for l in range(W):
            steps_done[l] = real(ramp_step[l] + 1)
        frac = wp.min(wp.cw_div(steps_done, x.ramp_len[g]), lane(real(1.0)))
        for k in range(m.n_springs):
            start = x.ramp_from[g, k]
            x.rest[g, k] = start + L.mul(x.ramp_to[g, k] - start, frac)
        ep_index = x.ep_index[g]
        gait.balance_rest_lengths(m, p.gait, p.stiffness, x.q, x.qd, x.rest, ep_index, g)
        push_left = x.push_left[g]
        for l in range(W):  # the pushed spring differs between lanes
            if push_left[l] > 0:
                k = p.push_spring[g, ep_index[l]][l]
                if k >= 0:
                    rest = x.rest[g, k]
                    rest[l] = rest[l] + p.push_amount[g][l]
                    x.rest[g, k] = rest

    @wp.func
    def update_push(p: LaneParams, x: LaneState, c: LaneContact, g: int, running: ilane):
        """step.update_push per running lane: when the current EP's push contact touches the
        ground, the push spring's rest length is set larger for push_steps steps."""
        push_left = x.push_left[g]
        push_fired = x.push_fired[g]
        ep_index = x.ep_index[g]
        for l in range(W):
            if running[l] != 0:
                if push_left[l] > 0:
                    push_left[l] = push_left[l] - 1
                k = p.push_contact[g, ep_index[l]][l]
                if k >= 0 and push_fired[l] == 0:
                    if c.normal_force[g, k][l] > real(0.0):
                        push_fired[l] = 1
                        push_left[l] = p.push_steps[g][l]
        x.push_left[g] = push_left
        x.push_fired[g] = push_fired

    @wp.func
    def recentre(m: ModelArrays, p: LaneParams, x: LaneState, c: LaneContact, g: int,
                 running: ilane):
        """step.recentre per running lane: once the slide passes +-recentre_span, move that
        lane's origin by the span along the slide (the slide and its anchors move back)."""
        d = p.recentre_dof
        if d >= 0:
            q = x.q[g, d]
            origin = x.origin[g]
            span = p.recentre_span
            for l in range(W):
                shift = real(0.0)
                if running[l] != 0:
                    if q[l] > span:
                        shift = span
                    elif q[l] < -span:
                        shift = -span
                if shift != real(0.0):
                    q[l] = q[l] - shift
                    origin[l] = origin[l] + shift
                    if c.enabled != 0:
                        for k in range(m.n_contacts):
                            anchor = c.anchor[g, k]
                            for comp in range(3):
                                anchor[comp, l] = anchor[comp, l] - shift * p.recentre_axis[comp]
                            c.anchor[g, k] = anchor
            x.q[g, d] = q
            x.origin[g] = origin

    @wp.func
    def with_origin(p: LaneParams, x: LaneState, g: int, j: int):
        """Coordinate j with what the floating origin took off it (step.slide_offset)."""
        q = x.q[g, j]
        if j == p.recentre_dof:
            q = q + x.origin[g]
        return q

    @wp.func
    def set_ep(m: ModelArrays, p: LaneParams, x: LaneState, g: int, l: int, e: int):
        """Lane l takes EP e: its rest lengths, posture and T become the ramp's target."""
        for k in range(m.n_springs):
            to = x.ramp_to[g, k]
            to[l] = p.ep_rest[g, e, k][l]
            x.ramp_to[g, k] = to
        for j in range(m.n_dof):
            target = x.target_q[g, j]
            target[l] = p.ep_q[g, e, j][l]
            x.target_q[g, j] = target
        ramp_len = x.ramp_len[g]
        ramp_len[l] = real(p.ramp_steps[g, e][l])
        x.ramp_len[g] = ramp_len

    @wp.func
    def rk4_stage(m: ModelArrays, p: LaneParams, x: LaneState, c: LaneContact, s: LaneScratch,
                  g: int, weight: real, next_h: real, last: int, first: int):
        """step.rk4_stage over lanes: qdd at the stage state, added to the weighted sums, and
        the next stage's state."""
        dynamics(m, p, g, s.q_stage, s.qd_stage, x.rest, c, first, s)
        for j in range(m.n_dof):
            v = s.qd_stage[g, j]
            a = s.qdd[g, j]
            s.sum_v[g, j] = s.sum_v[g, j] + weight * v
            s.sum_a[g, j] = s.sum_a[g, j] + weight * a
            if last == 0:
                s.q_stage[g, j] = x.q[g, j] + next_h * v
                s.qd_stage[g, j] = x.qd[g, j] + next_h * a

    @wp.func
    def rk4_step(m: ModelArrays, p: LaneParams, x: LaneState, c: LaneContact, s: LaneScratch,
                 g: int, running: ilane, n_running: int):
        """step.rk4_step over lanes: classical fourth-order Runge-Kutta on (q, qd), stage
        weights 1, 2, 2, 1, the next stage at h/2, h/2, h, the rest lengths held within the
        step (as MuJoCo does); the contact anchors move at the first stage only. A loop over
        the stages, so that the dynamics are compiled once. Stopped lanes keep their state."""
        h = p.dt
        for j in range(m.n_dof):
            s.q_stage[g, j] = x.q[g, j]
            s.qd_stage[g, j] = x.qd[g, j]
            s.sum_v[g, j] = lane()
            s.sum_a[g, j] = lane()
        n_stages = int(4)
        for stage in range(n_stages):
            weight = real(2.0)
            if stage == 0 or stage == 3:
                weight = real(1.0)
            next_h = h
            if stage < 2:
                next_h = real(0.5) * h
            last = int(0)
            if stage == 3:
                last = 1
            first = int(0)
            if stage == 0:
                first = 1
            rk4_stage(m, p, x, c, s, g, weight, next_h, last, first)
        sixth = h / real(6.0)
        for j in range(m.n_dof):
            q_old = x.q[g, j]
            qd_old = x.qd[g, j]
            q = q_old + sixth * s.sum_v[g, j]
            qd = qd_old + sixth * s.sum_a[g, j]
            if n_running < W:
                qd = keep_stopped(qd, qd_old, running)
                q = keep_stopped(q, q_old, running)
            x.qd[g, j] = qd
            x.q[g, j] = q

    @wp.func
    def diverged_lanes(m: ModelArrays, p: LaneParams, x: LaneState, g: int):
        """1 in the lanes whose state is non-finite or faster than max_speed."""
        poison = lane()  # 0 * x is NaN exactly where x is NaN or infinite
        fastest = lane()
        for j in range(m.n_dof):
            qd = x.qd[g, j]
            poison = poison + real(0.0) * x.q[g, j] + real(0.0) * qd
            fastest = wp.max(fastest, wp.abs(qd))
        bad = ilane()
        for l in range(W):
            if not (poison[l] == real(0.0) and fastest[l] <= p.max_speed):
                bad[l] = 1
        return bad

    @wp.func
    def maybe_switch_ep(m: ModelArrays, p: LaneParams, x: LaneState, c: LaneContact, g: int,
                        running: ilane):
        """step.maybe_switch_ep per running lane: the next EP once ||q - q_EP|| < switch_tol,
        or, for an EP with a hold time, once that many steps have passed (and, for a gait
        phase that ends on contact, its foot is down); after the last EP a cyclic schedule
        continues at cycle_start."""
        dist2 = lane()
        for j in range(m.n_dof):
            d = with_origin(p, x, g, j) - x.target_q[g, j]
            dist2 = dist2 + L.mul(d, d)
        tol = p.switch_tol[g]
        close = L.mul(tol, tol)
        ep_index = x.ep_index[g]
        ramp_step = x.ramp_step[g]
        push_fired = x.push_fired[g]
        n_eps = p.n_eps[g]
        cycle_start = p.cycle_start[g]
        for l in range(W):
            e = ep_index[l]
            nxt = e + 1
            if nxt >= n_eps[l]:
                nxt = cycle_start[l]
            if running[l] != 0 and nxt >= 0:
                switch = bool(False)
                hold = p.ep_hold_steps[g, e][l]
                if hold > 0:
                    switch = ramp_step[l] >= hold and gait.phase_may_end(p.gait, c, g, l, e)
                else:
                    switch = dist2[l] < close[l]
                if switch:
                    for k in range(m.n_springs):
                        start = x.ramp_from[g, k]
                        start[l] = x.rest[g, k][l]
                        x.ramp_from[g, k] = start
                    set_ep(m, p, x, g, l, nxt)
                    ep_index[l] = nxt
                    ramp_step[l] = 0
                    push_fired[l] = 0
                    started = x.ep_start_step[g, nxt]
                    started[l] = x.step[g]
                    x.ep_start_step[g, nxt] = started
        x.ep_index[g] = ep_index
        x.ramp_step[g] = ramp_step
        x.push_fired[g] = push_fired

    @wp.func
    def fallen_lanes(p: LaneParams, s: LaneScratch, g: int):
        """1 in the lanes whose body fall_body has its origin below fall_height."""
        fallen = ilane()
        if p.fall_body >= 0:
            height = s.pos[g, p.fall_body, 2]
            for l in range(W):
                if height[l] < p.fall_height:
                    fallen[l] = 1
        return fallen

    @wp.func
    def recorded(value: lane, running: ilane, n_running: int):
        """A recorded frame's value: ``value`` in the running lanes, NaN in the stopped ones."""
        if n_running < W:
            return keep_stopped(value, lane(wp.nan), running)
        return value

    @wp.func
    def record_objects(c: LaneContact, r: LaneRecorder, i: int, frame: int):
        """step.record_frame's cylinder and box frames of instance i (left NaN once stopped)."""
        obj = c.obj
        if obj.enabled != 0:
            body = obj.body
            pos = body.pos[i]
            rot = body.rot[i]
            vel = body.vel[i]
            omega = body.omega[i]
            for comp in range(3):
                r.object_pose[i, frame, comp] = pos[comp]
                r.object_velocity[i, frame, comp] = vel[comp]
                r.object_velocity[i, frame, 3 + comp] = omega[comp]
                r.hand_force[i, frame, comp] = obj.hand_force[i][comp]
            for comp in range(4):
                r.object_pose[i, frame, 3 + comp] = rot[comp]
            for k in range(obj.n_shapes):
                r.object_force[i, frame, k] = obj.normal_force[i, k]
            r.table_force[i, frame] = obj.table_force[i]
        if c.boxes.enabled != 0:
            for j in range(c.boxes.n_boxes[i]):
                r.box_force[i, frame, j] = c.boxes.normal_force[i, j]

    @wp.func
    def record_frame(m: ModelArrays, p: LaneParams, x: LaneState, c: LaneContact,
                     r: LaneRecorder, g: int, frame: int, running: ilane, n_running: int):
        """q (the slide with the floating origin added), qd, rest lengths and contact forces of
        the running lanes (the stopped lanes' frames stay NaN); qd and the rest lengths only
        where the recorder asks for them."""
        if c.enabled != 0:
            for k in range(m.n_contacts):
                r.contact_force[g, frame, k] = recorded(c.normal_force[g, k], running, n_running)
        for j in range(m.n_dof):
            r.q[g, frame, j] = recorded(with_origin(p, x, g, j), running, n_running)
            if r.record_qd != 0:
                r.qd[g, frame, j] = recorded(x.qd[g, j], running, n_running)
        if r.record_rest != 0:
            for k in range(m.n_springs):
                r.rest[g, frame, k] = recorded(x.rest[g, k], running, n_running)
        if wp.static(objects is not None):
            for l in range(W):
                if running[l] != 0:
                    record_objects(c, r, objects.instance(g, l), frame)

    @wp.func
    def running_lanes(x: LaneState, g: int):
        status = x.status[g]
        running = ilane()
        n_running = int(0)
        for l in range(W):
            if status[l] == RUNNING:
                running[l] = 1
                n_running = n_running + 1
        return running, n_running

    @kernel
    def start(m: ModelArrays, p: LaneParams, x: LaneState, c: LaneContact, r: LaneRecorder,
              s: LaneScratch):
        """Every lane takes its first EP; frame 0; the balance rule's kinematics of the start
        state, for the first step (step.record_initial)."""
        g = wp.tid()
        for l in range(W):
            set_ep(m, p, x, g, l, 0)
        update_rest_lengths(m, p, x, g)
        running, n_running = running_lanes(x, g)
        record_frame(m, p, x, c, r, g, 0, running, n_running)
        if p.gait.enabled != 0:
            # the kinematics and velocities by a whole dynamics call (anchors kept): a direct
            # call of simd.forward_kinematics here makes the compiler stop inlining it into
            # forward_dynamics, which costs every step of every run about 10 %
            dynamics(m, p, g, x.q, x.qd, x.rest, c, 0, s)
            gait.remember_kinematics(m, p.gait, g, s)

    @time_step_kernel
    def simulate(m: ModelArrays, p: LaneParams, x: LaneState, c: LaneContact, r: LaneRecorder,
                 s: LaneScratch, num_steps: int):
        g = wp.tid()
        for _k in range(num_steps):
            running, n_running = running_lanes(x, g)
            if n_running == 0:
                return
            update_rest_lengths(m, p, x, g)
            if wp.static(rk4):
                rk4_step(m, p, x, c, s, g, running, n_running)
            else:
                dynamics(m, p, g, x.q, x.qd, x.rest, c, 1, s)
                for j in range(m.n_dof):  # semi-implicit Euler, stopped lanes kept as they were
                    qd_old = x.qd[g, j]
                    q_old = x.q[g, j]
                    qd = qd_old + p.dt * s.qdd[g, j]
                    q = q_old + p.dt * qd
                    if n_running < W:
                        qd = keep_stopped(qd, qd_old, running)
                        q = keep_stopped(q, q_old, running)
                    x.qd[g, j] = qd
                    x.q[g, j] = q
            if wp.static(objects is not None):
                if c.obj.enabled != 0:
                    for l in range(W):
                        if running[l] != 0:
                            objects.step_object(c.obj, g, l, m.gravity, p.dt)
            gait.remember_kinematics(m, p.gait, g, s)  # before the shift (its frame)
            recentre(m, p, x, c, g, running)
            x.step[g] = x.step[g] + 1
            ramp_step = x.ramp_step[g]
            bad = diverged_lanes(m, p, x, g)
            if wp.static(objects is not None):
                for l in range(W):
                    if not objects.object_finite(c.obj, g, l):
                        bad[l] = 1
            fallen = fallen_lanes(p, s, g)
            status = x.status[g]
            for l in range(W):
                if running[l] != 0:
                    ramp_step[l] = ramp_step[l] + 1
                    if bad[l] != 0 or fallen[l] != 0:
                        status[l] = DIVERGED
                        if bad[l] == 0:
                            status[l] = FALLEN
                        running[l] = 0
                        n_running = n_running - 1
            x.ramp_step[g] = ramp_step
            x.status[g] = status
            update_push(p, x, c, g, running)
            maybe_switch_ep(m, p, x, c, g, running)
            if x.step[g] % r.every == 0:
                frame = x.step[g] / r.every
                if frame < r.n_frames:
                    record_frame(m, p, x, c, r, g, frame, running, n_running)

    @kernel
    def accelerations(m: ModelArrays, p: LaneParams, x: LaneState, c: LaneContact,
                      s: LaneScratch):
        """s.qdd at the current state and rest lengths (no time step, anchors kept)."""
        g = wp.tid()
        dynamics(m, p, g, x.q, x.qd, x.rest, c, 0, s)

    return SimpleNamespace(start=start, simulate=simulate, accelerations=accelerations)
