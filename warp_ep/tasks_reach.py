"""Sweep tasks ``reach`` and ``via-reach``: the 3-DOF arm reaching, scored per instance.

Each instance: plan the minimum-energy EP for ``target`` (plus a via-point EP around a desk for
``via-reach``), add ``ep_offset`` to the planned EP (an EP variation), ramp the springs with
stiffness ``K * K_scale`` and damping ``B * B_scale`` (per spring: shoulder, elbow, wrist) over
``T`` seconds, simulate ``duration`` seconds, and score the hand trajectory
(:func:`warp_ep.scores.score_reach`) plus the composite score (:func:`reach_composite`).
Unreachable targets are simulated towards the planner's closest posture and flagged
``reachable = 0``.

Instances whose string or timing parameters differ (model options, integrator, duration, dt)
are run as separate batches; everything else is per instance inside one batched simulation.
"""

from __future__ import annotations

import numpy as np

from .sweep.tasks import STATUS_DOC, ParamSpec, Task, register_task

SCORE_OUTPUTS = {
    "final_error": "distance of the hand from the target at the end, m",
    "settling_time": "time after which the hand stays within 1 cm of the target, s (NaN: never)",
    "overshoot": "largest excursion past the target along the reach direction, m",
    "speed_peaks": "number of peaks of the hand speed profile (-1: diverged)",
    "path_length_ratio": "hand path length / straight-line distance (1 = straight)",
    "linearity_index": "max perpendicular deviation from the chord / chord length",
    "peak_mean_speed_ratio": "peak / mean hand speed (minimum jerk: 1.875)",
    "peak_time_fraction": "time of peak speed / movement duration (minimum jerk: 0.5)",
    "minjerk_rmse": "RMSE of the speed profile against minimum jerk, / its peak speed",
    "ldlj": "log dimensionless jerk (minimum jerk: -6.58)",
    "sparc": "spectral arc length of the speed profile (minimum jerk: -1.40)",
    "movement_time": "movement duration between onset and offset, s",
    "peak_speed": "peak hand speed, m/s",
    "composite": "composite human-likeness score, lower is better (warp_ep.scores.composite)",
    "reachable": "1 if the planner put the hand on the target (within 1 mm), else 0",
    "plan_residual": "distance the planned EP posture leaves to the target, m",
}
PATH_SAMPLES = 50  # the stored hand path: 50 samples evenly spaced over the run


def _reach_params(via: bool) -> dict[str, ParamSpec]:
    params = {
        "model": ParamSpec("model", "str", "arm3", doc="model name"),
        "K": ParamSpec("K", "float", 10000.0, 1.0, 1e7, doc="spring stiffness, N/m"),
        "B": ParamSpec("B", "float", 470.0, 0.0, 1e5, doc="spring damping, N s/m"),
        "K_scale": ParamSpec("K_scale", "float", (1.0, 1.0, 1.0), 1e-3, 1e3, shape=(3,),
                             doc="per-spring factor on K (shoulder, elbow, wrist)"),
        "B_scale": ParamSpec("B_scale", "float", (1.0, 1.0, 1.0), 0.0, 1e3, shape=(3,),
                             doc="per-spring factor on B (shoulder, elbow, wrist)"),
        "T": ParamSpec("T", "float", 0.6, 1e-3, 20.0, doc="ramp duration of Eq. 8, s"),
        "target": ParamSpec("target", "float", (0.45, -0.15), -2.0, 2.0, shape=(2,),
                            doc="hand target (x, z) in the arm's plane, m from the shoulder"),
        "ep_offset": ParamSpec("ep_offset", "float", (0.0, 0.0, 0.0), -1.0, 1.0, shape=(3,),
                               doc="added to the planned EP posture, rad"),
        "q_start": ParamSpec("q_start", "float", (-80 * np.pi / 180, 20 * np.pi / 180,
                                                  10 * np.pi / 180), -3.2, 3.2, shape=(3,),
                             doc="initial posture, rad"),
        "duration": ParamSpec("duration", "float", 1.5, 1e-3, 60.0, doc="simulated time, s"),
        "dt": ParamSpec("dt", "float", 1e-3, 1e-5, 1e-2, doc="time step, s"),
        "integrator": ParamSpec("integrator", "str", "euler", doc="euler, rk4 or eulerdamp"),
        "rest_mode": ParamSpec("rest_mode", "str", "hold", doc="hold or kinematic"),
    }
    if via:
        params["desk_center"] = ParamSpec("desk_center", "float", (0.62, -0.25), -2.0, 2.0,
                                          shape=(2,), doc="desk centre (x, z), m")
        params["desk_size"] = ParamSpec("desk_size", "float", (0.3, 0.04), 1e-3, 2.0,
                                        shape=(2,), doc="desk size (x, z), m")
        params["clearance"] = ParamSpec("clearance", "float", 0.12, 1e-3, 1.0,
                                        doc="via-point distance from the desk, m")
        params["switch_tol"] = ParamSpec("switch_tol", "float", 0.03, 1e-4, 1.0,
                                         doc="||q - q_via|| that sets the final EP, rad")
        params["desk_contact"] = ParamSpec(
            "desk_contact", "int", 0, 0, 1,
            doc="1: the desk is solid in the simulation too (the arm's capsules stop at it, "
                "docs/contacts.md; use dt = 5e-4)")
        params["desk_friction"] = ParamSpec("desk_friction", "float", 0.8, 0.0, 5.0,
                                            doc="friction coefficient of the arm on a solid desk")
    return params


