"""Walking and running with the planar-base humanoid (paper §III-B), batched.

One gait cycle is four EPs (paper Fig. 8), mirrored for the other leg: right stance while the
left leg lifts off (EP 0, for ``lift_time``), right stance while the left leg reaches forward
until the left foot touches the ground (EP 1, at least ``min_swing_time``), then the same with
the legs swapped (EPs 2, 3). EPs switch on phase time and foot contact. The leg and trunk EPs
are state-dependent (the paper's "second category" of walking: place the foot, then set the
leg EP): ``kernels/simd_gait.py`` sets them every step from the balance rule

* swing thigh at the world angle ``swing_hip + c_d d + c_v v`` (d: centre of mass in front of
  the stance ankle, v: its forward speed), swing knee and ankle at per-phase angles;
* pelvis held at ``pelvis_pitch`` in the world by the stance hip (gain ``pelvis_gain``);
* upper trunk held at ``torso_lean`` in the world; stance knee and ankle at fixed angles.

The default angles start from the normative gait curves of ``REFERENCES.md`` (swing knee at
about 60 deg after toe-off, nearly straight at heel strike; stance knee at loading response)
and were then tuned by the batched search of ``docs/walking.md``. The push (paper §III-B):
when the front foot's heel touches down (EP 0: right heel; EP 2: left heel), the back ankle
spring's rest length is made ``push`` metres longer for ``push_time`` seconds; a larger push
gives running. The arms swing against the legs (EPs on the same schedule).

:func:`walk_batch` builds the batch, :func:`run_walk` simulates it with ground contact and
scores it (:func:`warp_ep.scores.score_gait`: steps, cadence, stride, speed, stance and double
support, joint-angle RMSE against the normative curves).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .batch import Batch, simulate
from .gait_rule import build_gait_rule
from .models import Model, get_model, kinematics
from .scene import FallTest, Ground, Scene
from .scores import score_gait
from .scores.gait import heel_strikes
from .trajectory import Trajectory
from .validate import parameter_table

DEG = np.pi / 180.0

#: walking parameters: name -> (default, low, high, doc)
WALK_PARAMS = {
    "stiffness_scale": (2.0, 0.05, 20.0, "factor on every spring's default K"),
    "damping_scale": (1.86, 0.0, 20.0, "factor on every spring's default B"),
    "lift_time": (0.29, 0.02, 1.0, "duration of the lift-off EP (0 and 2), s"),
    "min_swing_time": (0.207, 0.0, 1.0, "least duration of the reach EP (1 and 3) before a "
                       "touchdown ends it, s"),
    "push": (0.00583, 0.0, 0.1, "push-off: back ankle rest length increase, m"),
    "push_time": (0.0978, 0.0, 0.5, "push-off duration, s"),
    "swing_hip": (42.3, -30.0, 80.0, "swing thigh world angle during lift-off, deg"),
    "swing_hip_late": (15.8, -30.0, 80.0, "swing thigh world angle while reaching, deg"),
    "c_d": (0.352, -5.0, 5.0, "swing thigh angle per m of centre of mass ahead of the stance "
            "ankle, rad/m"),
    "c_v": (-0.263, -5.0, 5.0, "swing thigh angle per m/s of centre of mass speed, rad s/m"),
    "swing_knee": (55.2, 0.0, 120.0, "swing knee during lift-off, deg"),
    "swing_knee_late": (2.88, 0.0, 120.0, "swing knee while reaching, deg"),
    "swing_ankle": (12.3, -40.0, 20.0, "swing ankle (dorsiflexion positive), deg"),
    "stance_knee": (6.14, 0.0, 60.0, "stance knee, deg"),
    "stance_ankle": (4.16, -40.0, 20.0, "stance ankle, deg"),
    "torso_lean": (10.0, -10.0, 30.0, "upper trunk world pitch (forward positive), deg"),
    "pelvis_pitch": (7.88, -20.0, 30.0, "pelvis world pitch held by the stance hip, deg"),
    "pelvis_gain": (0.871, 0.0, 10.0, "stance hip rest angle per rad of pelvis pitch error"),
    "pelvis_damping": (0.0696, 0.0, 1.0, "stance hip rest angle per rad/s of pelvis pitch rate, s"),
    "arm_swing": (0.6, 0.0, 2.0, "shoulder flexion per degree of swing thigh angle"),
    "speed0": (0.522, 0.0, 3.0, "initial forward speed, m/s"),
    "lean": (3.53, -5.0, 15.0, "initial forward lean of the whole body about the ankles, deg"),
}
N_EPS = 4

#: running (paper §III-B: a larger push gives running): found by `warp-ep walk-search --goal
#: run` (docs/walking.md): a push 5.6 times the walking push (32.8 mm for 0.12 s), stiffer springs,
#: a short lift-off and more forward lean; a flight phase of >= 40 ms on every stride
RUN_PARAMS = {
    "stiffness_scale": 2.65,
    "damping_scale": 2.4,
    "lift_time": 0.0931,
    "min_swing_time": 0.153,
    "push": 0.0328,
    "push_time": 0.119,
    "swing_hip": 32.6,
    "swing_hip_late": 28.2,
    "c_d": -0.143,
    "c_v": -0.287,
    "swing_knee": 60.0,
    "swing_knee_late": 4.46,
    "swing_ankle": 7.17,
    "stance_knee": 9.74,
    "stance_ankle": -4.25,
    "torso_lean": 12.8,
    "pelvis_pitch": 10.9,
    "pelvis_gain": 1.29,
    "pelvis_damping": 0.0724,
    "speed0": 1.62,
    "lean": 3.96,
}


def _values(params: dict, N: int) -> dict:
    return parameter_table("walk", WALK_PARAMS, params, N)


def arm_eps(model: Model, v: dict) -> np.ndarray:
    """The four EP postures (N, 4, n): standing legs, the arms swinging against the legs
    (the arm on the side of the stance leg forward while the other leg swings forward)."""
    N = len(v["arm_swing"])
    ep = np.repeat(np.repeat(model.q_initial[None, None, :], N_EPS, axis=1), N, axis=0)
    swing = v["arm_swing"] * v["swing_hip"] * DEG
    for e, stance in enumerate((0, 0, 1, 1)):
        for side, sign in (("r", 1.0), ("l", -1.0)):
            forward = sign if stance == 0 else -sign
            j = model.dof_index(f"{side}_shoulder_flex")
            ep[:, e, j] = np.clip(forward * swing, model.joint_lower[j], model.joint_upper[j])
            k = model.dof_index(f"{side}_elbow")
            ep[:, e, k] = np.clip(20 * DEG, model.joint_lower[k], model.joint_upper[k])
    return ep


def balance_targets(v: dict) -> tuple[np.ndarray, np.ndarray]:
    """Per-phase targets (N, 4, 7) and gains (N, 4) of the balance rule (kernels/simd_gait.py)."""
    N = len(v["c_d"])
    target = np.zeros((N, N_EPS, 7))
    for e in range(N_EPS):
        late = e % 2 == 1
        target[:, e, 0] = v["swing_hip_late" if late else "swing_hip"]
        target[:, e, 1] = v["swing_knee_late" if late else "swing_knee"]
        target[:, e, 2] = v["swing_ankle"]
        target[:, e, 3] = v["stance_knee"]
        target[:, e, 4] = v["stance_ankle"]
        target[:, e, 5] = v["torso_lean"]
        target[:, e, 6] = v["pelvis_pitch"]
    gain = np.stack([v["c_d"], v["c_v"], v["pelvis_gain"], v["pelvis_damping"]], axis=1)
    return target * DEG, gain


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
    eps = arm_eps(model, v)
    q0 = model.q_initial[None].repeat(N, axis=0)  # standing, leaning forward about the ankles
    for name in ("pelvis", "r_ankle", "l_ankle"):
        j = model.dof_index(name)
        q0[:, j] = np.clip(v["lean"] * DEG, model.joint_lower[j], model.joint_upper[j])
    q0[:, model.dof_index("base_z")] = 0.0
    q0[:, model.dof_index("base_z")] = standing_height(model, q0) + 0.002
    qd0 = np.zeros_like(q0)
    qd0[:, model.dof_index("base_x")] = v["speed0"]
    steps = lambda seconds: np.maximum(1, np.round(seconds / dt)).astype(np.int64)  # noqa: E731
    hold = np.stack([steps(v["lift_time"]), steps(v["min_swing_time"])] * 2, axis=1)
    spring = {name: s for s, name in enumerate(model.spring_names)}
    contact = {name: k for k, name in enumerate(model.contact_names)}
    batch = Batch.build(model, eps, q_initial=q0, qd_initial=qd0,
                        stiffness=model.spring_stiffness * v["stiffness_scale"][:, None],
                        damping=model.spring_damping * v["damping_scale"][:, None],
                        ramp_steps=steps(np.full(N, 0.2))[:, None].repeat(N_EPS, axis=1),
                        rest_mode="hold", labels={k: val for k, val in v.items()})
    batch.ep_hold_steps = hold
    batch.cycle_start = np.zeros(N, dtype=np.int64)
    push_contact = np.full((N, N_EPS), -1)
    push_spring = np.full((N, N_EPS), -1)
    push_contact[:, 0], push_spring[:, 0] = contact["r_heel"], spring["l_ankle"]
    push_contact[:, 2], push_spring[:, 2] = contact["l_heel"], spring["r_ankle"]
    batch.push_contact, batch.push_spring = push_contact, push_spring
    batch.push_amount = v["push"]
    batch.push_steps = np.round(v["push_time"] / dt).astype(np.int64)
    target, gain = balance_targets(v)
    batch.gait = build_gait_rule(model, stance=np.tile([0, 0, 1, 1], (N, 1)),
                                 switch_foot=np.tile([-1, 1, -1, 0], (N, 1)),
                                 target=target, gain=gain)
    batch.validate()
    return batch


@dataclass
class WalkRun:
    model: Model
    batch: Batch
    trajectory: Trajectory
    scores: dict
    options: dict


def foot_contacts(model: Model, traj: Trajectory, min_gap: float = 0.05,
                  min_touch: float = 0.02, chatter: float = 0.01) -> np.ndarray:
    """(N, F, 2) bool: right foot, left foot on the ground (heel or toe carries > 1 N).

    The penalty contact chatters: a loaded foot's force drops to zero for single time steps,
    and a toe grazing the ground at lift-off touches in 1 ms contacts, which a recording
    samples at random. So that the events do not depend on the recording rate: gaps up to
    ``chatter`` seconds are closed, then touches shorter than ``min_touch`` are dropped; then a
    foot bouncing on touchdown leaves the ground for a few milliseconds, and gaps shorter than
    ``min_gap`` seconds are closed so that one touchdown counts as one heel strike."""
    names = list(model.contact_names)
    force = np.nan_to_num(traj.contact_force)
    frame_dt = float(traj.t[1] - traj.t[0]) if len(traj.t) > 1 else 1.0
    frames = lambda seconds: int(np.ceil(seconds / frame_dt - 1e-9))  # noqa: E731
    feet = []
    for side in ("r", "l"):
        k = [names.index(f"{side}_heel"), names.index(f"{side}_toe")]
        on = force[:, :, k].sum(axis=-1) > 1.0
        on = _close_gaps(on, frames(chatter) - 1) if frames(chatter) > 1 else on
        on = _drop_short(on, frames(min_touch))
        feet.append(_close_gaps(on, frames(min_gap)))
    return np.stack(feet, axis=-1)


def _drop_short(on: np.ndarray, frames: int) -> np.ndarray:
    """Clear runs of True shorter than ``frames`` frames (N, F)."""
    out = on.copy()
    for i in range(on.shape[0]):
        edges = np.diff(np.concatenate(([0], on[i].astype(np.int8), [0])))
        for a, b in zip(np.flatnonzero(edges == 1), np.flatnonzero(edges == -1)):
            if b - a < frames:
                out[i, a:b] = False
    return out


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


#: shortest both-feet-off interval that counts as a flight phase, s (a person's running flight
#: lasts about 0.1 s; shorter gaps are a foot leaving just before the other lands)
MIN_FLIGHT = 0.04


def strides_with_flight(contacts: np.ndarray, frame_dt: float,
                        min_flight: float = MIN_FLIGHT) -> np.ndarray:
    """(N,) number of complete right-leg strides (heel strike to heel strike) that contain a
    flight phase: both feet off the ground for at least ``min_flight`` seconds without a break;
    ``contacts`` is (N, F, 2) sampled every ``frame_dt`` seconds."""
    need = max(1, int(np.ceil(min_flight / frame_dt - 1e-9)))
    out = np.zeros(contacts.shape[0], dtype=np.int64)
    for i, c in enumerate(contacts):
        strikes = heel_strikes(c[:, 0])
        airborne = (~c[:, 0] & ~c[:, 1]).astype(np.int8)
        for a, b in zip(strikes[:-1], strikes[1:]):
            edges = np.diff(np.concatenate(([0], airborne[a:b], [0])))
            runs = np.flatnonzero(edges == -1) - np.flatnonzero(edges == 1)
            out[i] += bool(runs.size and runs.max() >= need)
    return out


def run_walk(params: dict | None = None, *, model: Model | str = "humanoid-walk",
             duration: float = 12.0, dt: float = 1e-3, record_every: int = 10,
             device: str = "cpu", precision: str = "float32", workers: int = 1,
             ground: Ground | None = None, progress: bool = False) -> WalkRun:
    """Simulate and score N walkers."""
    model = get_model(model) if isinstance(model, str) else model
    batch = walk_batch(model, params or {}, dt=dt)
    hip_height = float(model.meta.get("hip_height_m", 0.53 * 1.75))
    # a walker whose pelvis drops to 60 % of its standing hip height has fallen
    scene = Scene(ground=ground or Ground(), fall=FallTest("pelvis", 0.6 * hip_height))
    traj = simulate(batch, scene, duration=duration, dt=dt, record_every=record_every,
                    device=device, precision=precision, workers=workers, progress=progress)
    angles = np.degrees(traj.q[:, :, [model.dof_index(f"r_{j}") for j in
                                       ("hip", "knee", "ankle")]])
    contacts = foot_contacts(model, traj)
    pelvis_x = traj.q[:, :, model.dof_index("base_x")]
    scores = score_gait(traj.t, np.nan_to_num(angles), contacts, np.nan_to_num(pelvis_x))
    fell = traj.status == 3
    scores["fell"] = fell.astype(float)
    frame_dt = float(traj.t[1] - traj.t[0]) if len(traj.t) > 1 else dt
    scores["flight_strides"] = strides_with_flight(contacts, frame_dt)
    last = np.array([np.flatnonzero(np.isfinite(traj.q[i, :, 0]))[-1] for i in range(len(traj))])
    scores["time_walked"] = traj.t[last]
    scores["status"] = traj.status
    options = dict(duration=duration, dt=dt, record_every=record_every, device=device,
                   precision=precision, workers=workers, ground=vars(scene.ground),
                   fall_body=scene.fall.body, fall_height=scene.fall.height)
    return WalkRun(model, batch, traj, scores, options)
