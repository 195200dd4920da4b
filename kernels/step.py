"""The simulation kernel: one thread per instance advances it many time steps per launch.

Per step: set the springs' rest lengths from the EP schedule (paper Eq. 8 ramp), compute
``qdd`` by the ABA, integrate (semi-implicit Euler or RK4), advance the free cylinder if there
is one (semi-implicit Newton-Euler, kernels/free_body.py, with the hand's forces of the step's
first evaluation and the table's), check for divergence, switch to the
next EP once ``||q - q_EP|| < tol`` (paper §III-A), and record every ``every``-th step.

Rest-length ramp (Eq. 8): during the ``r``-th step (r = 0, 1, ...) after EP ``e`` was set,
``l_r = l_from + (l_EP,e - l_from) * min((r + 1) / T_e, 1)``, where ``l_from`` is the rest length
in force when EP ``e`` was set. RK4 holds the rest lengths fixed within a step, as MuJoCo does
when ``tendon_lengthspring`` is updated between steps.

An instance whose state becomes non-finite or faster than ``max_speed`` is flagged DIVERGED and
stops; threads never share data, so it cannot affect any other instance.

Floating origin (``Params.recentre_dof >= 0``, the planar base's forward slide): the dynamics
work in world-frame spatial quantities, whose terms grow with the distance from the origin
(``v + w x p``) and cancel; in float32 a walker 27 m out diverged. Whenever the slide passes
``+-recentre_span`` the world origin moves by that span along the slide's axis (integer metres,
exact in float32): the slide coordinate and every stiction anchor move back, the shift is
added to ``State.origin``, and the recorder writes the slide as ``q + origin``. The ground is
flat and the gait rule uses relative positions only, so nothing else changes.

The CPU SIMD fast path repeats this time step, the floating origin included, over lanes of 8
instances (simd_step.py); a change here needs the same change there (tests/test_simd.py and
tests/test_simd_gait.py hold the two to each other).
"""


from types import SimpleNamespace

import warp as wp

RUNNING = 0
SETTLED = 1
DIVERGED = 2
FALLEN = 3
STATUS_NAMES = {RUNNING: "running", SETTLED: "settled", DIVERGED: "diverged", FALLEN: "fallen"}

SEMI_IMPLICIT_EULER = 0
RK4 = 1


