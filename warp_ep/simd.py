"""Host side of the CPU SIMD fast path (kernels/lanes.py, simd.py, simd_step.py).

``simulate(batch, kernel=...)`` picks the kernel: ``"scalar"`` (one instance per Warp thread,
every feature), ``"simd"`` (W = 8 instances per thread in SIMD lanes; float32, semi-implicit
Euler, CPU, ground contact and fall detection, but no gait rule / pushes / hold times / cyclic
schedules / cylinder) or ``"auto"`` (``"simd"``
where :func:`unsupported_reason` finds nothing against it, else ``"scalar"``).

Layout: the kernels index lane arrays ``[group, ...]``, each element one number of W
instances. :func:`to_lanes` pads the batch to a multiple of W with copies of instance 0 (finite,
harmless work) and moves the instance axis innermost; :func:`from_lanes` undoes it and drops
the padding, so padded lanes are never written out.
"""

from __future__ import annotations

import numpy as np

from . import simulator as sim
from .boxes import instance_boxes
from .errors import InputError

KERNELS = ("auto", "scalar", "simd")
DEFAULT_WIDTH = 8  # AVX2 / AVX-512 registers hold 8 float32; width 16 spills (docs/performance.md)
FRAME_CHUNK = 2048  # instance-frames per frame_outputs launch (bounds its scratch memory)


def check_kernel(kernel: str) -> str:
    if kernel not in KERNELS:
        raise InputError("kernel", kernel, f"must be one of {list(KERNELS)}")
    return kernel


def unsupported_reason(batch, *, integrator, device, precision, ground=None, fall_body=None,
                       cylinder=None, boxes=None) -> str | None:
    """Why the SIMD path cannot run this simulation (None: it can)."""
    gait = batch.gait_arrays()
    checks = [
        (device != "cpu", f"device={device!r} (the SIMD path is for the CPU)"),
        (precision != "float32", f"precision={precision!r} (the SIMD path is float32)"),
        (integrator != "euler",
         f"integrator={integrator!r} (the SIMD path is semi-implicit Euler)"),
        (cylinder is not None, "a free cylinder"),
        (boxes is not None and any(len(b) for b in instance_boxes(boxes, len(batch))),
         "solid boxes"),
        (batch.gait is not None, "a gait rule"),
        ((gait["ep_hold_steps"] > 0).any(), "EP hold times"),
        ((gait["cycle_start"] >= 0).any(), "a cyclic EP schedule"),
        ((gait["push_contact"] >= 0).any(), "push-offs"),
    ]
    for failed, reason in checks:
        if failed:
            return reason
    return None


def choose_kernel(kernel: str, batch, **options) -> str:
    """"scalar" or "simd" for ``kernel``; an explicit "simd" that cannot run is an error."""
    check_kernel(kernel)
    if kernel == "scalar":
        return kernel
    reason = unsupported_reason(batch, **options)
    if reason is None:
        return "simd"
    if kernel == "simd":
        raise InputError("kernel", kernel, f"the SIMD path does not support {reason}")
    return "scalar"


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


