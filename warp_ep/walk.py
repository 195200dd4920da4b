"""Walking and running with the planar-base humanoid (paper §III-B), batched.

One gait cycle is four EPs (paper Fig. 8), set one after another on phase time (a quarter of
the stride each) and repeated. EP ``e`` (set at cycle phase ``25 e %``) is the normative
sagittal posture ``lead`` percent later: right hip/knee/ankle from the normative curves of
``REFERENCES.md`` at ``25 e + lead``, the left leg half a cycle later (mirrored), the arms
swinging against the legs (shoulder flexion ``-arm_swing`` times the same side's hip flexion),
the trunk leaning forward by ``torso_lean``. The push (paper §III-B): when the front foot
touches the ground (EP 0: right heel; EP 2: left heel), the back ankle spring's rest length is
made ``push`` metres longer for ``push_time`` seconds; a larger push gives running.

:func:`walk_batch` builds the batch, :func:`run_walk` simulates it with ground contact and
scores it (:func:`warp_ep.scores.score_gait`: steps, cadence, stride, speed, stance and double
support, joint-angle RMSE against the normative curves).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .batch import Batch, Ground, simulate
from .errors import InputError
from .models import Model, get_model, kinematics
from .scores import normative_gait_curves, score_gait
from .trajectory import Trajectory

DEG = np.pi / 180.0
PHASES = np.array([0.0, 25.0, 50.0, 75.0])

#: walking parameters: name -> (default, low, high, doc)
WALK_PARAMS = {
    "stride_time": (1.1, 0.5, 2.5, "duration of one gait cycle, s"),
    "lead": (20.0, 0.0, 50.0, "how far ahead of its phase each EP's posture is, % of cycle"),
    "ramp": (0.8, 0.05, 1.0, "rest-length ramp (Eq. 8) as a fraction of the EP's phase"),
    "stiffness_scale": (1.0, 0.05, 20.0, "factor on every spring's default K"),
    "damping_scale": (1.0, 0.0, 20.0, "factor on every spring's default B"),
    "push": (0.01, 0.0, 0.1, "push-off: back ankle rest length increase, m"),
    "push_time": (0.12, 0.0, 0.5, "push-off duration, s"),
    "torso_lean": (5.0, -10.0, 30.0, "forward trunk lean of every EP, degrees"),
    "arm_swing": (0.6, 0.0, 2.0, "shoulder flexion per degree of opposite-phase hip flexion"),
    "speed0": (1.0, 0.0, 3.0, "initial forward speed, m/s"),
    "amplitude": (1.0, 0.2, 1.5, "scale of the leg EP angles about standing"),
    "lean": (0.0, -5.0, 15.0, "initial forward lean of the whole body about the ankles, deg"),
}


#: the longest-standing walker of `warp-ep sweep sweeps/walk_search.toml` (instance 164 of the
#: 1024-walker Latin hypercube, seed 7): it stays up 2.9 s (about two strides) before it falls;
#: see docs/walking.md. No parameter set of that search keeps walking.
SEARCH_BEST = {"stiffness_scale": 1.864, "damping_scale": 0.508, "push": 0.03,
               "stride_time": 1.268, "lead": 5.566, "torso_lean": 4.481, "speed0": 1.356,
               "ramp": 0.683}


def _values(params: dict, N: int) -> dict:
    out = {}
    unknown = sorted(set(params) - set(WALK_PARAMS))
    if unknown:
        raise InputError(f"walk.{unknown[0]}", params[unknown[0]],
                         f"unknown walking parameter; known: {sorted(WALK_PARAMS)}")
    for name, (default, low, high, _doc) in WALK_PARAMS.items():
        v = np.array(np.broadcast_to(np.asarray(params.get(name, default), dtype=float), (N,)))
        bad = ~np.isfinite(v) | (v < low) | (v > high)
        if bad.any():
            i = int(np.flatnonzero(bad)[0])
            raise InputError(f"walk.{name}[{i}]", float(v[i]), f"must be within [{low}, {high}]")
        out[name] = v
    return out


def gait_eps(model: Model, v: dict) -> np.ndarray:
    """The four EP postures (N, 4, n) of each instance's gait cycle."""
    N = len(v["lead"])
    ep = np.repeat(np.repeat(model.q_initial[None, None, :], 4, axis=1), N, axis=0)
    for side, offset in (("r", 0.0), ("l", 50.0)):
        phase = (PHASES[None, :] + v["lead"][:, None] + offset) % 100.0
        angles = normative_gait_curves(phase) * v["amplitude"][:, None, None]  # (N, 4, 3)
        for k, joint in enumerate(("hip", "knee", "ankle")):
            j = model.dof_index(f"{side}_{joint}")
            ep[:, :, j] = np.clip(angles[:, :, k] * DEG, model.joint_lower[j],
                                  model.joint_upper[j])
    for side, other in (("r", "l"), ("l", "r")):
        j = model.dof_index(f"{side}_shoulder_flex")
        hip = ep[:, :, model.dof_index(f"{side}_hip")]
        ep[:, :, j] = np.clip(-v["arm_swing"][:, None] * hip, model.joint_lower[j],
                              model.joint_upper[j])
        e = model.dof_index(f"{side}_elbow")
        ep[:, :, e] = np.clip(20 * DEG, model.joint_lower[e], model.joint_upper[e])
    t = model.dof_index("torso")
    ep[:, :, t] = v["torso_lean"][:, None] * DEG
    return ep


