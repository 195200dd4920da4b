"""Sweep task ``walk``: the planar humanoid walking with four EPs per cycle, state-dependent leg
EPs (the balance rule of ``kernels/simd_gait.py``) and a push-off (:mod:`warp_ep.walk`), scored for
stability and gait human-likeness."""

from __future__ import annotations

import numpy as np

from .sweep.tasks import STATUS_DOC, ParamSpec, Task, register_task
from .walk import WALK_PARAMS

GAIT_OUTPUTS = {
    "time_walked": "time until the pelvis fell (or the end of the run), s",
    "fell": "1 if the walker fell (pelvis below 60 % of hip height), else 0",
    "steps": "heel strikes of both feet",
    "cadence": "steps per minute",
    "stride_length": "mean stride length of the right leg, m",
    "speed": "mean forward speed over complete strides, m/s",
    "stance_fraction": "right-foot contact fraction of the stride",
    "double_support_fraction": "both feet in contact, fraction of the stride",
    "flight_fraction": "neither foot in contact, fraction of the stride (running)",
    "flight_strides": "right-leg strides with a flight phase (both feet off; running)",
    "joint_rmse": "hip/knee/ankle RMSE against the normative gait curves, degrees",
}


def _params() -> dict[str, ParamSpec]:
    params = {name: ParamSpec(name, "float", default, low, high, doc=doc)
              for name, (default, low, high, doc) in WALK_PARAMS.items()}
    params["duration"] = ParamSpec("duration", "float", 10.0, 0.01, 120.0,
                                   doc="simulated time, s")
    params["dt"] = ParamSpec("dt", "float", 5e-4, 1e-5, 2e-3, doc="time step, s")
    return params


def run_walk_task(params: dict, *, device: str = "cpu", seed: int = 0):
    from .walk import run_walk

    N = len(params["push"])
    out = {k: np.full(N, np.nan) for k in GAIT_OUTPUTS}
    out["status"] = np.zeros(N, dtype=np.int8)
    keys = np.rec.fromarrays([params["duration"], params["dt"]], names=["d", "dt"])
    _, groups = np.unique(keys, return_inverse=True)
    for g in np.unique(groups):
        idx = np.flatnonzero(groups == g)
        walk_params = {k: np.asarray(params[k])[idx] for k in WALK_PARAMS}
        dt = float(params["dt"][idx[0]])
        run = run_walk(walk_params, duration=float(params["duration"][idx[0]]), dt=dt,
                       record_every=max(1, int(round(0.01 / dt))), device=device)
        for k in GAIT_OUTPUTS:
            out[k][idx] = run.scores[k]
        out["status"][idx] = run.scores["status"]
    return out


WALK = register_task(Task(
    name="walk", params=_params(), outputs={**GAIT_OUTPUTS, "status": STATUS_DOC},
    run=run_walk_task, bytes_per_instance=512 * 1024,
    doc="planar humanoid walking: 4 EPs per cycle on phase time and foot contact, "
        "state-dependent leg EPs (balance rule), push-off at touchdown"))
