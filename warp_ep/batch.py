"""Batches of instances and their simulation: per-instance parameters in, trajectories out.

A :class:`Batch` holds, for N instances of one model, the initial posture, the spring
parameters K and B, and an EP schedule (postures ``ep_q`` with ramp durations T). The
:func:`simulate` call runs the batch in a :class:`~warp_ep.scene.Scene` (ground, fall test,
objects): it turns EP postures into rest lengths, integrates every instance in Warp kernels
(the engine, :mod:`warp_ep.simd`: many steps per launch), and returns a :class:`Trajectory`.

On the CPU, Warp runs one launch on one thread, so ``workers > 1`` splits the batch into
contiguous chunks run by that many processes; results are identical to one process because
instances never interact.
"""

from __future__ import annotations

from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, field, replace
import multiprocessing

import numpy as np

from . import simulator as sim
from .errors import InputError
from .gait_rule import GaitRule
from .ground import Ground  # (also warp_ep.batch.Ground, as before it moved)
from .models import Model
from .scene import Scene
from .simd import forward_dynamics_simd, simulate_simd
from .trajectory import Trajectory, not_recorded

RUNNING, SETTLED, DIVERGED, FALLEN = 0, 1, 2, 3  # as in warp_ep.kernels.status
#: the Trajectory arrays with one entry per recorded frame; ``simulate(outputs=...)`` names
#: the ones a caller needs, the others come back with 0 frames (no device-to-host copy)
FRAME_OUTPUTS = ("q", "qd", "hand", "energy", "contact_force", "object_pose",
                 "object_velocity", "object_force", "hand_force", "table_force", "box_force")

#: "euler": semi-implicit Euler (the default); "rk4": classical RK4; "eulerdamp": semi-implicit
#: Euler with the springs' damping linearly implicit, (M + dt D) qdd = f (kernels/simd_step.py)
INTEGRATORS = ("euler", "rk4", "eulerdamp")
SPRING_MODES = {"muscle": 0, "joint": 1}
REST_MODES = ("hold", "kinematic")