def _groups(params: dict, keys: tuple[str, ...]):
    """Indices of instances sharing the values of ``keys`` (strings and timing)."""
    combos = np.rec.fromarrays([np.asarray(params[k]) for k in keys], names=list(keys))
    _, inverse = np.unique(combos, return_inverse=True)
    for g in np.unique(inverse):
        yield np.flatnonzero(inverse == g)


def run_reach_task(params: dict, *, device: str = "cpu", seed: int = 0, via: bool = False):
    from .batch import Batch, simulate
    from .boxes import SolidBox
    from .models import get_model
    from .plan import Box, plan_reach, targets_to_world
    from .scene import Scene
    from .scores import reach_composite, score_reach

    N = len(params["K"])
    out = {k: np.full(N, np.nan) for k in SCORE_OUTPUTS}
    out["hand_path"] = np.full((N, PATH_SAMPLES, 2), np.nan, dtype=np.float32)
    out["q_path"] = np.full((N, PATH_SAMPLES, 3), np.nan, dtype=np.float32)
    out["status"] = np.zeros(N, dtype=np.int8)
    if via:
        out["desk_force"] = np.full(N, np.nan)
    for idx in _groups(params, ("model", "integrator", "rest_mode", "duration", "dt")):
        model = get_model(str(params["model"][idx[0]]))
        dt = float(params["dt"][idx[0]])
        world = targets_to_world(model, params["target"][idx])
        q_start = params["q_start"][idx]
        obstacles = [None]
        if via:
            obstacles = [(i, Box((c[0], 0.0, c[1]), (s[0], 1.0, s[1])), float(cl))
                         for i, c, s, cl in zip(idx, params["desk_center"][idx],
                                                params["desk_size"][idx],
                                                params["clearance"][idx])]
        ep_q = np.zeros((len(idx), 2, model.n_dof))
        n_eps = np.ones(len(idx), dtype=np.int64)
        reachable = np.zeros(len(idx), dtype=bool)
        residual = np.zeros(len(idx))
        if via:
            # desks differ per instance: plan each instance's schedule with its own box
            for k, (_, box, clearance) in enumerate(obstacles):
                sched = plan_reach(model, world[k:k + 1], q_start[k:k + 1], obstacle=box,
                                   clearance=clearance, device=device)
                ep_q[k, :sched.ep_q.shape[1]] = sched.ep_q[0]
                n_eps[k], reachable[k] = sched.n_eps[0], sched.reachable[0]
                residual[k] = sched.residual[0]
        else:
            sched = plan_reach(model, world, q_start, device=device)
            ep_q[:, 0] = sched.ep_q[:, 0]
            reachable, residual = sched.reachable, sched.residual
        ep_q = ep_q + params["ep_offset"][idx][:, None, :]
        last = ep_q[np.arange(len(idx)), n_eps - 1]
        ep_q[:, 1] = np.where((n_eps == 1)[:, None], last, ep_q[:, 1])
        ramp = np.maximum(1, np.round(params["T"][idx] / dt)).astype(np.int64)
        batch = Batch.build(model, ep_q, n_eps=n_eps, q_initial=q_start,
                            stiffness=params["K"][idx][:, None] * params["K_scale"][idx],
                            damping=params["B"][idx][:, None] * params["B_scale"][idx],
                            ramp_steps=np.repeat(ramp[:, None], 2, axis=1),
                            rest_mode=str(params["rest_mode"][idx[0]]),
                            switch_tol=params["switch_tol"][idx] if via else 0.05)
        solid = None
        if via:  # the desks the arm cannot pass through (a desk spans 1 m in y, as planned)
            solid = [[SolidBox.from_obstacle(box, float(params["desk_friction"][i]))]
                     if params["desk_contact"][i] != 0 else None for i, box, _ in obstacles]
        scene = Scene(boxes=solid if solid and any(solid) else None)
        traj = simulate(batch, scene, duration=float(params["duration"][idx[0]]), dt=dt,
                        integrator=str(params["integrator"][idx[0]]),
                        record_every=max(1, int(round(5e-3 / dt))), device=device,
                        outputs=("hand", "q", "box_force"))  # what is scored and stored
        axes = list(model.planar_axes)
        scores = score_reach(traj.t, traj.hand[:, :, axes].astype(float), world[:, axes])
        scores["composite"] = reach_composite(scores)
        for k in SCORE_OUTPUTS:
            if k in scores:
                out[k][idx] = scores[k]
        frames = np.linspace(0, len(traj.t) - 1, PATH_SAMPLES).round().astype(int)
        out["hand_path"][idx] = traj.hand[:, frames][:, :, axes]
        out["q_path"][idx] = traj.q[:, frames]
        out["reachable"][idx] = reachable.astype(float)
        out["plan_residual"][idx] = residual
        out["status"][idx] = traj.status
        if via and traj.box_force.size:
            touched = np.isfinite(traj.box_force[:, :, 0]).any(axis=1)  # instances with a desk
            peak = np.nanmax(np.where(touched[:, None], traj.box_force[:, :, 0], 0.0), axis=1)
            out["desk_force"][idx] = np.where(touched, peak, np.nan)
    return out


