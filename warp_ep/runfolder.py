"""Run folders: what ``warp-ep reach`` writes, atomically (built in a temp folder, renamed).

``OUT/run.json``
    ``command``, ``created``, ``versions`` (python, warp_ep, warp, numpy), ``seed``, ``model``
    (name, builder options and the full model summary), ``options`` (duration, dt, integrator,
    record_every, rest_mode, spring_mode, device, precision, ...), and ``instances``: one entry
    per instance with ``target`` (m), ``K`` and ``B`` per spring, ``T`` (steps, per EP),
    ``q_start`` (rad), ``eps`` (each EP's posture ``q`` in rad, the hand point it was planned
    for, and every spring's ``rest_length`` at it, m), ``reachable``, ``status`` and ``scores``.
``OUT/trajectory.npz``
    the recorded arrays, see :mod:`warp_ep.trajectory`.
``OUT/reach.png``
    hand paths and speed profiles of every instance against the minimum-jerk profile.
"""

from __future__ import annotations

import datetime as _dt
import json
import os
import platform
import shutil
import tempfile
from pathlib import Path

import numpy as np

from .errors import InputError


def versions() -> dict:
    from importlib.metadata import PackageNotFoundError, version

    out = {"python": platform.python_version()}
    for name in ("warp-ep", "warp-lang", "numpy"):
        try:
            out[name] = version(name)
        except PackageNotFoundError:
            out[name] = None
    return out


def _jsonable(value):
    if isinstance(value, dict):
        return {k: _jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_jsonable(v) for v in value]
    if isinstance(value, np.ndarray):
        return _jsonable(value.tolist())
    if isinstance(value, (np.floating, float)):
        return None if not np.isfinite(value) else float(value)
    if isinstance(value, (np.integer,)):
        return int(value)
    if isinstance(value, np.bool_):
        return bool(value)
    return value


def check_out_dir(out_dir) -> Path:
    """Refuse to write over an earlier run: results are never silently overwritten."""
    out = Path(out_dir)
    if out.exists() and (not out.is_dir() or any(out.iterdir())):
        raise InputError("out", str(out), "exists and is not empty; choose a new folder")
    parent = out.resolve().parent
    parent.mkdir(parents=True, exist_ok=True)
    if not os.access(parent, os.W_OK):
        raise InputError("out", str(out), f"cannot write into {parent}")
    return out


def write_reach_run(run, out_dir, *, command: str = "", seed=None, model_options=None,
                    picture: bool = True) -> Path:
    """Write ``run`` (a :class:`warp_ep.reach.ReachRun`) as a run folder; returns its path."""
    def draw(folder: Path):
        from .plots import reach_overview

        reach_overview(run, folder / "reach.png")

    record = run_record(run, command=command, seed=seed, model_options=model_options)
    return write_run(out_dir, run.trajectory, record, draw if picture else None)


def write_run(out_dir, trajectory, record: dict, draw=None) -> Path:
    """The atomic run-folder writer shared by every task: trajectory.npz, run.json, and the
    pictures ``draw(folder)`` makes, built in a temporary folder renamed into place."""
    out = check_out_dir(out_dir)
    tmp = Path(tempfile.mkdtemp(prefix=f".{out.name}.", dir=out.resolve().parent))
    try:
        trajectory.save(tmp / "trajectory.npz")
        (tmp / "run.json").write_text(json.dumps(_jsonable(record), indent=1))
        if draw is not None:
            draw(tmp)
        if out.exists():
            out.rmdir()  # empty (checked above)
        os.chmod(tmp, 0o755)  # mkdtemp makes it private
        os.replace(tmp, out)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    return out


def _record_header(run, task: str, command: str, model_options=None) -> dict:
    """The run.json keys every task shares: provenance, model, options, spring and DOF names."""
    return {"command": command,
            "created": _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds"),
            "versions": versions(), "task": task,
            "model": {"name": run.model.name, "options": model_options or {},
                      "summary": run.model.summary()},
            "options": run.options, "spring_names": list(run.model.spring_names),
            "dof_names": list(run.model.body_names)}