@dataclass
class Batch:
    """N instances of one model. Shapes: n = dofs, S = springs, E = EPs per instance."""

    model: Model
    q_initial: np.ndarray  # (N, n)
    stiffness: np.ndarray  # (N, S) K, N/m (joint mode: N m/rad)
    damping: np.ndarray  # (N, S) B, N s/m (joint mode: N m s/rad)
    ep_q: np.ndarray  # (N, E, n) EP postures
    ramp_steps: np.ndarray  # (N, E) int, T of Eq. 8 in time steps
    n_eps: np.ndarray  # (N,) int, EPs used by each instance (<= E)
    switch_tol: np.ndarray  # (N,) rad
    qd_initial: np.ndarray  # (N, n)
    rest_mode: str = "hold"
    spring_mode: str = "muscle"
    labels: dict = field(default_factory=dict)  # per-instance extras kept with results
    # gait schedules (paper §III-B); the defaults switch on ||q - q_EP|| only, never cycle, push
    ep_hold_steps: np.ndarray | None = None  # (N, E) int: > 0 switch after this many steps
    cycle_start: np.ndarray | None = None  # (N,) int: EP after the last one, -1 = stop there
    push_contact: np.ndarray | None = None  # (N, E) int: contact sphere whose touchdown pushes
    push_spring: np.ndarray | None = None  # (N, E) int: spring lengthened by the push
    push_amount: np.ndarray | None = None  # (N,) m
    push_steps: np.ndarray | None = None  # (N,) int
    gait: "GaitRule | None" = None  # state-dependent walking EPs (warp_ep.gait_rule)

    def gait_arrays(self) -> dict:
        """The gait-schedule arrays with their defaults filled in."""
        N, E = self.ep_q.shape[:2]

        def get(value, shape, fill, dtype):
            if value is None:
                return np.full(shape, fill, dtype=dtype)
            return np.array(np.broadcast_to(np.asarray(value), shape), dtype=dtype)

        return {"ep_hold_steps": get(self.ep_hold_steps, (N, E), 0, np.int32),
                "cycle_start": get(self.cycle_start, (N,), -1, np.int32),
                "push_contact": get(self.push_contact, (N, E), -1, np.int32),
                "push_spring": get(self.push_spring, (N, E), -1, np.int32),
                "push_amount": get(self.push_amount, (N,), 0.0, float),
                "push_steps": get(self.push_steps, (N,), 0, np.int32)}

    def __len__(self) -> int:
        return int(self.q_initial.shape[0])

    @classmethod
    def build(cls, model: Model, ep_q, *, stiffness=None, damping=None, ramp_steps=200,
              q_initial=None, qd_initial=None, n_eps=None, switch_tol=0.05,
              rest_mode="hold", spring_mode="muscle", labels=None) -> "Batch":
        """Broadcast and validate per-instance inputs. ``ep_q`` is (N, n) for one EP or
        (N, E, n); K and B may be scalars, (S,) or (N, S); T a scalar, (N,) or (N, E)."""
        n, S = model.n_dof, model.n_springs
        ep = np.asarray(ep_q, dtype=float)
        if ep.ndim == 2:
            ep = ep[:, None, :]
        if ep.ndim != 3 or ep.shape[2] != n:
            raise InputError("ep_q", ep.shape, f"must have shape (N, n) or (N, E, n) with n={n}")
        N, E = ep.shape[:2]
        if N < 1:
            raise InputError("ep_q", ep.shape, "the batch is empty")
        K = _per_instance("stiffness", model.spring_stiffness if stiffness is None else stiffness,
                          (N, S))
        B = _per_instance("damping", model.spring_damping if damping is None else damping,
                          (N, S))
        T = np.asarray(ramp_steps)
        T = _per_instance("ramp_steps", T[:, None] if T.ndim == 1 else T, (N, E))
        q0 = _per_instance("q_initial", model.q_initial if q_initial is None else q_initial,
                           (N, n))
        qd0 = _per_instance("qd_initial", 0.0 if qd_initial is None else qd_initial, (N, n))
        counts = _per_instance("n_eps", E if n_eps is None else n_eps, (N,))
        tol = _per_instance("switch_tol", switch_tol, (N,))
        batch = cls(model, q0, K, B, ep, T.astype(np.int64), counts.astype(np.int64), tol, qd0,
                    rest_mode, spring_mode, dict(labels or {}))
        batch.validate()
        return batch

    def validate(self) -> None:
        """Raise :class:`InputError` naming the first bad field and instance."""
        checks = [("q_initial", self.q_initial), ("qd_initial", self.qd_initial),
                  ("ep_q", self.ep_q), ("stiffness", self.stiffness),
                  ("damping", self.damping), ("switch_tol", self.switch_tol)]
        for name, arr in checks:
            bad = ~np.isfinite(arr)
            if bad.any():
                idx = np.argwhere(bad)[0]
                raise InputError(f"{name}[{', '.join(map(str, idx))}]", arr[tuple(idx)],
                                 "must be finite")
        for name, arr, low in (("stiffness", self.stiffness, 0.0), ("damping", self.damping, 0.0)):
            if (arr < low).any():
                idx = np.argwhere(arr < low)[0]
                raise InputError(f"{name}[{', '.join(map(str, idx))}]", arr[tuple(idx)],
                                 "must be >= 0")
        if self.rest_mode == "hold" and (self.stiffness <= 0).any():
            idx = np.argwhere(self.stiffness <= 0)[0]
            raise InputError(f"stiffness[{', '.join(map(str, idx))}]",
                             self.stiffness[tuple(idx)],
                             "must be > 0 to hold a posture against gravity (rest_mode='hold')")
        if (self.ramp_steps < 1).any():
            idx = np.argwhere(self.ramp_steps < 1)[0]
            raise InputError(f"ramp_steps[{', '.join(map(str, idx))}]",
                             self.ramp_steps[tuple(idx)], "T must be at least one time step")
        E = self.ep_q.shape[1]
        if ((self.n_eps < 1) | (self.n_eps > E)).any():
            i = int(np.argwhere((self.n_eps < 1) | (self.n_eps > E))[0, 0])
            raise InputError(f"n_eps[{i}]", self.n_eps[i], f"must be between 1 and {E}")
        if (self.switch_tol <= 0).any():
            i = int(np.argwhere(self.switch_tol <= 0)[0, 0])
            raise InputError(f"switch_tol[{i}]", self.switch_tol[i], "must be > 0")
        if self.rest_mode not in REST_MODES:
            raise InputError("rest_mode", self.rest_mode, f"must be one of {list(REST_MODES)}")
        if self.spring_mode not in SPRING_MODES:
            raise InputError("spring_mode", self.spring_mode,
                             f"must be one of {list(SPRING_MODES)}")
        if self.gait is not None:
            self.gait.validate(*self.ep_q.shape[:2])

    def select(self, index) -> "Batch":
        """The sub-batch of the given instance indices or slice."""
        def take(a):
            return a[index]
        gait = {k: (None if getattr(self, k) is None else take(v))
                for k, v in self.gait_arrays().items()}
        rule = None if self.gait is None else self.gait.select(index)
        return replace(self, **gait, gait=rule, q_initial=take(self.q_initial),
                       stiffness=take(self.stiffness),
                       damping=take(self.damping), ep_q=take(self.ep_q),
                       ramp_steps=take(self.ramp_steps), n_eps=take(self.n_eps),
                       switch_tol=take(self.switch_tol), qd_initial=take(self.qd_initial),
                       labels={k: np.asarray(v)[index] for k, v in self.labels.items()})