def run_via_reach_task(params: dict, *, device: str = "cpu", seed: int = 0):
    return run_reach_task(params, device=device, seed=seed, via=True)


_OUTPUTS = {**SCORE_OUTPUTS,
            "hand_path": f"hand (x, z) in the task plane at {PATH_SAMPLES} evenly spaced times "
                         "from 0 to duration, m (subsampled trajectory)",
            "q_path": f"joint angles at the same {PATH_SAMPLES} times, rad (for USD export)",
            "status": STATUS_DOC}
_SHAPES = {"hand_path": (PATH_SAMPLES, 2), "q_path": (PATH_SAMPLES, 3)}
_DTYPES = {"hand_path": "float32", "q_path": "float32"}
REACH = register_task(Task(
    name="reach", params=_reach_params(False), outputs=_OUTPUTS, run=run_reach_task,
    bytes_per_instance=64 * 1024, output_shapes=_SHAPES, dtypes=_DTYPES,
    doc="3-DOF arm reach: minimum-energy EP, spring ramp, reach scores"))
_VIA_OUTPUTS = {**_OUTPUTS, "desk_force": "largest normal force of the arm on the desk, N "
                                           "(NaN: the desk is not solid, desk_contact = 0)"}
VIA_REACH = register_task(Task(
    name="via-reach", params=_reach_params(True), outputs=_VIA_OUTPUTS, run=run_via_reach_task,
    bytes_per_instance=64 * 1024, output_shapes=_SHAPES, dtypes=_DTYPES,
    doc="3-DOF arm reach over a desk with a via-point EP, reach scores"))