def make_step(T: SimpleNamespace, sp, st, kin, dyn, contacts, fb, objc, gait):
    scalar, vec3 = T.scalar, T.vec3
    ModelArrays, Scratch = st.ModelArrays, st.Scratch
    Contact = contacts.Contact
    FreeBody = fb.FreeBody
    Gait = gait.Gait

    @wp.struct
    class Params:
        """Per-instance parameters (index [instance, ...])."""
        stiffness: wp.array2d(dtype=scalar)  # K per spring
        damping: wp.array2d(dtype=scalar)  # B per spring
        ep_rest: wp.array3d(dtype=scalar)  # [instance, ep, spring] rest length at each EP
        ep_q: wp.array3d(dtype=scalar)  # [instance, ep, dof] EP posture (for switching)
        ramp_steps: wp.array2d(dtype=wp.int32)  # [instance, ep] T of Eq. 8, in steps
        n_eps: wp.array(dtype=wp.int32)
        switch_tol: wp.array(dtype=scalar)  # rad, ||q - q_EP|| that sets the next EP
        spring_mode: int  # 0 muscle springs (Eq. 6), 1 linear joint springs
        dt: scalar
        max_speed: scalar  # |qd| above this (rad/s or m/s) counts as divergence
        contact: Contact  # ground contact and stiction anchors (enabled = 0: none)
        ep_hold_steps: wp.array2d(dtype=wp.int32)  # [instance, ep] >0: switch after this many
        cycle_start: wp.array(dtype=wp.int32)  # EP after the last one (>= 0: a cyclic gait)
        push_contact: wp.array2d(dtype=wp.int32)  # [instance, ep] touchdown that fires a push
        push_spring: wp.array2d(dtype=wp.int32)  # [instance, ep] spring the push lengthens
        push_amount: wp.array(dtype=scalar)  # m added to that rest length during a push
        push_steps: wp.array(dtype=wp.int32)  # duration of a push, steps
        fall_body: int  # body whose origin height decides FALLEN (-1: never)
        fall_height: scalar  # m
        gait: Gait  # state-dependent walking EPs (kernels/gait.py; enabled = 0: none)
        recentre_dof: int  # floating origin along this world slide (-1: none; docstring)
        recentre_span: scalar  # m, the origin moves by this much at a time
        recentre_axis: vec3  # the slide's world axis

    @wp.struct
    class State:
        q: wp.array2d(dtype=scalar)
        qd: wp.array2d(dtype=scalar)
        rest: wp.array2d(dtype=scalar)  # rest lengths in force
        ramp_from: wp.array2d(dtype=scalar)  # rest lengths when the current EP was set
        ep_index: wp.array(dtype=wp.int32)
        ramp_step: wp.array(dtype=wp.int32)
        ep_start_step: wp.array2d(dtype=wp.int32)  # [instance, ep] step when set, -1 if not
        step: wp.array(dtype=wp.int32)
        status: wp.array(dtype=wp.int32)
        push_left: wp.array(dtype=wp.int32)  # steps left of the push in force
        push_fired: wp.array(dtype=wp.int32)  # 1 once the current EP's push has fired
        origin: wp.array(dtype=scalar)  # floating origin: the slide's shift so far, m
        # the free cylinder (enabled = 0: none). Params.contact.obj.body holds the same arrays,
        # so that the hand's contact forces (inside forward_dynamics) can reach it
        body: FreeBody

    @wp.struct
    class Recorder:
        every: int
        n_frames: int
        q: wp.array3d(dtype=scalar)  # [instance, frame, dof]
        qd: wp.array3d(dtype=scalar)
        hand: wp.array3d(dtype=scalar)  # [instance, frame, xyz]
        energy: wp.array2d(dtype=scalar)  # [instance, frame]
        contact_force: wp.array3d(dtype=scalar)  # [instance, frame, sphere] normal force, N
        object_pose: wp.array3d(dtype=scalar)  # [instance, frame, 7] cylinder x, y, z, quat xyzw
        object_velocity: wp.array3d(dtype=scalar)  # [instance, frame, 6] its v, omega (world)
        object_force: wp.array3d(dtype=scalar)  # [instance, frame, hand shape] f_n on it, N
        hand_force: wp.array3d(dtype=scalar)  # [instance, frame, 3] the hand's total force on it
        table_force: wp.array2d(dtype=scalar)  # [instance, frame] table normal force, N
        box_force: wp.array3d(dtype=scalar)  # [instance, frame, box] f_n of the capsules on it

    @wp.struct
    class Work:
        q_stage: wp.array2d(dtype=scalar)
        qd_stage: wp.array2d(dtype=scalar)
        qdd: wp.array2d(dtype=scalar)
        sum_v: wp.array2d(dtype=scalar)
        sum_a: wp.array2d(dtype=scalar)

    @wp.func
    def update_rest_lengths(m: ModelArrays, p: Params, x: State, s: Scratch, i: int):
        """Eq. 8 ramp towards the current EP, the walking balance rule's state-dependent rest
        lengths (if enabled), plus a push-off while one is in force."""
        e = x.ep_index[i]
        frac = wp.min(scalar(x.ramp_step[i] + 1) / scalar(p.ramp_steps[i, e]), scalar(1.0))
        for k in range(x.rest.shape[1]):
            start = x.ramp_from[i, k]
            x.rest[i, k] = start + (p.ep_rest[i, e, k] - start) * frac
        gait.balance_rest_lengths(m, p.gait, p.stiffness, x.q, x.qd, x.rest, e, i, s)
        if x.push_left[i] > 0:
            k = p.push_spring[i, e]
            if k >= 0:
                x.rest[i, k] = x.rest[i, k] + p.push_amount[i]

    @wp.func
    def update_push(p: Params, x: State, i: int):
        """Paper §III-B: when the front foot touches the ground (the current EP's push contact),
        the back ankle spring's rest length is set larger for push_steps steps."""
        if x.push_left[i] > 0:
            x.push_left[i] = x.push_left[i] - 1
        e = x.ep_index[i]
        k = p.push_contact[i, e]
        if k >= 0 and x.push_fired[i] == 0:
            if p.contact.normal_force[i, k] > scalar(0.0):
                x.push_fired[i] = 1
                x.push_left[i] = p.push_steps[i]

    @wp.func
    def euler_step(m: ModelArrays, p: Params, x: State, w: Work, s: Scratch, i: int):
        """Semi-implicit (symplectic) Euler: qd += dt qdd(q, qd); q += dt qd."""
        dyn.forward_dynamics(m, i, x.q, x.qd, x.rest, p.stiffness, p.damping, p.spring_mode,
                             p.contact, 1, s, w.qdd)
        for j in range(m.n_dof):
            x.qd[i, j] = x.qd[i, j] + p.dt * w.qdd[i, j]
            x.q[i, j] = x.q[i, j] + p.dt * x.qd[i, j]

    @wp.func
    def rk4_stage(m: ModelArrays, p: Params, x: State, w: Work, s: Scratch, i: int,
                  weight: scalar, next_h: scalar, last: int, first: int):
        """Evaluate qdd at the stage state, add it to the weighted sums, form the next stage."""
        dyn.forward_dynamics(m, i, w.q_stage, w.qd_stage, x.rest, p.stiffness, p.damping,
                             p.spring_mode, p.contact, first, s, w.qdd)
        for j in range(m.n_dof):
            v = w.qd_stage[i, j]
            a = w.qdd[i, j]
            w.sum_v[i, j] = w.sum_v[i, j] + weight * v
            w.sum_a[i, j] = w.sum_a[i, j] + weight * a
            if last == 0:
                w.q_stage[i, j] = x.q[i, j] + next_h * v
                w.qd_stage[i, j] = x.qd[i, j] + next_h * a

    @wp.func
    def rk4_step(m: ModelArrays, p: Params, x: State, w: Work, s: Scratch, i: int):
        """Classical fourth-order Runge-Kutta on (q, qd): stage weights 1, 2, 2, 1, the next
        stage at h/2, h/2, h. The stages run in a loop (not unrolled) so that the dynamics are
        compiled once, which keeps CUDA compile times short."""
        h = p.dt
        half = scalar(0.5) * h
        for j in range(m.n_dof):
            w.q_stage[i, j] = x.q[i, j]
            w.qd_stage[i, j] = x.qd[i, j]
            w.sum_v[i, j] = scalar(0.0)
            w.sum_a[i, j] = scalar(0.0)
        n_stages = int(4)
        for stage in range(n_stages):
            weight = scalar(2.0)
            if stage == 0 or stage == 3:
                weight = scalar(1.0)
            next_h = h
            if stage < 2:
                next_h = half
            last = int(0)
            if stage == 3:
                last = 1
            first = int(0)
            if stage == 0:
                first = 1
            rk4_stage(m, p, x, w, s, i, weight, next_h, last, first)
        sixth = h / scalar(6.0)
        for j in range(m.n_dof):
            x.q[i, j] = x.q[i, j] + sixth * w.sum_v[i, j]
            x.qd[i, j] = x.qd[i, j] + sixth * w.sum_a[i, j]

    @wp.func
    def is_diverged(m: ModelArrays, p: Params, x: State, i: int):
        bad = bool(False)
        for j in range(m.n_dof):
            v = x.qd[i, j]
            if not (wp.isfinite(x.q[i, j]) and wp.isfinite(v)):
                bad = True
            elif wp.abs(v) > p.max_speed:
                bad = True
        return bad

    @wp.func
    def object_finite(x: State, i: int):
        ok = bool(True)
        if x.body.enabled != 0:
            ok = fb.is_finite(x.body, i)
        return ok

    @wp.func
    def recentre(m: ModelArrays, p: Params, x: State, i: int):
        """Floating origin (module docstring): move the origin by a span along the slide."""
        d = p.recentre_dof
        if d >= 0:
            shift = scalar(0.0)
            if x.q[i, d] > p.recentre_span:
                shift = p.recentre_span
            elif x.q[i, d] < -p.recentre_span:
                shift = -p.recentre_span
            if shift != scalar(0.0):
                x.q[i, d] = x.q[i, d] - shift
                x.origin[i] = x.origin[i] + shift
                if p.contact.enabled != 0:
                    for k in range(m.n_contacts):
                        p.contact.anchor[i, k] = p.contact.anchor[i, k] - shift * p.recentre_axis

    @wp.func
    def slide_offset(p: Params, x: State, i: int, j: int):
        """What the floating origin took off coordinate j (0 for every other coordinate)."""
        offset = scalar(0.0)
        if j == p.recentre_dof:
            offset = x.origin[i]
        return offset

    @wp.func
    def maybe_switch_ep(m: ModelArrays, p: Params, x: State, i: int):
        """Set the next EP once the posture is within switch_tol of the current one (paper
        §III-A), or, for EPs with a hold time, once that many steps have passed (gait phases);
        after the last EP a cyclic schedule continues at cycle_start."""
        e = x.ep_index[i]
        nxt = e + 1
        if nxt >= p.n_eps[i]:
            nxt = p.cycle_start[i]
        if nxt >= 0:
            switch = bool(False)
            hold = p.ep_hold_steps[i, e]
            if hold > 0:
                switch = x.ramp_step[i] >= hold and gait.phase_may_end(p.gait, p.contact, i, e)
            else:
                dist2 = scalar(0.0)
                for j in range(m.n_dof):
                    d = x.q[i, j] + slide_offset(p, x, i, j) - p.ep_q[i, e, j]
                    dist2 = dist2 + d * d
                tol = p.switch_tol[i]
                switch = dist2 < tol * tol
            if switch:
                for k in range(x.rest.shape[1]):
                    x.ramp_from[i, k] = x.rest[i, k]
                x.ep_index[i] = nxt
                x.ramp_step[i] = 0
                x.push_fired[i] = 0
                x.ep_start_step[i, nxt] = x.step[i]

    @wp.func
    def has_fallen(p: Params, s: Scratch, i: int):
        fallen = bool(False)
        if p.fall_body >= 0:
            fallen = s.pos[i, p.fall_body][2] < p.fall_height
        return fallen

    @wp.func
    def record_frame(m: ModelArrays, p: Params, x: State, r: Recorder, s: Scratch, i: int,
                     frame: int):
        for j in range(m.n_dof):
            r.q[i, frame, j] = x.q[i, j] + slide_offset(p, x, i, j)
            r.qd[i, frame, j] = x.qd[i, j]
        r.energy[i, frame] = dyn.mechanical_energy(m, i, x.q, x.qd, x.rest, p.stiffness,
                                                   p.spring_mode, s)
        hand = kin.world_point(i, m.ee_body, m.ee_point, s)  # kinematics from the energy call
        if p.recentre_dof >= 0:
            hand = hand + x.origin[i] * p.recentre_axis
        for c in range(3):
            r.hand[i, frame, c] = hand[c]
        if p.contact.enabled != 0:
            for k in range(m.n_contacts):
                r.contact_force[i, frame, k] = p.contact.normal_force[i, k]
        obj = p.contact.obj
        if x.body.enabled != 0:
            pos = x.body.pos[i]
            rot = x.body.rot[i]
            for c in range(3):
                r.object_pose[i, frame, c] = pos[c]
            for c in range(4):
                r.object_pose[i, frame, 3 + c] = rot[c]
            vel = x.body.vel[i]
            omega = x.body.omega[i]
            for c in range(3):
                r.object_velocity[i, frame, c] = vel[c]
                r.object_velocity[i, frame, 3 + c] = omega[c]
            for k in range(obj.n_shapes):
                r.object_force[i, frame, k] = obj.normal_force[i, k]
            hand = obj.hand_force[i]
            for c in range(3):
                r.hand_force[i, frame, c] = hand[c]
            r.table_force[i, frame] = obj.table_force[i]
        if p.contact.boxes.enabled != 0:
            for j in range(p.contact.boxes.n_boxes[i]):
                r.box_force[i, frame, j] = p.contact.boxes.normal_force[i, j]

    @T.kernel("step")
    def record_initial(m: ModelArrays, p: Params, x: State, r: Recorder, s: Scratch):
        i = wp.tid()
        update_rest_lengths(m, p, x, s, i)
        record_frame(m, p, x, r, s, i, 0)
        gait.remember_kinematics(m, p.gait, i, s)  # the start posture's, for the first step

    @T.kernel("step")
    def simulate(m: ModelArrays, p: Params, x: State, r: Recorder, w: Work, s: Scratch,
                 num_steps: int, integrator: int):
        i = wp.tid()
        for _k in range(num_steps):
            if x.status[i] == DIVERGED or x.status[i] == FALLEN:
                return
            update_rest_lengths(m, p, x, s, i)
            if integrator == RK4:
                rk4_step(m, p, x, w, s, i)
            else:
                euler_step(m, p, x, w, s, i)
            gait.remember_kinematics(m, p.gait, i, s)  # before the shift (its frame) and the
            objc.step_object(p.contact.obj, x.body, i, m.gravity, p.dt)  # recorder
            recentre(m, p, x, i)
            x.step[i] = x.step[i] + 1
            x.ramp_step[i] = x.ramp_step[i] + 1
            if is_diverged(m, p, x, i) or not object_finite(x, i):
                x.status[i] = DIVERGED
                return
            if has_fallen(p, s, i):
                x.status[i] = FALLEN
                return
            update_push(p, x, i)
            maybe_switch_ep(m, p, x, i)
            if x.step[i] % r.every == 0:
                frame = x.step[i] / r.every
                if frame < r.n_frames:
                    record_frame(m, p, x, r, s, i, frame)

    return SimpleNamespace(Params=Params, State=State, Recorder=Recorder, Work=Work,
                           simulate=simulate, record_initial=record_initial)
