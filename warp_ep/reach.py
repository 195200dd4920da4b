"""Reaching, end to end: targets -> planned EPs -> simulated batch -> scores.

:func:`run_reach` is what ``warp-ep reach`` and the sweep's ``reach`` task call. All inputs are
validated before planning or simulating starts, and unreachable targets are reported per
instance: by default they stop the run with an error listing them; with
``skip_unreachable=True`` those instances are simulated towards the planner's closest posture
and flagged ``reachable = False``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import plan as planning
from . import simulator as sim
from .batch import Batch, simulate
from .boxes import SolidBox, instance_boxes
from .errors import InputError
from .models import Model, get_model
from .scene import Scene
from .scores import score_reach
from .trajectory import Trajectory

DEFAULT_TARGETS = np.array([  # (x, z) of the task plane, m from the shoulder: an arc in front
    [0.35, -0.35], [0.45, -0.25], [0.50, -0.10], [0.50, 0.05],
    [0.40, -0.45], [0.55, -0.20], [0.42, 0.00], [0.30, -0.20],
])


@dataclass
class ReachRun:
    """Everything one batch of reaches produced."""

    model: Model
    batch: Batch
    plan: planning.ReachPlan
    trajectory: Trajectory
    scores: dict
    options: dict


def run_reach(model: Model | str = "arm3", targets=None, *, stiffness=None, damping=None,
              ramp_steps=600, q_start=None, obstacle: planning.Box | None = None,
              clearance: float = 0.05, duration: float = 1.5, dt: float = 1e-3,
              integrator: str = "euler", record_every: int = 5, rest_mode: str = "hold",
              spring_mode: str = "muscle", switch_tol: float = 0.05, device: str = "cpu",
              precision: str = "float32", workers: int = 1, skip_unreachable: bool = False,
              progress: bool = False, boxes=None, obstacle_contact: bool = False,
              obstacle_friction: float = 0.8, box_contact=None) -> ReachRun:
    """Plan and simulate N reaches; per-instance K, B (N, S), T (N,) and targets (N, 2|3).

    ``obstacle`` is planned around (a via point); with ``obstacle_contact`` it is also solid in
    the simulation (a :class:`warp_ep.boxes.SolidBox` of friction ``obstacle_friction``), so
    the body cannot pass through it. ``boxes`` are further solid boxes (the forms of
    :func:`warp_ep.boxes.instance_boxes`) that the planner does not know about; ``box_contact``
    their contact law (:class:`warp_ep.boxes.BoxContactLaw`)."""
    sim.check_device(device)
    sim.check_precision(precision)
    if isinstance(model, str):
        model = get_model(model)
    targets = DEFAULT_TARGETS if targets is None else targets
    world = planning.targets_to_world(model, targets)
    N = world.shape[0]
    solid = instance_boxes(boxes, N)
    if obstacle_contact:
        if obstacle is None:
            raise InputError("obstacle_contact", True, "needs an obstacle")
        if not (np.isfinite(obstacle_friction) and obstacle_friction >= 0):
            raise InputError("obstacle_friction", obstacle_friction, "must be finite and >= 0")
        wall = SolidBox.from_obstacle(obstacle, obstacle_friction)
        solid = [group + (wall,) for group in solid]
    solid = solid if any(solid) else None
    # Validate the per-instance parameters before the (longer) planning step.
    Batch.build(model, np.broadcast_to(model.q_initial, (N, model.n_dof)), stiffness=stiffness,
                damping=damping, ramp_steps=ramp_steps, q_initial=q_start,
                rest_mode=rest_mode, spring_mode=spring_mode, switch_tol=switch_tol)
    schedule = planning.plan_reach(model, world, q_start, obstacle=obstacle,
                                   clearance=clearance, device=device)
    if not skip_unreachable and not schedule.reachable.all():
        bad = np.flatnonzero(~schedule.reachable)
        listing = ", ".join(f"{i}: {np.round(world[i], 3).tolist()} (misses by "
                            f"{schedule.residual[i] * 100:.1f} cm)" for i in bad[:5])
        raise InputError("targets", f"{len(bad)} of {N}",
                         f"unreachable within the joint limits of {model.name!r}: {listing}"
                         f"{' ...' if len(bad) > 5 else ''}; pass skip_unreachable to run anyway")
    batch = Batch.build(model, schedule.ep_q, stiffness=stiffness, damping=damping,
                        ramp_steps=ramp_steps, q_initial=q_start, n_eps=schedule.n_eps,
                        rest_mode=rest_mode, spring_mode=spring_mode, switch_tol=switch_tol,
                        labels={"target": world, "reachable": schedule.reachable})
    traj = simulate(batch, Scene(boxes=solid, box_contact=box_contact), duration=duration,
                    dt=dt, integrator=integrator, record_every=record_every, device=device,
                    precision=precision, workers=workers, progress=progress)
    axes = list(model.planar_axes) if model.planar_axes else [0, 1, 2]
    scores = score_reach(traj.t, traj.hand[:, :, axes].astype(float), world[:, axes])
    scores["status"] = traj.status
    scores["reachable"] = schedule.reachable
    options = dict(duration=duration, dt=dt, integrator=integrator, record_every=record_every,
                   rest_mode=rest_mode, spring_mode=spring_mode, switch_tol=switch_tol,
                   device=device, precision=precision, workers=workers, clearance=clearance,
                   obstacle=obstacle.as_dict() if obstacle else None,
                   obstacle_contact=bool(obstacle_contact),
                   solid_boxes=None if solid is None else [[b.as_dict() for b in g]
                                                           for g in solid])
    return ReachRun(model, batch, schedule, traj, scores, options)