def _per_instance(name: str, value, shape: tuple) -> np.ndarray:
    arr = np.asarray(value, dtype=float)
    try:
        return np.array(np.broadcast_to(arr, shape))
    except ValueError:
        raise InputError(name, arr.shape if arr.ndim else value,
                         f"cannot be broadcast to shape {shape}") from None


# ---- rest lengths ------------------------------------------------------------------------------
def rest_lengths(model: Model, q: np.ndarray, stiffness: np.ndarray, *, mode: str = "hold",
                 spring_mode: str = "muscle", device: str = "cpu",
                 precision: str = "float64") -> np.ndarray:
    """Rest lengths (M, S) that make postures q (M, n) an EP: the spring lengths there
    ("kinematic", paper §II-C), or the lengths that also hold q against gravity ("hold")."""
    q = np.asarray(q, dtype=float).reshape(-1, model.n_dof)
    S = model.n_springs
    if mode == "kinematic":
        if spring_mode == "joint":
            return q[:, model.spring_dof].copy()
        return sim.postures_kernel_call(model, "spring_lengths", q, device=device,
                                        precision=precision, out_shape=lambda r: (r, S))
    stiffness = np.broadcast_to(np.asarray(stiffness, dtype=float), (q.shape[0], S))
    if q.shape[0] > 1 and (q == q[0]).all() and (stiffness == stiffness[0]).all():
        # one row repeated (every instance starting from the same posture and stiffness): on
        # any device, solve it once (rows are independent: the same bits)
        one = rest_lengths(model, q[:1], stiffness[:1], mode=mode, spring_mode=spring_mode,
                           device=device, precision=precision)
        return np.repeat(one, q.shape[0], axis=0)
    inverse = None
    if device == "cpu" and q.shape[0] > 1:
        # on the CPU each row costs ~13 us (the statics kernel, one core), and a batch often
        # repeats its rows (every instance starts from the same posture; a K x B x target grid
        # has one EP per target and K): solve each distinct (posture, stiffness) row once.
        # Rows are independent, so the result is the same bit for bit. (On CUDA the kernel is
        # cheaper than finding the distinct rows.)
        rows = np.ascontiguousarray(np.concatenate([q, stiffness], axis=1))
        _, first, inverse = np.unique(rows.view(np.dtype((np.void, rows.dtype.itemsize
                                                              * rows.shape[1]))).ravel(),
                                      return_index=True, return_inverse=True)
        q, stiffness = q[first], stiffness[first]
    K = sim.kernels(precision)
    k_dev = sim.to_device(stiffness, K.types.scalar, device)
    rest = sim.postures_kernel_call(model, "hold_rest_lengths", q, device=device,
                                    precision=precision,
                                    extra=(k_dev, SPRING_MODES[spring_mode]),
                                    out_shape=lambda r: (r, S))
    return rest if inverse is None else rest[inverse.ravel()]


