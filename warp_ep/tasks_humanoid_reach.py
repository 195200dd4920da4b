"""Sweep task ``humanoid-reach``: the 33-DOF humanoid's right hand reaching a 3-D target.

Each instance: the minimum-energy EP for ``target`` (paper Eq. 3 over the shoulder-elbow-wrist
chain, :func:`warp_ep.plan.planned_joints`), every spring at ``K_scale`` times its default
stiffness and ``B_scale`` times its default damping, the rest lengths ramping over ``T`` seconds
(Eq. 8), ``duration`` seconds simulated, the hand trajectory scored in 3-D
(:func:`warp_ep.scores.score_reach`) plus the composite score.

Planning is done once per distinct target: a K x B x target grid of 10^6 instances with 100
targets plans 100 postures, not 10^6 (the EP does not depend on K or B, paper §II).
"""

from __future__ import annotations

import functools

import numpy as np

from .sweep.tasks import STATUS_DOC, ParamSpec, Task, register_task
from .tasks_reach import PATH_SAMPLES, SCORE_OUTPUTS, _groups

_PARAMS = {
    "K_scale": ParamSpec("K_scale", "float", 1.0, 1e-2, 1e2,
                         doc="factor on every spring's default stiffness"),
    "B_scale": ParamSpec("B_scale", "float", 1.0, 0.0, 1e2,
                         doc="factor on every spring's default damping"),
    "T": ParamSpec("T", "float", 0.6, 1e-3, 20.0, doc="ramp duration of Eq. 8, s"),
    "target": ParamSpec("target", "float", (0.45, -0.15, 1.1), -3.0, 3.0, shape=(3,),
                        doc="right index fingertip target (x forward, y left, z up), m"),
    "duration": ParamSpec("duration", "float", 1.0, 1e-3, 60.0, doc="simulated time, s"),
    "dt": ParamSpec("dt", "float", 1e-3, 1e-5, 1e-2, doc="time step, s"),
    "integrator": ParamSpec("integrator", "str", "euler", doc="euler, rk4 or eulerdamp"),
}


#: the plans of the last few target sets planned in this process: every shard of a K x B x
#: target grid holds the same targets, so a sweep worker plans them for its first shard only
#: (planning costs about 5-8 ms per target on one CPU core, benchmarks/plan_rate.py)
_PLANS: dict = {}
_PLANS_KEPT = 4


def plan_distinct_targets(model, targets: np.ndarray, device: str):
    """Plan each distinct target once; returns (ep_q, reachable, residual) per instance."""
    import hashlib

    from .plan import plan_reach

    distinct, inverse = np.unique(np.round(targets, 9), axis=0, return_inverse=True)
    fingerprint = hashlib.sha1(b"".join(np.ascontiguousarray(a).tobytes() for a in (
        model.parent, model.joint_pos, model.joint_axis, model.body_mass,
        np.int64(model.end_effector_body), model.end_effector_point,
        distinct))).hexdigest()
    key = (model.name, str(device), fingerprint)
    sched = _PLANS.get(key)
    if sched is None:
        sched = plan_reach(model, distinct, device=device)
        while len(_PLANS) >= _PLANS_KEPT:
            _PLANS.pop(next(iter(_PLANS)))  # the oldest
        _PLANS[key] = sched
    inverse = inverse.ravel()
    return sched.ep_q[inverse, 0], sched.reachable[inverse], sched.residual[inverse]


@functools.lru_cache(maxsize=1)
def _humanoid():
    """The model, built once per process: building it checks every spring's monotonicity
    (~0.25 s), which a sweep worker would otherwise repeat for each shard."""
    from .models import get_model

    return get_model("humanoid")


def run_humanoid_reach_task(params: dict, *, device: str = "cpu", seed: int = 0):
    from .batch import Batch, simulate
    from .scores import reach_composite, score_reach

    N = len(params["K_scale"])
    out = {k: np.full(N, np.nan) for k in SCORE_OUTPUTS}
    out["hand_path"] = np.full((N, PATH_SAMPLES, 3), np.nan, dtype=np.float32)
    out["status"] = np.zeros(N, dtype=np.int8)
    model = _humanoid()
    for idx in _groups(params, ("integrator", "duration", "dt")):
        dt = float(params["dt"][idx[0]])
        targets = np.asarray(params["target"][idx], dtype=float)
        ep_q, reachable, residual = plan_distinct_targets(model, targets, device)
        ramp = np.maximum(1, np.round(params["T"][idx] / dt)).astype(np.int64)
        batch = Batch.build(model, ep_q,
                            stiffness=params["K_scale"][idx][:, None] * model.spring_stiffness,
                            damping=params["B_scale"][idx][:, None] * model.spring_damping,
                            ramp_steps=ramp)
        traj = simulate(batch, duration=float(params["duration"][idx[0]]), dt=dt,
                        integrator=str(params["integrator"][idx[0]]),
                        record_every=max(1, int(round(5e-3 / dt))), device=device,
                        outputs=("hand",))  # scored and stored; q and qd stay on the device
        hand = traj.hand.astype(float)
        scores = score_reach(traj.t, hand, targets)
        scores["composite"] = reach_composite(scores)
        for k in SCORE_OUTPUTS:
            if k in scores:
                out[k][idx] = scores[k]
        frames = np.linspace(0, len(traj.t) - 1, PATH_SAMPLES).round().astype(int)
        out["hand_path"][idx] = traj.hand[:, frames]
        out["reachable"][idx] = reachable.astype(float)
        out["plan_residual"][idx] = residual
        out["status"][idx] = traj.status
    return out


HUMANOID_REACH = register_task(Task(
    name="humanoid-reach", params=_PARAMS,
    outputs={**SCORE_OUTPUTS,
             "hand_path": f"right index fingertip (x, y, z) at {PATH_SAMPLES} evenly spaced "
                          "times from 0 to duration, m",
             "status": STATUS_DOC},
    run=run_humanoid_reach_task, bytes_per_instance=64 * 1024,
    output_shapes={"hand_path": (PATH_SAMPLES, 3)}, dtypes={"hand_path": "float32"},
    doc="33-DOF humanoid reach in 3-D: minimum-energy EP of the arm, spring ramp, reach scores"))
