"""Motor planning, batched (paper §II-A): from Cartesian targets to joint-space EPs.

* :func:`torres_zipser` -- the distance-gradient descent of Eq. 1-2 and the path it traces
  (Fig. 2 left);
* :func:`minimum_energy_posture` -- the posture of least potential energy with the hand on the
  target, Eq. 3, by an augmented Lagrangian with joint limits (Fig. 2 right);
* :func:`choose_via_point` -- a via point clear of a box obstacle (the desk of Fig. 6);
* :func:`plan_reach` -- the EP schedule of a reach: one EP, or a via-point EP then the target's.

Every function takes N targets at once and solves them in one Warp launch. Targets of planar
models may be given in the task plane (N, 2); they are embedded into 3-D world points.
An unreachable target is never clamped: its result has ``reachable = False`` and the distance
still left (``residual``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import simulator as sim
from .errors import InputError
from .models import Model, kinematics


@dataclass
class PlanResult:
    """Per-instance planning result: final postures (N, n), the hand's remaining distance to
    the target (N,) in m, reachability (N,), potential energy M g h (N,) in J, and the recorded
    postures (N, K+1, n) of the iterations (Fig. 2)."""

    q: np.ndarray
    residual: np.ndarray
    reachable: np.ndarray
    potential: np.ndarray
    path: np.ndarray
    targets: np.ndarray

    def hand_path(self, model: Model) -> np.ndarray:
        """End-effector positions (N, K+1, 3) along the recorded path."""
        return kinematics.end_effector(model, self.path)


def targets_to_world(model: Model, targets, field: str = "targets") -> np.ndarray:
    """(N, 2) plane targets of planar models or (N, 3) world targets -> (N, 3) world points."""
    arr = np.atleast_2d(np.asarray(targets, dtype=float))
    if arr.ndim != 2 or arr.shape[1] not in (2, 3):
        raise InputError(field, arr.shape, "targets must have shape (N, 2) or (N, 3)")
    bad = ~np.isfinite(arr)
    if bad.any():
        i, j = np.argwhere(bad)[0]
        raise InputError(f"{field}[{i}, {j}]", arr[i, j], "target coordinates must be finite")
    if arr.shape[1] == 3:
        return arr.copy()
    if model.planar_axes is None:
        raise InputError(field, arr.shape, f"model {model.name!r} is not planar; give 3-D targets")
    world = np.zeros((arr.shape[0], 3))
    world[:, list(model.planar_axes)] = arr
    return world


def _start_postures(model: Model, q_start, N: int) -> np.ndarray:
    q = model.q_initial if q_start is None else q_start
    q = np.array(np.broadcast_to(np.asarray(q, dtype=float), (N, model.n_dof)))
    if not np.all(np.isfinite(q)):
        raise InputError("q_start", q_start, "start postures must be finite")
    return q


def planned_joints(model: Model) -> np.ndarray:
    """1 for each joint the planner moves, else 0: the joints on the chain from the base to the
    end effector, less those named in ``model.meta["hand_dofs"]`` (the humanoid's fingers: the
    hand shape is a separate EP, paper §III-C). Joints off that chain cannot move the hand, and
    letting Eq. 3 lower their own weight (the other arm sagging to its limits) is not the task."""
    hand = set(model.meta.get("hand_dofs", ()))
    mask = np.zeros(model.n_dof, dtype=np.int32)
    b = model.end_effector_body
    while b >= 0:
        mask[b] = model.body_names[b] not in hand
        b = model.parent[b]
    return mask


def _plan_buffers(model: Model, N: int, iters: int, q: np.ndarray, targets: np.ndarray,
                  device: str, precision: str):
    sim.check_device(device)
    wp, K = sim.warp(), sim.kernels(precision)
    T, n = K.types, model.n_dof
    w = K.planning.PlanWork()  # per-instance arrays in the device's layout (simulator.py)
    w.q_trial = sim.instance_zeros((N, n), T.scalar, device)
    w.grad = sim.instance_zeros((N, n), T.scalar, device)
    w.step = sim.instance_zeros((N, n), T.scalar, device)
    w.jac = sim.instance_zeros((N, 3, n), T.scalar, device)
    w.hess = sim.instance_zeros((N, n, n), T.scalar, device)
    w.active = sim.instance_zeros((N, n), wp.int32, device)
    return dict(
        m=sim.upload_model(model, device, precision),
        s=sim.make_scratch(precision, N, n, device), w=w,
        q=sim.instance_array(q, T.scalar, device),
        target=sim.to_device(targets, T.vec3, device),
        planned=wp.array(planned_joints(model), dtype=wp.int32, device=device),
        path=sim.instance_zeros((N, iters + 1, n), T.scalar, device),
        residual=wp.zeros(N, dtype=T.scalar, device=device),
        scalar=T.scalar,
    )


def torres_zipser(model: Model, targets, q_start=None, *, beta: float = 0.02,
                  tol: float = 1e-4, max_iters: int = 2000, reach_tol: float = 1e-3,
                  device: str = "cpu", precision: str = "float64") -> PlanResult:
    """Eq. 2, ``dq = beta J^T (x_D - f(q)) / ||x_D - f(q)||``, from ``q_start``."""
    world = targets_to_world(model, targets)
    N = world.shape[0]
    if not beta > 0:
        raise InputError("beta", beta, "the gradient step scale must be > 0")
    wp = sim.warp()
    buf = _plan_buffers(model, N, max_iters, _start_postures(model, q_start, N), world,
                        device, precision)
    n_iters = wp.zeros(N, dtype=wp.int32, device=device)
    K = sim.kernels(precision)
    sim.launch(K.planning.torres_zipser, N,
               [buf["m"], buf["target"], buf["planned"], buf["scalar"](beta), buf["scalar"](tol), buf["s"],
                buf["w"], buf["q"], buf["path"], n_iters, buf["residual"]], device)
    q = sim.to_numpy(buf["q"])
    residual = buf["residual"].numpy().astype(float)
    return PlanResult(q=q, residual=residual, reachable=residual <= reach_tol,
                      potential=kinematics.potential_energy(model, q),
                      path=sim.to_numpy(buf["path"]), targets=world)


def minimum_energy_posture(model: Model, targets, q_start=None, *, rho: float = 1e4,
                           mu: float = 1.0, outer_iters: int = 30, inner_iters: int = 40,
                           reach_tol: float = 1e-3, warm_start: str = "torres_zipser",
                           device: str = "cpu", precision: str = "float64") -> PlanResult:
    """Eq. 3: minimise ``M g h(q)`` subject to ``f(q) = x_D`` and the joint limits.

    ``warm_start="torres_zipser"`` first runs Eq. 2 (as the paper does: the energy steps start
    from the gradient's end posture); ``"none"`` starts from ``q_start`` directly.
    """
    world = targets_to_world(model, targets)
    N = world.shape[0]
    for name, value in (("rho", rho), ("mu", mu)):
        if not (np.isfinite(value) and value > 0):
            raise InputError(name, value, "must be a positive number")
    q0 = _start_postures(model, q_start, N)
    if warm_start == "torres_zipser":
        q0 = torres_zipser(model, world, q0, device=device, precision=precision).q
    elif warm_start != "none":
        raise InputError("warm_start", warm_start, "must be 'torres_zipser' or 'none'")
    buf = _plan_buffers(model, N, outer_iters, q0, world, device, precision)
    wp, K = sim.warp(), sim.kernels(precision)
    energy = wp.zeros(N, dtype=buf["scalar"], device=device)
    sim.launch(K.planning.energy_min, N,
               [buf["m"], buf["target"], buf["planned"], buf["scalar"](rho), buf["scalar"](mu),
                int(inner_iters), buf["s"], buf["w"], buf["q"], buf["path"], buf["residual"],
                energy], device)
    residual = buf["residual"].numpy().astype(float)
    return PlanResult(q=sim.to_numpy(buf["q"]), residual=residual,
                      reachable=residual <= reach_tol, potential=energy.numpy().astype(float),
                      path=sim.to_numpy(buf["path"]), targets=world)


# ---- obstacles and via points ---------------------------------------------------------------
@dataclass(frozen=True)
class Box:
    """An axis-aligned box obstacle (e.g. the desk of Fig. 6): centre and full size, m."""

    center: tuple[float, float, float]
    size: tuple[float, float, float]

    def __post_init__(self):
        if len(self.center) != 3 or len(self.size) != 3 or min(self.size) <= 0:
            raise InputError("box", (self.center, self.size),
                             "a box needs a 3-D centre and three positive sizes")

    def as_dict(self) -> dict:
        return {"kind": "box", "center": list(self.center), "size": list(self.size)}


def _segment_hits_box(a: np.ndarray, b: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """Slab test: does the segment a->b (..., 3) pass through the box [lo, hi]?"""
    d = b - a
    t0 = np.zeros(a.shape[:-1])
    t1 = np.ones(a.shape[:-1])
    for k in range(3):
        with np.errstate(divide="ignore", invalid="ignore"):
            ta = (lo[..., k] - a[..., k]) / d[..., k]
            tb = (hi[..., k] - a[..., k]) / d[..., k]
        parallel = np.abs(d[..., k]) < 1e-12
        inside = (a[..., k] >= lo[..., k]) & (a[..., k] <= hi[..., k])
        near = np.where(parallel, np.where(inside, 0.0, np.inf), np.minimum(ta, tb))
        far = np.where(parallel, np.where(inside, 1.0, -np.inf), np.maximum(ta, tb))
        t0 = np.maximum(t0, near)
        t1 = np.minimum(t1, far)
    return t0 <= t1


def choose_via_point(start: np.ndarray, target: np.ndarray, box: Box, clearance: float = 0.05,
                     plane_axes=(0, 2)) -> tuple[np.ndarray, np.ndarray]:
    """Via points (N, 3) and whether each reach needs one (N,), for hand paths start -> target.

    If the straight path meets the box grown by ``clearance``, the via point is the corner of the
    grown box (in the task plane) that gives the shortest clear two-segment path; otherwise the
    via point is the target itself and ``needs_via`` is False (paper §III-A: the via point is
    chosen beyond a certain distance from the obstacle).
    """
    if not clearance > 0:
        raise InputError("clearance", clearance, "must be > 0 m")
    start, target = np.atleast_2d(start), np.atleast_2d(target)
    center, half = np.asarray(box.center, float), np.asarray(box.size, float) / 2
    lo, hi = center - half - clearance * 0.999, center + half + clearance * 0.999
    needs = _segment_hits_box(start, target, lo, hi)
    # legs through a corner of the grown box must keep half the clearance, or less where the
    # start or the target itself is closer to the box than that
    def box_distance(p):
        return np.linalg.norm(np.maximum(np.abs(p - center) - half, 0.0), axis=1)

    margin = np.minimum(clearance / 2, 0.9 * np.minimum(box_distance(start),
                                                        box_distance(target)))[:, None]
    clear_lo, clear_hi = center - half - margin, center + half + margin
    ax, az = plane_axes
    best = target.copy()
    best_len = np.full(start.shape[0], np.inf)
    for sx in (-1, 1):
        for sz in (-1, 1):
            corner = np.broadcast_to(center, start.shape).copy()
            corner[:, ax] += sx * (half[ax] + clearance)
            corner[:, az] += sz * (half[az] + clearance)
            corner[:, [k for k in range(3) if k not in plane_axes]] = \
                start[:, [k for k in range(3) if k not in plane_axes]]
            clear = ~_segment_hits_box(start, corner, clear_lo, clear_hi) & \
                ~_segment_hits_box(corner, target, clear_lo, clear_hi)
            length = np.linalg.norm(corner - start, axis=1) + np.linalg.norm(target - corner,
                                                                             axis=1)
            better = needs & clear & (length < best_len)
            best[better] = corner[better]
            best_len[better] = length[better]
    blocked = needs & ~np.isfinite(best_len)
    if blocked.any():
        i = int(np.flatnonzero(blocked)[0])
        raise InputError(f"targets[{i}]", target[i].tolist(),
                         "no via point around the obstacle gives a clear path")
    return best, needs


@dataclass
class ReachPlan:
    """EP schedule of a batch of reaches: ``ep_q`` (N, E, n), ``n_eps`` (N,), the hand points
    each EP was planned for (N, E, 3), and the per-EP planning results."""

    ep_q: np.ndarray
    n_eps: np.ndarray
    ep_points: np.ndarray
    targets: np.ndarray
    reachable: np.ndarray
    residual: np.ndarray
    needs_via: np.ndarray


def plan_reach(model: Model, targets, q_start=None, *, obstacle: Box | None = None,
               clearance: float = 0.05, device: str = "cpu", precision: str = "float64",
               **solver) -> ReachPlan:
    """Plan the EPs of N reaches: the minimum-energy posture at each target, preceded by a
    via-point EP where the straight hand path would cross ``obstacle``."""
    world = targets_to_world(model, targets)
    N = world.shape[0]
    q0 = _start_postures(model, q_start, N)
    final = minimum_energy_posture(model, world, q0, device=device, precision=precision,
                                   **solver)
    if obstacle is None:
        return ReachPlan(final.q[:, None, :], np.ones(N, dtype=np.int64), world[:, None, :],
                         world, final.reachable, final.residual, np.zeros(N, dtype=bool))
    start_hand = kinematics.end_effector(model, q0)
    axes = model.planar_axes or (0, 2)
    via, needs = choose_via_point(start_hand, world, obstacle, clearance, axes)
    via_plan = minimum_energy_posture(model, via, q0, device=device, precision=precision,
                                      **solver)
    ep_q = np.stack([np.where(needs[:, None], via_plan.q, final.q), final.q], axis=1)
    points = np.stack([via, world], axis=1)
    reachable = final.reachable & (via_plan.reachable | ~needs)
    residual = np.maximum(final.residual, np.where(needs, via_plan.residual, 0.0))
    return ReachPlan(ep_q, np.where(needs, 2, 1).astype(np.int64), points, world, reachable,
                     residual, needs)