# ---- simulation --------------------------------------------------------------------------------
def simulate(batch: Batch, scene: Scene | None = None, *, duration: float = 1.0,
             dt: float = 1e-3, integrator: str = "euler", record_every: int = 10,
             device: str = "cpu", precision: str = "float32", workers: int = 1,
             max_speed: float = 1e3, settle_speed: float = 1e-2, progress: bool = False,
             launch_steps: int | None = None, outputs=None) -> Trajectory:
    """Integrate every instance of ``batch`` in ``scene`` for ``duration`` seconds (dt s per
    step, a frame recorded every ``record_every`` steps); see module docstring.

    ``scene``: a :class:`warp_ep.scene.Scene`, the ground the contact spheres touch, the fall
    test (instances flagged FALLEN), the free cylinder and its table, and the solid boxes;
    None: ``Scene()``, free space without a fall test.

    The engine (:mod:`warp_ep.simd`, kernels/simd*.py) runs 8 float32 instances per thread in
    SIMD lanes on the CPU, one per thread on CUDA, and float64 at one lane per thread.

    ``outputs``: the per-frame arrays to return (names from FRAME_OUTPUTS; None: all). The rest
    come back with 0 frames, shape (N, 0, ...): a sweep that scores the hand path alone skips
    copying q and qd (two thirds of a humanoid recorder) off the device."""
    _check_run_options(duration, dt, integrator, record_every, device, precision, workers,
                       max_speed)
    outputs = check_outputs(outputs)
    scene = check_scene(scene, batch)
    if workers > 1 and device == "cpu" and len(batch) > 1:
        return _simulate_parallel(batch, scene, workers, duration=duration, dt=dt,
                                  integrator=integrator, record_every=record_every,
                                  precision=precision, max_speed=max_speed,
                                  settle_speed=settle_speed, outputs=outputs)
    return _simulate_one(batch, scene, duration=duration, dt=dt, integrator=integrator,
                         record_every=record_every, device=device, precision=precision,
                         max_speed=max_speed, settle_speed=settle_speed, progress=progress,
                         launch_steps=launch_steps, outputs=outputs)


def check_scene(scene, batch: Batch) -> Scene:
    """``scene`` validated for ``batch`` (None: the empty scene)."""
    if scene is None:
        return Scene()
    if not isinstance(scene, Scene):
        raise InputError("scene", type(scene).__name__,
                         "must be a warp_ep.Scene (e.g. Scene(ground=Ground())) or None")
    scene.validate(batch.model, len(batch))
    return scene


def check_outputs(outputs) -> frozenset:
    """The set of FRAME_OUTPUTS names in ``outputs`` (None: all of them)."""
    if outputs is None:
        return frozenset(FRAME_OUTPUTS)
    names = (outputs,) if isinstance(outputs, str) else tuple(outputs)
    for name in names:
        if name not in FRAME_OUTPUTS:
            raise InputError("outputs", name, f"must be among {list(FRAME_OUTPUTS)}")
    return frozenset(names)