def standing_height(model: Model, q: np.ndarray) -> np.ndarray:
    """base_z that puts the lowest foot sphere on the ground for postures q (N, n)."""
    rot, pos = kinematics.body_transforms(model, q)
    lowest = np.full(q.shape[0], np.inf)
    for k, name in enumerate(model.contact_names):
        if name.endswith(("_heel", "_toe")):
            c = kinematics.point_world(rot, pos, int(model.contact_body[k]),
                                       model.contact_point[k])
            lowest = np.minimum(lowest, c[:, 2] - model.contact_radius[k])
    return q[:, model.dof_index("base_z")] - lowest


def walk_batch(model: Model, params: dict, *, dt: float = 1e-3) -> Batch:
    """A batch of N walkers (N from the longest parameter array)."""
    N = max([np.size(v) for v in params.values()] + [1])
    v = _values(params, N)
    eps = gait_eps(model, v)
    hold = np.maximum(1, np.round(v["stride_time"] / 4 / dt)).astype(np.int64)
    ramp = np.maximum(1, np.round(hold * v["ramp"])).astype(np.int64)
    q0 = eps[:, 3].copy()  # start in the posture the cycle's last EP asks for,
    q0[:, model.dof_index("pelvis")] += v["lean"] * DEG  # leaning forward about the ankles
    for side in ("r", "l"):
        j = model.dof_index(f"{side}_ankle")
        q0[:, j] = np.clip(q0[:, j] + v["lean"] * DEG, model.joint_lower[j], model.joint_upper[j])
    q0[:, model.dof_index("base_z")] = 0.0
    q0[:, model.dof_index("base_z")] = standing_height(model, q0) + 0.002
    qd0 = np.zeros_like(q0)
    qd0[:, model.dof_index("base_x")] = v["speed0"]
    spring = {name: s for s, name in enumerate(model.spring_names)}
    contact = {name: k for k, name in enumerate(model.contact_names)}
    batch = Batch.build(model, eps, q_initial=q0, qd_initial=qd0,
                        stiffness=model.spring_stiffness * v["stiffness_scale"][:, None],
                        damping=model.spring_damping * v["damping_scale"][:, None],
                        ramp_steps=np.repeat(ramp[:, None], 4, axis=1), rest_mode="hold",
                        labels={k: val for k, val in v.items()})
    batch.ep_hold_steps = np.repeat(hold[:, None], 4, axis=1)
    batch.cycle_start = np.zeros(N, dtype=np.int64)
    push_contact = np.full((N, 4), -1)
    push_spring = np.full((N, 4), -1)
    push_contact[:, 0], push_spring[:, 0] = contact["r_heel"], spring["l_ankle"]
    push_contact[:, 2], push_spring[:, 2] = contact["l_heel"], spring["r_ankle"]
    batch.push_contact, batch.push_spring = push_contact, push_spring
    batch.push_amount = v["push"]
    batch.push_steps = np.round(v["push_time"] / dt).astype(np.int64)
    return batch