def walk_record(run, *, command="") -> dict:
    """run.json of a :class:`warp_ep.walk.WalkRun`: the reach layout, with the walking
    parameters per instance and the gait scores."""
    b, traj = run.batch, run.trajectory
    gait = b.gait_arrays()
    instances = []
    for i in range(len(b)):
        instances.append({
            "index": i, "K": b.stiffness[i], "B": b.damping[i], "T": b.ramp_steps[i],
            "q_start": b.q_initial[i], "qd_start": b.qd_initial[i],
            "walk": {k: float(v[i]) for k, v in b.labels.items()},
            "ep_hold_steps": gait["ep_hold_steps"][i],
            "eps": [{"q": b.ep_q[i, e], "rest_length": traj.ep_rest_length[i, e]}
                    for e in range(b.ep_q.shape[1])],
            "status": traj.status_names[i],
            "scores": {k: v[i] for k, v in run.scores.items() if k != "status"},
        })
    return {**_record_header(run, "walk", command),
            "contact_names": list(run.model.contact_names), "instances": instances}


def grasp_record(run, *, command="") -> dict:
    """run.json of a :class:`warp_ep.grasp.GraspRun`: the walk layout, with each instance's
    grasp parameters, cylinder, phase times, events and scores."""
    from .scores.grasp import grasp_events

    b, traj, plan = run.batch, run.trajectory, run.plan
    events = grasp_events(traj, plan.phase_start)
    gait = b.gait_arrays()
    cyl = plan.cylinder.per_instance(len(b))
    instances = []
    for i in range(len(b)):
        instances.append({
            "index": i, "K": b.stiffness[i], "B": b.damping[i], "T": b.ramp_steps[i],
            "q_start": b.q_initial[i],
            "grasp": {k: float(v[i]) for k, v in plan.values.items()},
            "cylinder": {k: v[i] for k, v in cyl.items()},
            "ep_hold_steps": gait["ep_hold_steps"][i],
            "eps": [{"phase": name, "q": b.ep_q[i, e],
                     "rest_length": traj.ep_rest_length[i, e],
                     "set_at_step": int(traj.ep_start_step[i, e])}
                    for e, name in enumerate(("reach", "close", "lift", "release"))],
            "events": {k: v[i] for k, v in events.items()},
            "status": traj.status_names[i],
            "scores": {k: v[i] for k, v in run.scores.items() if k != "status"},
        })
    return {**_record_header(run, "grasp", command), "phase_start": plan.phase_start,
            "contact_names": list(run.model.contact_names),
            "object_contact_names": run.options["shape_names"], "instances": instances}


def run_record(run, *, command="", seed=None, model_options=None) -> dict:
    b, traj, sched = run.batch, run.trajectory, run.plan
    instances = []
    for i in range(len(b)):
        eps = [{"q": b.ep_q[i, e], "hand_point": sched.ep_points[i, e],
                "rest_length": traj.ep_rest_length[i, e],
                "set_at_step": int(traj.ep_start_step[i, e])}
               for e in range(int(b.n_eps[i]))]
        instances.append({
            "index": i,
            "target": sched.targets[i],
            "K": b.stiffness[i], "B": b.damping[i], "T": b.ramp_steps[i, :int(b.n_eps[i])],
            "q_start": b.q_initial[i],
            "initial_rest_length": traj.initial_rest_length[i],
            "eps": eps,
            "reachable": bool(sched.reachable[i]),
            "plan_residual_m": float(sched.residual[i]),
            "status": traj.status_names[i],
            "scores": {k: v[i] for k, v in run.scores.items() if k not in ("status",)},
        })
    return {**_record_header(run, "reach", command, model_options), "seed": seed,
            "instances": instances}


def load_run(path) -> tuple[dict, "object"]:
    """(run.json contents, Trajectory) of a run folder."""
    from .trajectory import Trajectory

    folder = Path(path)
    meta_path = folder / "run.json"
    if not meta_path.exists():
        raise InputError("run", str(folder), "is not a run folder (no run.json)")
    return json.loads(meta_path.read_text()), Trajectory.load(folder / "trajectory.npz")