def _check_run_options(duration, dt, integrator, record_every, device, precision, workers,
                       max_speed) -> None:
    if not (np.isfinite(dt) and dt > 0):
        raise InputError("dt", dt, "must be a positive number of seconds")
    if not (np.isfinite(duration) and duration > 0):
        raise InputError("duration", duration, "must be a positive number of seconds")
    if integrator not in INTEGRATORS:
        raise InputError("integrator", integrator, f"must be one of {list(INTEGRATORS)}")
    if not (isinstance(record_every, (int, np.integer)) and record_every >= 1):
        raise InputError("record_every", record_every, "must be an integer >= 1")
    if not (isinstance(workers, (int, np.integer)) and workers >= 1):
        raise InputError("workers", workers, "must be an integer >= 1")
    if not max_speed > 0:
        raise InputError("max_speed", max_speed, "must be > 0")
    sim.check_precision(precision)
    sim.check_device(device)


#: m, the floating origin's step along a planar base's forward slide (kernels/simd_step.py)
RECENTRE_SPAN = 1.0


def floating_origin_slide(model) -> int:
    """The coordinate the step kernel keeps near 0 by moving the world origin (kernels/simd_step.py):
    a slide joint on the world whose axis, in the world, is horizontal (the planar humanoid's
    ``base_x``); -1 if the model has none. Along such a slide the dynamics are invariant (flat
    ground, gravity normal to it), so only float32 round-off changes."""
    from .models.model import PRISMATIC

    for j in range(model.n_dof):
        if model.parent[j] != -1 or model.joint_type[j] != PRISMATIC or j in model.spring_dof:
            continue  # (a spring on the slide pulls from a world point: not invariant)
        axis = model.joint_rot[j] @ model.joint_axis[j]
        if abs(axis[2]) < 1e-12 and np.allclose(model.joint_rot[j], np.eye(3)):
            return j
    return -1


def _simulate_one(batch: Batch, scene: Scene, *, duration, dt, integrator, record_every,
                  device, precision, max_speed, settle_speed, progress, launch_steps,
                  outputs=frozenset(FRAME_OUTPUTS)) -> Trajectory:
    """One process: rest lengths of the EPs, then the engine (warp_ep/simd.py); statuses."""
    from .boxes import BoxContactLaw, check_start_clear, instance_boxes

    model, N = batch.model, len(batch)
    n, S, E = model.n_dof, model.n_springs, batch.ep_q.shape[1]
    steps = int(round(duration / dt))
    n_frames = steps // record_every + 1
    spring_mode = batch.spring_mode
    check_start_clear(model, batch.q_initial, instance_boxes(scene.boxes, N),
                      scene.box_contact or BoxContactLaw())

    # EP postures -> rest lengths; the initial rest lengths hold (or match) the start posture.
    ep_stiffness = batch.stiffness if E == 1 else np.repeat(batch.stiffness, E, axis=0)
    ep_rest = rest_lengths(model, batch.ep_q.reshape(N * E, n), ep_stiffness,
                           mode=batch.rest_mode, spring_mode=spring_mode, device=device,
                           precision=precision).reshape(N, E, S)
    rest0 = rest_lengths(model, batch.q_initial, batch.stiffness, mode=batch.rest_mode,
                         spring_mode=spring_mode, device=device, precision=precision)
    # One launch runs many steps; several launches only to show progress on long runs.
    chunk = launch_steps or (steps if not progress else max(1, min(steps, 250)))
    bar = _progress_bar(steps, progress, f"simulate {N} x {model.name}")
    fall = scene.fall
    try:
        out = simulate_simd(batch, ep_rest, rest0, steps=steps, dt=dt,
                            record_every=record_every, max_speed=max_speed, launch_steps=chunk,
                            ground=scene.ground, fall_body=None if fall is None else fall.body,
                            fall_height=0.0 if fall is None else fall.height,
                            cylinder=scene.cylinder, table=scene.table,
                            hand_contact=scene.hand_contact, boxes=scene.boxes,
                            box_contact=scene.box_contact,
                            on_launch=None if bar is None else bar.update, device=device,
                            precision=precision, integrator=integrator, outputs=outputs)
    finally:
        if bar is not None:
            bar.close()
    status = out["status"].astype(np.int8)
    ramp_done = (out["ep_index"] == batch.n_eps - 1) & \
        (out["ramp_step"] >= batch.ramp_steps[np.arange(N), batch.n_eps - 1])
    settled = (status == RUNNING) & ramp_done & \
        (np.abs(out["qd_final"]).max(axis=1) < settle_speed)
    status[settled] = SETTLED

    def scene_frames(name, *shape):  # the cylinder's and boxes' frames (NaN in runs without)
        if name in out:
            shape = out[name].shape[2:]
            if name in outputs:
                return out[name]
        if name not in outputs:
            return not_recorded(N, *shape, dtype=np.dtype(precision))
        return np.full((N, n_frames, *shape), np.nan, dtype=np.dtype(precision))

    return Trajectory(
        model_name=model.name, dt=dt, record_every=int(record_every),
        t=np.arange(n_frames) * dt * record_every, q=out["q"], qd=out["qd"], hand=out["hand"],
        energy=out["energy"], contact_force=out["contact_force"],
        object_pose=scene_frames("object_pose", 7),
        object_velocity=scene_frames("object_velocity", 6),
        object_force=scene_frames("object_force", 0), hand_force=scene_frames("hand_force", 3),
        table_force=scene_frames("table_force"), box_force=scene_frames("box_force", 0),
        status=status,
        ep_start_step=out["ep_start_step"], ep_rest_length=ep_rest, initial_rest_length=rest0,
        precision=precision, device=device, integrator=integrator)


