"""Host side of the engine: the lane kernels (kernels/lanes.py, simd*.py) set up and run.

One source of physics, generated per (lane width, precision, frame, integrator, scene): W = 8
float32 instances per thread in SIMD lanes on the CPU, one per thread on CUDA, and float64 at
one lane per thread on either (:func:`default_width`); the one-lane time step takes the ABA in
link coordinates where the model allows it (:func:`uses_link_frame`); runs with the free
cylinder or solid boxes take the kernels built with them (kernels/simd_objects.py).

Layout: the kernels index lane arrays ``[group, ...]``, each element one number of W
instances. :func:`to_lanes` pads the batch to a multiple of W with copies of instance 0 (finite,
harmless work) and moves the instance axis innermost; :func:`from_lanes` undoes it and drops
the padding, so padded lanes are never written out. The cylinder's and boxes' arrays are
instance-major, padded the same way.
"""

from __future__ import annotations

import numpy as np

from . import simulator as sim
from .boxes import BoxContactLaw, box_struct, instance_boxes
from .gait_rule import TARGETS
from .trajectory import not_recorded

DEFAULT_WIDTH = 8  # AVX2 / AVX-512 registers hold 8 float32; width 16 spills (docs/performance.md)
CUDA_WIDTH = 1  # on a GPU every thread is a lane already: one instance per thread
FLOAT64_WIDTH = 1  # float64 (verification runs) at one lane per thread on either device
NUMPY_REALS = {"float32": np.float32, "float64": np.float64}