@dataclass
class WalkRun:
    model: Model
    batch: Batch
    trajectory: Trajectory
    scores: dict
    options: dict


def foot_contacts(model: Model, traj: Trajectory, min_gap: float = 0.05) -> np.ndarray:
    """(N, F, 2) bool: right foot, left foot on the ground (heel or toe carries > 1 N).

    A foot bouncing on touchdown leaves the ground for a few milliseconds; gaps shorter than
    ``min_gap`` seconds are closed so that one touchdown counts as one heel strike."""
    names = list(model.contact_names)
    force = np.nan_to_num(traj.contact_force)
    frame_dt = float(traj.t[1] - traj.t[0]) if len(traj.t) > 1 else 1.0
    gap = int(np.ceil(min_gap / frame_dt))
    feet = []
    for side in ("r", "l"):
        k = [names.index(f"{side}_heel"), names.index(f"{side}_toe")]
        feet.append(_close_gaps(force[:, :, k].sum(axis=-1) > 1.0, gap))
    return np.stack(feet, axis=-1)


def _close_gaps(on: np.ndarray, gap: int) -> np.ndarray:
    """Fill runs of False no longer than ``gap`` frames that lie between True frames (N, F)."""
    out = on.copy()
    for i in range(on.shape[0]):
        idx = np.flatnonzero(on[i])
        if idx.size < 2:
            continue
        jumps = np.flatnonzero((np.diff(idx) > 1) & (np.diff(idx) <= gap + 1))
        for j in jumps:
            out[i, idx[j]:idx[j + 1]] = True
    return out


def run_walk(params: dict | None = None, *, model: Model | str = "humanoid-walk",
             duration: float = 12.0, dt: float = 1e-3, record_every: int = 10,
             device: str = "cpu", precision: str = "float32", workers: int = 1,
             ground: Ground | None = None, progress: bool = False) -> WalkRun:
    model = get_model(model) if isinstance(model, str) else model
    batch = walk_batch(model, params or {}, dt=dt)
    hip_height = float(model.meta.get("hip_height_m", 0.53 * 1.75))
    traj = simulate(batch, duration=duration, dt=dt, record_every=record_every, device=device,
                    precision=precision, workers=workers, ground=ground or Ground(),
                    fall_body="pelvis", fall_height=0.6 * hip_height, progress=progress)
    angles = np.degrees(traj.q[:, :, [model.dof_index(f"r_{j}") for j in
                                       ("hip", "knee", "ankle")]])
    contacts = foot_contacts(model, traj)
    pelvis_x = traj.q[:, :, model.dof_index("base_x")]
    scores = score_gait(traj.t, np.nan_to_num(angles), contacts, np.nan_to_num(pelvis_x))
    fell = traj.status == 3
    scores["fell"] = fell.astype(float)
    last = np.array([np.flatnonzero(np.isfinite(traj.q[i, :, 0]))[-1] for i in range(len(traj))])
    scores["time_walked"] = traj.t[last]
    scores["status"] = traj.status
    options = dict(duration=duration, dt=dt, record_every=record_every, device=device,
                   precision=precision, workers=workers, ground=vars(ground or Ground()),
                   fall_body="pelvis", fall_height=0.6 * hip_height)
    return WalkRun(model, batch, traj, scores, options)
