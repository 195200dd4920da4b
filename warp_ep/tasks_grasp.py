"""Sweep tasks ``grasp`` (the hand on a moving wrist) and ``humanoid-grasp`` (the fixed-base
humanoid's right arm and hand, :mod:`warp_ep.grasp_humanoid`): reach to a cylinder, close the
fingers with their EPs inside it, lift, hold, release (:mod:`warp_ep.grasp`), scored by
:func:`warp_ep.scores.grasp.score_grasp`."""

from __future__ import annotations

from functools import partial

import numpy as np

from .grasp import GRASP_PARAMS
from .scores.grasp import GRASP_SCORE_DOCS
from .sweep.tasks import STATUS_DOC, ParamSpec, Task, register_task

#: parameters one simulation shares (the contact law and the phase clock): instances that
#: differ in these are run as separate batches
SHARED = ("friction", "hold", "close_time", "lift_time", "dt")


def _params() -> dict[str, ParamSpec]:
    params = {name: ParamSpec(name, "float", default, low, high, doc=doc)
              for name, (default, low, high, doc) in GRASP_PARAMS.items()}
    params["dt"] = ParamSpec("dt", "float", 5e-4, 1e-5, 2e-3, doc="time step, s")
    return params


def run_grasp_task(params: dict, *, device: str = "cpu", seed: int = 0,
                   model: str = "hand-grasp"):
    from .grasp import run_grasp

    N = len(params["depth"])
    out = {k: np.full(N, np.nan) for k in GRASP_SCORE_DOCS}
    out["status"] = np.zeros(N, dtype=np.int8)
    keys = np.rec.fromarrays([np.asarray(params[k], dtype=float) for k in SHARED],
                             names=list(SHARED))
    _, groups = np.unique(keys, return_inverse=True)
    for g in np.unique(groups):
        idx = np.flatnonzero(groups == g)
        values = {k: np.asarray(params[k])[idx] for k in GRASP_PARAMS}
        dt = float(params["dt"][idx[0]])
        run = run_grasp(values, model=model, dt=dt,
                        record_every=max(1, int(round(0.01 / dt))), device=device)
        for k in GRASP_SCORE_DOCS:
            out[k][idx] = run.scores[k]
        out["status"][idx] = run.scores["status"]
    return out


GRASP = register_task(Task(
    name="grasp", params=_params(), outputs={**GRASP_SCORE_DOCS, "status": STATUS_DOC},
    run=run_grasp_task, bytes_per_instance=256 * 1024,
    doc="hand on a moving wrist: reach, close (finger EPs inside the cylinder), lift, hold, "
        "release"))

HUMANOID_GRASP = register_task(Task(
    name="humanoid-grasp", params=_params(),
    outputs={**GRASP_SCORE_DOCS, "status": STATUS_DOC},
    run=partial(run_grasp_task, model="humanoid"), bytes_per_instance=512 * 1024,
    doc="the fixed-base humanoid's right arm and hand: reach, close (finger EPs inside the "
        "cylinder), lift, hold, release"))