def to_lanes(values, width: int, dtype=np.float32) -> np.ndarray:
    """(N, ...) -> (G, ..., W) with G = ceil(N / W), padded with copies of instance 0."""
    values = np.asarray(values)
    N = values.shape[0]
    groups = -(-N // width)
    pad = np.repeat(values[:1], groups * width - N, axis=0)
    full = np.concatenate([values, pad]) if len(pad) else values
    full = full.reshape(groups, width, *values.shape[1:])
    return np.ascontiguousarray(np.moveaxis(full, 1, -1), dtype=dtype)


def from_lanes(values, n: int) -> np.ndarray:
    """(G, ..., W) -> (N, ...): the inverse of :func:`to_lanes`, padding dropped."""
    values = np.moveaxis(np.asarray(values), -1, 1)
    return values.reshape(values.shape[0] * values.shape[1], *values.shape[2:])[:n]


def default_width(device: str, precision: str = "float32") -> int:
    """Lanes per thread on ``device``: DEFAULT_WIDTH on the CPU, CUDA_WIDTH on a GPU, and
    FLOAT64_WIDTH in float64."""
    if precision == "float64":
        return FLOAT64_WIDTH
    return CUDA_WIDTH if str(device).startswith("cuda") else DEFAULT_WIDTH


def lane_array(values, width: int, dtype, device: str, np_dtype=np.float32):
    """(N, ...) NumPy -> the (G, ...) lane array on ``device``, in its layout (the group axis
    innermost in memory on a GPU, as simulator.instance_array)."""
    return sim.instance_array(to_lanes(values, width, np_dtype), dtype, device)


def simulate_simd(batch, ep_rest, rest0, *, steps: int, dt: float, record_every: int,
                  max_speed: float, ground=None, fall_body: str | None = None,
                  fall_height: float = 0.0, width: int | None = None,
                  launch_steps=None, on_launch=None, device: str = "cpu",
                  precision: str = "float32", integrator: str = "euler",
                  cylinder=None, table=None, hand_contact=None, boxes=None, box_contact=None,
                  outputs=("q", "qd", "hand", "energy", "contact_force")) -> dict:
    """Run the SIMD kernels; returns the Trajectory fields they produce (N instances):
    q, qd, hand, energy, contact_force (N, F, ...; those not in ``outputs`` with 0 frames and
    not copied off the device), status, ep_index, ramp_step, ep_start_step. ``width`` None:
    the module's default_width; ``launch_steps`` steps per
    launch (None: all), ``on_launch(k)`` called after each."""
    wp = sim.warp()
    width = default_width(device, precision) if width is None else width
    from warp_ep.kernels import get_simd_kernels

    model, N = batch.model, len(batch)
    per_instance_boxes = instance_boxes(boxes, N)
    objects = cylinder is not None or any(len(b) for b in per_instance_boxes)
    K = get_simd_kernels(width, precision, objects, integrator)
    L, S_ = K.lanes, K.simd
    real, np_real = L.real, NUMPY_REALS[precision]
    n, S, E = model.n_dof, model.n_springs, batch.ep_q.shape[1]
    n_frames = steps // record_every + 1
    groups = -(-N // width)

    def lanes(values, dtype=L.lane, np_dtype=np_real):
        return lane_array(values, width, dtype, device, np_dtype)

    m = sim.upload_model(model, device, precision)
    p = S_.LaneParams()
    _set_tree_arrays(p, model, batch.spring_mode, device)
    p.stiffness, p.damping = lanes(batch.stiffness), lanes(batch.damping)
    p.ep_rest, p.ep_q = lanes(ep_rest), lanes(batch.ep_q)
    p.ramp_steps = lanes(batch.ramp_steps, L.ilane, np.int32)
    p.n_eps = lanes(batch.n_eps, L.ilane, np.int32)
    p.switch_tol = lanes(batch.switch_tol)
    p.spring_mode = {"muscle": 0, "joint": 1}[batch.spring_mode]
    p.dt, p.max_speed = real(dt), real(max_speed)
    p.fall_body = -1 if fall_body is None else model.dof_index(fall_body)
    p.fall_height = real(fall_height)
    schedule = batch.gait_arrays()  # hold times, cycle, pushes (defaults: none)
    for name in ("ep_hold_steps", "cycle_start", "push_contact", "push_spring", "push_steps"):
        setattr(p, name, lanes(schedule[name], L.ilane, np.int32))
    p.push_amount = lanes(schedule["push_amount"])
    _set_floating_origin(p, model, L, objects)
    p.gait = lane_gait(K, batch.gait, N, device)
    c = lane_contact(K, ground, model, N, device)
    rows = groups * width  # instance-major object arrays, padded as the lanes are
    if objects:
        from .objects import object_structs  # (objects imports batch, which imports this)

        padded = np.concatenate([np.arange(N), np.zeros(rows - N, dtype=int)])
        _body, c.obj = object_structs(precision, model, rows, device,
                                      None if cylinder is None else cylinder.select(padded, N),
                                      table, hand_contact)
        c.boxes, n_boxes = box_struct(precision, model, rows, device,
                                      [per_instance_boxes[i] for i in padded],
                                      box_contact or BoxContactLaw())

    x = S_.LaneState()
    x.q, x.qd = lanes(batch.q_initial), lanes(batch.qd_initial)
    x.rest = lanes(rest0)
    # the same values again: copied on the device rather than converted and uploaded again
    x.ramp_from, x.ramp_to = sim.instance_copy(x.rest, device), sim.instance_copy(x.rest, device)
    x.target_q = sim.instance_copy(x.q, device)
    x.ramp_len = lanes(np.ones(N))
    zeros_i = np.zeros(N, np.int32)
    x.ep_index, x.ramp_step = lanes(zeros_i, L.ilane, np.int32), lanes(zeros_i, L.ilane, np.int32)
    x.status = lanes(zeros_i, L.ilane, np.int32)
    x.push_left = lanes(zeros_i, L.ilane, np.int32)
    x.push_fired = lanes(zeros_i, L.ilane, np.int32)
    x.origin = lanes(np.zeros(N))
    start = np.full((N, E), -1, dtype=np.int32)
    start[:, 0] = 0
    x.ep_start_step = lanes(start, L.ilane, np.int32)
    x.step = wp.zeros(groups, dtype=wp.int32, device=device)

    r = S_.LaneRecorder()
    r.every, r.n_frames = int(record_every), int(n_frames)

    def nan_frames(k, needed=True):  # filled on the device: no host arrays of that size
        frames = n_frames if needed else 1  # (1: a placeholder the kernels never write)
        return sim.instance_zeros((groups, frames, k), L.lane, device, fill=float("nan"))

    # q feeds the hand and energy of every frame; qd and the rest lengths only the energy
    r.record_qd = int("qd" in outputs or "energy" in outputs)
    r.record_rest = int("energy" in outputs)
    r.q = nan_frames(n)
    r.qd, r.rest = nan_frames(n, r.record_qd), nan_frames(S, r.record_rest)
    r.contact_force = nan_frames(model.n_contacts)
    object_frames = {}
    if objects:  # [instance, frame, ...]
        n_shapes = c.obj.n_shapes
        for name, k in (("object_pose", 7), ("object_velocity", 6), ("object_force", n_shapes),
                        ("hand_force", 3), ("table_force", 0), ("box_force", n_boxes)):
            shape = (rows, n_frames, k) if k or name != "table_force" else (rows, n_frames)
            object_frames[name] = sim.instance_zeros(shape, real, device, fill=float("nan"))
            setattr(r, name, object_frames[name])

    s = _lane_scratch(K, groups, n, device)

    # at one lane per thread the link-frame ABA (kernels/simd_link.py) where nothing needs the
    # world pose during the step; the world-frame one otherwise (the same at 8 lanes)
    link = not objects and uses_link_frame(model, batch.spring_mode, ground=ground,
                                           fall_body=fall_body, gait=batch.gait)
    step = K.time_step(link)
    sim.launch(step.start, groups, [m, p, x, c, r, s], device)
    chunk = launch_steps or steps
    done = 0
    while done < steps:
        k = min(chunk, steps - done)
        sim.launch(step.simulate, groups, [m, p, x, c, r, s, int(k)], device)
        done += k
        if on_launch is not None:
            on_launch(k)

    def back(array):
        return from_lanes(sim.to_numpy(array), N)

    def frames_back(name, array):  # a recorded array, if the caller wants it
        if name in outputs:
            return back(array)
        return not_recorded(N, *array.shape[2:], dtype=np_real)  # (a lane is the dtype)

    # energy and hand of every recorded frame, on the device, from the recorder (simd_frames.py)
    energy = sim.instance_zeros((groups, n_frames), L.lane, device)
    hand = sim.instance_zeros((groups, n_frames, 3), L.lane, device)
    if "energy" in outputs or "hand" in outputs:
        for f in range(n_frames):
            f_qd, f_rest = f * r.record_qd, f * r.record_rest  # (placeholders: NaN energy)
            sim.launch(K.frames.frame_outputs, groups,
                       [m, p, r.q[:, f], r.qd[:, f_qd], r.rest[:, f_rest], s, energy[:, f],
                        hand[:, f]], device)
    objects_back = {name: sim.to_numpy(array)[:N] for name, array in object_frames.items()}
    return {**objects_back, "q": frames_back("q", r.q), "qd": frames_back("qd", r.qd),
            "hand": frames_back("hand", hand), "energy": frames_back("energy", energy),
            "contact_force": frames_back("contact_force", r.contact_force),
            "status": back(x.status),
            "qd_final": back(x.qd), "ep_index": back(x.ep_index),
            "ramp_step": back(x.ramp_step), "ep_start_step": back(x.ep_start_step),
            "origin": back(x.origin)}


def uses_link_frame(model, spring_mode: str, *, ground=None, fall_body=None, gait=None) -> bool:
    """Whether the one-lane time step can take the link-frame ABA (kernels/simd_link.py): no
    ground contact, fall test or walking rule (they read world poses during the step), and
    every muscle spring joining a body to its parent (applied in the tree pass)."""
    if ground is not None or fall_body is not None or gait is not None:
        return False
    if spring_mode != "muscle":
        return True  # joint springs act on qd and q alone (tau), in any frame
    _body_spring, in_pass = _tree_pass_springs(model, spring_mode)
    return bool(in_pass.all())


def _set_floating_origin(p, model, L, objects: bool = False) -> None:
    """The floating origin (kernels/simd_step.py recentre, batch.py): a planar base's forward
    slide floats, but not with world-fixed objects (the free cylinder, solid boxes), which
    would have to move with it."""
    from .batch import RECENTRE_SPAN, floating_origin_slide  # (batch imports this module)

    slide = -1 if objects else floating_origin_slide(model)
    p.recentre_dof = slide
    p.recentre_span = L.real(RECENTRE_SPAN)
    axis = model.joint_axis[slide] if slide >= 0 else (0.0, 0.0, 0.0)
    p.recentre_axis = L.vec3(*axis)


def _set_tree_arrays(p, model, spring_mode: str, device: str, *,
                     chain_handover: bool = True) -> None:
    """The model's per-body flags that kernels/simd.py reads from LaneParams
    (``chain_handover``: see :func:`_chain_child`)."""
    p.joint_rot_identity = _joint_rot_identity(model, device)
    p.body_spring, p.spring_in_pass = _springs_in_tree_pass(model, spring_mode, device)
    p.chain_child = _chain_child(model, device, handover=chain_handover)


def _chain_child(model, device: str, *, handover: bool = True):
    """1 where body b + 1 is body b's only child (a link of a chain): at one lane per thread
    the ABA passes values between the two in registers (simd.articulated_body_chained).
    ``handover=False`` flags none, so every value goes through scratch: the same kernel and the
    same results by another route, which is what the tests compare the hand-over against."""
    parent = np.asarray(model.parent)
    n = len(parent)
    children = np.bincount(parent[parent >= 0], minlength=n)
    flags = np.array([handover and b + 1 < n and parent[b + 1] == b and children[b] == 1
                      for b in range(n)], np.int32)
    return sim.to_device(flags, sim.warp().int32, device)


def _springs_in_tree_pass(model, spring_mode: str, device: str):
    """(body_spring [body], spring_in_pass [spring]): the muscle springs that simd.tree_pass
    applies, one per body, joining the body to its parent (the world for a root); the rest, and
    every joint spring, are applied by simd.apply_springs."""
    body_spring, in_pass = _tree_pass_springs(model, spring_mode)
    int32 = sim.warp().int32
    return sim.to_device(body_spring, int32, device), sim.to_device(in_pass, int32, device)


def _tree_pass_springs(model, spring_mode: str):
    """_springs_in_tree_pass on the host (NumPy int32): the first muscle spring joining each
    body to its parent is applied in the tree pass; no joint spring is."""
    body_spring = np.full(model.n_dof, -1, np.int32)
    in_pass = np.zeros(model.n_springs, np.int32)
    if spring_mode == "muscle":
        for k in range(model.n_springs):
            b, a = int(model.spring_body_b[k]), int(model.spring_body_a[k])
            if b >= 0 and a == int(model.parent[b]) and body_spring[b] < 0:
                body_spring[b], in_pass[k] = k, 1
    return body_spring, in_pass


def _joint_rot_identity(model, device: str):
    """1 where a joint's fixed rotation is the identity (the kernels skip that product)."""
    flags = np.array([np.allclose(r, np.eye(3), atol=0.0) for r in model.joint_rot], np.int32)
    return sim.to_device(flags, sim.warp().int32, device)


def lane_contact(K, ground, model, N: int, device: str = "cpu"):
    """The LaneContact struct of a :class:`warp_ep.ground.Ground` (None: no contact), with
    fresh anchors for N instances."""
    L = K.lanes
    c = K.simd.LaneContact()
    c.enabled = 0 if ground is None else 1
    normal = np.array([0.0, 0.0, 1.0]) if ground is None else np.asarray(ground.normal, float)
    c.normal = L.vec3(*(normal / np.linalg.norm(normal)))
    values = (0.0,) * 6 if ground is None else (
        ground.offset, ground.stiffness, ground.damping, ground.friction,
        ground.tangential_stiffness, ground.tangential_damping)
    (c.offset, c.stiffness, c.damping, c.friction, c.tangential_stiffness,
     c.tangential_damping) = (L.real(v) for v in values)
    scale = np.ones(model.n_contacts) if ground is None else ground.sphere_scale(model)
    c.sphere_scale = sim.to_device(np.asarray(scale, NUMPY_REALS[L.precision]), L.real, device)
    groups, n_c = -(-N // L.width), model.n_contacts
    c.anchor = sim.instance_zeros((groups, n_c), L.lane3, device)
    c.anchored = sim.instance_zeros((groups, n_c), L.ilane, device)
    c.normal_force = sim.instance_zeros((groups, n_c), L.lane, device)
    return c


def lane_gait(K, rule, N: int, device: str = "cpu"):
    """The LaneGait struct of a :class:`warp_ep.gait_rule.GaitRule` for N instances (None:
    ``enabled = 0``): the model's indices and
    fits shared, the per-phase arrays in lanes, the kinematics memory zeroed."""
    wp, L = sim.warp(), K.lanes
    g = K.gait.LaneGait()
    g.enabled = 0 if rule is None else 1
    groups = -(-N // L.width)
    if rule is None:  # never read (every use tests enabled), but the kernels need arrays
        for name, shape in (("dof", 8), ("spring", 7), ("foot_body", 2),
                            ("foot_contact", (2, 2))):
            setattr(g, name, wp.zeros(shape, dtype=wp.int32, device=device))
        g.fit = wp.zeros((7, 3), dtype=L.real, device=device)
        g.stance = sim.instance_zeros((1, 1), L.ilane, device)
        g.switch_foot = sim.instance_zeros((1, 1), L.ilane, device)
        g.target = sim.instance_zeros((1, 1, len(TARGETS)), L.lane, device)
        g.gain = sim.instance_zeros((1, 4), L.lane, device)
        g.memory = sim.instance_zeros((1, 4), L.lane, device)
        return g
    for name in ("dof", "spring", "foot_body", "foot_contact"):
        setattr(g, name, sim.to_device(getattr(rule, name), wp.int32, device))
    g.fit = sim.to_device(np.asarray(rule.fit, NUMPY_REALS[L.precision]), L.real, device)
    g.stance = lane_array(rule.stance, L.width, L.ilane, device, np.int32)
    g.switch_foot = lane_array(rule.switch_foot, L.width, L.ilane, device, np.int32)
    np_real = NUMPY_REALS[L.precision]
    g.target = lane_array(rule.target, L.width, L.lane, device, np_real)
    g.gain = lane_array(rule.gain, L.width, L.lane, device, np_real)
    g.memory = sim.instance_zeros((groups, 4), L.lane, device)
    return g


def forward_dynamics_simd(model, q, qd, rest, stiffness, damping, *, spring_mode="muscle",
                          ground=None, width: int | None = None, device: str = "cpu",
                          precision: str = "float32", link_frame: bool | None = None,
                          chain_handover: bool = True, integrator: str = "euler",
                          dt: float = 1e-3) -> np.ndarray:
    """Joint accelerations (M, n) by the engine's ABA (batch.forward_dynamics calls this)
    (with ``ground``, anchors at the world origin, not moved). At one lane, ``link_frame``
    picks the link-frame or the world-frame kernel (None: the one simulate would take) and
    ``chain_handover=False`` sends every value through scratch instead of handing chain links'
    values on in registers (see :func:`_chain_child`). ``integrator="eulerdamp"``: the
    accelerations that step takes, (M + dt D)^-1 f (kernels/simd_step.py); the others: M^-1 f."""
    sim.warp()  # initialises Warp
    from warp_ep.kernels import get_simd_kernels

    width = default_width(device, precision) if width is None else width
    K = get_simd_kernels(width, precision, integrator=integrator)
    L, S_ = K.lanes, K.simd
    q = np.atleast_2d(np.asarray(q, dtype=float))
    M, n = q.shape
    S = model.n_springs
    groups = -(-M // width)

    def lanes(values, shape):
        values = np.broadcast_to(np.asarray(values, dtype=float), shape)
        return lane_array(values, width, L.lane, device, NUMPY_REALS[precision])

    p = S_.LaneParams()
    _set_tree_arrays(p, model, spring_mode, device, chain_handover=chain_handover)
    p.stiffness, p.damping = lanes(stiffness, (M, S)), lanes(damping, (M, S))
    p.spring_mode = {"muscle": 0, "joint": 1}[spring_mode]
    p.dt = L.real(dt)
    x = S_.LaneState()
    x.q, x.qd, x.rest = lanes(q, (M, n)), lanes(qd, (M, n)), lanes(rest, (M, S))
    s = _lane_scratch(K, groups, n, device)
    if link_frame is None:
        link_frame = uses_link_frame(model, spring_mode, ground=ground)
    step = K.time_step(link_frame)
    sim.launch(step.accelerations, groups,
               [sim.upload_model(model, device, precision), p, x,
                lane_contact(K, ground, model, M, device), s], device)
    return from_lanes(sim.to_numpy(s.qdd), M)


#: what the lane scratch holds when a call starts: None leaves it as allocated (every pass
#: writes what a later one reads within the same step, so nothing is read before it is
#: written); the tests fill it with NaN to hold the kernels to that
#: (tests/test_simd.py::test_lane_kernels_never_read_scratch_they_did_not_write)
SCRATCH_FILL: float | None = None


def _lane_scratch(K, groups: int, n: int, device: str = "cpu"):
    """The LaneScratch of ``groups`` groups: [group, body, component] lanes for 3-vectors (3),
    rotations (9) and inertias (21), [group, body] lanes for single numbers, and the arrays of
    the integrator K was built for (RK4's stages, eulerdamp's damping sums). Not zeroed (see
    SCRATCH_FILL): at 65536 humanoids it is 0.7 GB, whose zeroing took 0.34 s on the CPU."""
    L = K.lanes
    s = K.simd.LaneScratch()
    components = {"rot": 9, "art_inertia": 21, "d_inv": 0, "u": 0, "tau": 0, "qdd": 0}
    for name in ("rot", "pos", "s_top", "s_bottom", "vel_w", "vel_v", "bias_w", "bias_v",
                 "art_inertia", "art_n", "art_f", "u_top", "u_bottom", "d_inv", "u", "acc_w",
                 "acc_v", "f_n", "f_f", "tau", "qdd"):
        k = components.get(name, 3)
        shape = (groups, n, k) if k else (groups, n)
        setattr(s, name, sim.instance_empty(shape, L.lane, device, fill=SCRATCH_FILL))
    extra = {"rk4": ("q_stage", "qd_stage", "sum_v", "sum_a"), "eulerdamp": ("damping_h",)}
    for name in extra.get(K.integrator, ()):
        setattr(s, name, sim.instance_empty((groups, n), L.lane, device, fill=SCRATCH_FILL))
    return s