def _progress_bar(total: int, enabled: bool, desc: str):
    if not enabled:
        return None
    from tqdm.auto import tqdm

    return tqdm(total=total, desc=desc, unit="step", leave=False)


def _simulate_chunk(args):
    batch, scene, kwargs = args
    return _simulate_one(batch, scene, device="cpu", progress=False, launch_steps=None,
                         **kwargs)


def _simulate_parallel(batch: Batch, scene: Scene, workers: int, **kwargs) -> Trajectory:
    """Split the batch over ``workers`` processes (CPU), then join the results in order. Each
    process gets its instances and their part of the scene (pickled)."""
    N = len(batch)
    workers = min(workers, N)
    bounds = np.linspace(0, N, workers + 1).astype(int)
    parts = []
    for k in range(workers):
        part = slice(bounds[k], bounds[k + 1])
        parts.append((batch.select(part), scene.select(part, N), kwargs))
    ctx = multiprocessing.get_context("spawn")
    with ProcessPoolExecutor(max_workers=workers, mp_context=ctx) as pool:
        results = list(pool.map(_simulate_chunk, parts))
    return Trajectory.concatenate(results)



def forward_dynamics(model: Model, q, qd, rest, stiffness, damping, *, spring_mode="muscle",
                     device: str = "cpu", precision: str = "float64",
                     ground: Ground | None = None, integrator: str = "euler",
                     dt: float = 1e-3) -> np.ndarray:
    """Joint accelerations (M, n) of the states (q, qd) (M, n) with spring rest lengths, K and B
    (M, S): paper Eq. 7 solved by the engine's ABA (the lane kernels that simulate runs, at the
    width of ``device`` and ``precision``), without a time step. With ``ground`` the contact
    spheres touch it (stiction anchors at the world origin, not moved). ``integrator``
    "eulerdamp": the accelerations its step of ``dt`` takes, (M + dt D)^-1 f."""
    if spring_mode not in SPRING_MODES:
        raise InputError("spring_mode", spring_mode, f"must be one of {list(SPRING_MODES)}")
    if integrator not in INTEGRATORS:
        raise InputError("integrator", integrator, f"must be one of {list(INTEGRATORS)}")
    if not (np.isfinite(dt) and dt > 0):
        raise InputError("dt", dt, "must be a positive number of seconds")
    sim.check_precision(precision)
    sim.check_device(device)
    return forward_dynamics_simd(model, q, qd, rest, stiffness, damping, spring_mode=spring_mode,
                                 ground=ground, device=device, precision=precision,
                                 integrator=integrator, dt=dt)