def simulate_simd(batch, ep_rest, rest0, *, steps: int, dt: float, record_every: int,
                  max_speed: float, ground=None, fall_body: str | None = None,
                  fall_height: float = 0.0, width: int | None = None,
                  launch_steps=None, on_launch=None) -> dict:
    """Run the SIMD kernels; returns the Trajectory fields they produce (N instances):
    q, qd, hand, energy, contact_force (N, F, ...), status, ep_index, ramp_step,
    ep_start_step. ``width`` None: the module's DEFAULT_WIDTH (tests/perf/simd_rate.py sets
    it); ``launch_steps`` steps per launch (None: all), ``on_launch(k)`` called after each."""
    wp = sim.warp()
    width = DEFAULT_WIDTH if width is None else width
    from warp_ep.kernels import get_simd_kernels

    K = get_simd_kernels(width)
    L, S_ = K.lanes, K.simd
    model, N = batch.model, len(batch)
    n, S, E = model.n_dof, model.n_springs, batch.ep_q.shape[1]
    n_frames = steps // record_every + 1
    groups = -(-N // width)

    def lanes(values, dtype=L.lane, np_dtype=np.float32):
        return wp.array(to_lanes(values, width, np_dtype), dtype=dtype, device="cpu")

    m = sim.upload_model(model, "cpu", "float32")
    p = S_.LaneParams()
    p.joint_rot_identity = wp.array(
        np.array([np.allclose(r, np.eye(3), atol=0.0) for r in model.joint_rot], np.int32),
        dtype=wp.int32, device="cpu")
    p.stiffness, p.damping = lanes(batch.stiffness), lanes(batch.damping)
    p.ep_rest, p.ep_q = lanes(ep_rest), lanes(batch.ep_q)
    p.ramp_steps = lanes(batch.ramp_steps, L.ilane, np.int32)
    p.n_eps = lanes(batch.n_eps, L.ilane, np.int32)
    p.switch_tol = lanes(batch.switch_tol)
    p.spring_mode = {"muscle": 0, "joint": 1}[batch.spring_mode]
    p.dt, p.max_speed = wp.float32(dt), wp.float32(max_speed)
    p.fall_body = -1 if fall_body is None else model.dof_index(fall_body)
    p.fall_height = wp.float32(fall_height)
    c = lane_contact(K, ground, model, N)

    x = S_.LaneState()
    x.q, x.qd = lanes(batch.q_initial), lanes(batch.qd_initial)
    x.rest, x.ramp_from = lanes(rest0), lanes(rest0)
    x.ramp_to, x.target_q = lanes(rest0), lanes(batch.q_initial)
    x.ramp_len = lanes(np.ones(N))
    zeros_i = np.zeros(N, np.int32)
    x.ep_index, x.ramp_step = lanes(zeros_i, L.ilane, np.int32), lanes(zeros_i, L.ilane, np.int32)
    x.status = lanes(zeros_i, L.ilane, np.int32)
    start = np.full((N, E), -1, dtype=np.int32)
    start[:, 0] = 0
    x.ep_start_step = lanes(start, L.ilane, np.int32)
    x.step = wp.zeros(groups, dtype=wp.int32, device="cpu")

    r = S_.LaneRecorder()
    r.every, r.n_frames = int(record_every), int(n_frames)
    nan_frames = np.full((N, n_frames, n), np.nan)
    r.q, r.qd = lanes(nan_frames), lanes(nan_frames)
    r.rest = lanes(np.full((N, n_frames, S), np.nan))
    r.contact_force = lanes(np.full((N, n_frames, model.n_contacts), np.nan))

    s = _lane_scratch(K, groups, n)

    sim.launch(K.step.start, groups, [m, p, x, c, r], "cpu")
    chunk = launch_steps or steps
    done = 0
    while done < steps:
        k = min(chunk, steps - done)
        sim.launch(K.step.simulate, groups, [m, p, x, c, r, s, int(k)], "cpu")
        done += k
        if on_launch is not None:
            on_launch(k)

    q, qd = from_lanes(r.q.numpy(), N), from_lanes(r.qd.numpy(), N)
    rest = from_lanes(r.rest.numpy(), N)
    energy, hand = frame_outputs(batch, q, qd, rest)
    return {"q": q, "qd": qd, "hand": hand, "energy": energy,
            "contact_force": from_lanes(r.contact_force.numpy(), N),
            "status": from_lanes(x.status.numpy(), N), "qd_final": from_lanes(x.qd.numpy(), N),
            "ep_index": from_lanes(x.ep_index.numpy(), N),
            "ramp_step": from_lanes(x.ramp_step.numpy(), N),
            "ep_start_step": from_lanes(x.ep_start_step.numpy(), N)}


def lane_contact(K, ground, model, N: int):
    """The LaneContact struct of a :class:`warp_ep.batch.Ground` (None: no contact), with
    fresh anchors for N instances (as simulator.contact_params for the scalar kernel)."""
    wp, L = sim.warp(), K.lanes
    c = K.simd.LaneContact()
    c.enabled = 0 if ground is None else 1
    normal = np.array([0.0, 0.0, 1.0]) if ground is None else np.asarray(ground.normal, float)
    c.normal = L.vec3(*(normal / np.linalg.norm(normal)))
    values = (0.0,) * 6 if ground is None else (
        ground.offset, ground.stiffness, ground.damping, ground.friction,
        ground.tangential_stiffness, ground.tangential_damping)
    (c.offset, c.stiffness, c.damping, c.friction, c.tangential_stiffness,
     c.tangential_damping) = (wp.float32(v) for v in values)
    scale = np.ones(model.n_contacts) if ground is None else ground.sphere_scale(model)
    c.sphere_scale = wp.array(np.asarray(scale, np.float32), dtype=wp.float32, device="cpu")
    groups, n_c = -(-N // L.width), model.n_contacts
    c.anchor = wp.zeros((groups, n_c), dtype=L.lane3, device="cpu")
    c.anchored = wp.zeros((groups, n_c), dtype=L.ilane, device="cpu")
    c.normal_force = wp.zeros((groups, n_c), dtype=L.lane, device="cpu")
    return c


def frame_outputs(batch, q, qd, rest):
    """Energy (N, F) and hand position (N, F, 3) of recorded frames, by the scalar kernels'
    mechanical_energy and world_point (one source for both paths)."""
    wp, K = sim.warp(), sim.kernels("float32")
    model = batch.model
    N, F, n = q.shape
    S = model.n_springs
    rows = N * F
    q2, qd2 = q.reshape(rows, n), qd.reshape(rows, n)
    rest2 = rest.reshape(rows, S)
    stiff2 = np.repeat(batch.stiffness, F, axis=0)
    mode = {"muscle": 0, "joint": 1}[batch.spring_mode]
    m = sim.upload_model(model, "cpu", "float32")
    energy = np.empty(rows, np.float32)
    hand = np.empty((rows, 3), np.float32)
    chunk = min(rows, FRAME_CHUNK)
    s = sim.make_scratch("float32", chunk, n, "cpu")
    for lo in range(0, rows, chunk):
        hi = min(rows, lo + chunk)

        def arr(a):
            return sim.to_device(a[lo:hi].astype(np.float32), K.types.scalar, "cpu")

        e_dev = wp.zeros(hi - lo, dtype=K.types.scalar, device="cpu")
        h_dev = wp.zeros(hi - lo, dtype=K.types.vec3, device="cpu")
        sim.launch(K.step.frame_outputs, hi - lo,
                   [m, arr(q2), arr(qd2), arr(rest2), arr(stiff2), mode, s, e_dev, h_dev], "cpu")
        energy[lo:hi] = e_dev.numpy()
        hand[lo:hi] = h_dev.numpy()
    return energy.reshape(N, F), hand.reshape(N, F, 3)


def forward_dynamics_simd(model, q, qd, rest, stiffness, damping, *, spring_mode="muscle",
                          ground=None, width: int = DEFAULT_WIDTH) -> np.ndarray:
    """Joint accelerations (M, n) by the lane ABA: batch.forward_dynamics on the SIMD path
    (with ``ground``, anchors at the world origin, not moved)."""
    wp = sim.warp()
    from warp_ep.kernels import get_simd_kernels

    K = get_simd_kernels(width)
    L, S_ = K.lanes, K.simd
    q = np.atleast_2d(np.asarray(q, dtype=float))
    M, n = q.shape
    S = model.n_springs
    groups = -(-M // width)

    def lanes(values, shape):
        values = np.broadcast_to(np.asarray(values, dtype=float), shape)
        return wp.array(to_lanes(values, width), dtype=L.lane, device="cpu")

    p = S_.LaneParams()
    p.joint_rot_identity = wp.array(
        np.array([np.allclose(r, np.eye(3), atol=0.0) for r in model.joint_rot], np.int32),
        dtype=wp.int32, device="cpu")
    p.stiffness, p.damping = lanes(stiffness, (M, S)), lanes(damping, (M, S))
    p.spring_mode = {"muscle": 0, "joint": 1}[spring_mode]
    x = S_.LaneState()
    x.q, x.qd, x.rest = lanes(q, (M, n)), lanes(qd, (M, n)), lanes(rest, (M, S))
    s = _lane_scratch(K, groups, n)
    sim.launch(K.step.accelerations, groups,
               [sim.upload_model(model, "cpu", "float32"), p, x,
                lane_contact(K, ground, model, M), s], "cpu")
    return from_lanes(s.qdd.numpy(), M)


def _lane_scratch(K, groups: int, n: int):
    wp, L = sim.warp(), K.lanes
    s = K.simd.LaneScratch()
    for name, dtype in (("rot", L.lane33), ("pos", L.lane3), ("s_top", L.lane3),
                        ("s_bottom", L.lane3), ("vel_w", L.lane3), ("vel_v", L.lane3),
                        ("bias_w", L.lane3), ("bias_v", L.lane3),
                        ("art_inertia", L.lane_inertia), ("art_n", L.lane3), ("art_f", L.lane3),
                        ("u_top", L.lane3), ("u_bottom", L.lane3), ("d_inv", L.lane),
                        ("u", L.lane), ("acc_w", L.lane3), ("acc_v", L.lane3), ("f_n", L.lane3),
                        ("f_f", L.lane3), ("tau", L.lane), ("qdd", L.lane)):
        setattr(s, name, wp.zeros((groups, n), dtype=dtype, device="cpu"))
    return s
