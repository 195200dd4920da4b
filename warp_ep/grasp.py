"""Grasping (paper §III-C): reach to a cylinder, set the finger EPs inside it, close, lift,
hold, release -- batched, with the hand on a moving wrist base (``hand-grasp``).

One grasp is four EPs, each set on time (``ep_hold_steps``):

0. **reach**: the wrist slides from its start (``approach`` m back along -y, the palm's
   normal, and 5 cm up) to the grasp pose, fingers open; the palm faces the cylinder, whose
   axis is ``palm_gap`` m beyond the palm surface (plus the cylinder radius), the thumb above
   the cylinder's top;
1. **close**: the finger EPs are set *inside* the object (paper §III-C): each digit's joints,
   proximal to distal, flex until their own phalanx would touch a cylinder ``depth`` m
   smaller than the real one (radius and top both shrunk, :func:`finger_closure`), so the
   springs keep pressing when the real surface stops the fingers. How hard they press is set
   by the finger stiffness K (``finger_k_scale`` times the hand's defaults);
2. **lift**: the wrist rises ``lift`` m, then stays for ``hold`` s;
3. **release**: the fingers go back to open; the cylinder falls onto the table.

:func:`run_grasp` simulates a batch (the free cylinder on a table, kernels/free_body.py and
kernels/object_contacts.py) and scores it (:func:`warp_ep.scores.grasp.score_grasp`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .batch import Batch, Ground, simulate
from .errors import InputError
from .models import Model, get_model, kinematics
from .objects import Cylinder, HandContact, default_table
from .scene import Scene
from .scores.grasp import score_grasp
from .trajectory import Trajectory
from .validate import parameter_table

#: grasp parameters: name -> (default, low, high, doc); found by `warp-ep sweep
#: sweeps/grasp_search.toml` (docs/grasping.md)
GRASP_PARAMS = {
    "finger_k_scale": (8.0, 0.01, 100.0, "factor on the 14 finger springs' default K"),
    "finger_b_scale": (1.0, 0.0, 100.0, "factor on the 14 finger springs' B (1: the default "
                       "damping ratio, 0.7, at any finger_k_scale)"),
    "depth": (0.03, 0.0, 0.05, "how far inside the object the finger EPs are set, m"),
    "mass": (0.4, 0.01, 5.0, "cylinder mass, kg"),
    "radius": (0.02, 0.01, 0.06, "cylinder radius, m"),
    "height": (0.12, 0.04, 0.3, "cylinder height, m"),
    "friction": (1.0, 0.0, 3.0, "mu of the hand-cylinder contacts"),
    "palm_gap": (0.005, 0.0, 0.05, "gap between palm and cylinder at the grasp pose, m"),
    "mcp_offset": (0.015, -0.05, 0.08, "cylinder axis this far proximal of the MCP row, m"),
    "thumb": (0.0, 0.0, 1.0, "1: the thumb closes too (on this hand it presses on the top)"),
    "close_time": (0.3, 0.01, 2.0, "ramp T of the closing EP (Eq. 8), s; lift 0.3 s later"),
    "lift_time": (1.5, 0.05, 3.0, "ramp T of the lift EP (Eq. 8), s"),
    "lift": (0.15, 0.0, 0.5, "how high the wrist rises, m"),
    "hold": (1.5, 0.0, 10.0, "how long the lifted cylinder is held, s"),
}
#: phase timing, s: (ramp T of Eq. 8, time until the next EP is set)
TIMING = {"reach": (0.4, 0.6), "close": (0.3, 0.6), "lift": (0.6, None), "release": (0.2, None)}
APPROACH = 0.12  # m, start of the reach behind the grasp pose (along -y)
TABLE_HEIGHT = 0.0
THUMB_CLEARANCE = 0.004  # m, thumb capsule above the cylinder's top at the grasp pose
CYLINDER_X = 0.0  # the cylinder's axis, world
CYLINDER_Y = 0.0


def grasp_values(params: dict, n: int | None = None) -> dict:
    """Every grasp parameter as an (N,) array, validated (errors name field and value)."""
    if n is None:
        n = max([np.size(v) for v in params.values()] + [1])
    return parameter_table("grasp", GRASP_PARAMS, params, n)


# ---- geometry of the plan (host NumPy, the same tests as kernels/object_contacts.py) ------
def _segment_parameter(a, b, half):
    """s in [0, 1] of the point of segments a-b (..., 3) nearest the axis segment
    (0, 0, -half)-(0, 0, half) (..., ): Ericson's segment-segment closest points."""
    d1 = b - a
    d2 = np.zeros_like(a)
    d2[..., 2] = 2 * half
    r = a.copy()
    r[..., 2] += half
    A, E = np.einsum("...i,...i", d1, d1), np.einsum("...i,...i", d2, d2)
    F, C = np.einsum("...i,...i", d2, r), np.einsum("...i,...i", d1, r)
    Bv = np.einsum("...i,...i", d1, d2)
    denom = A * E - Bv * Bv
    with np.errstate(divide="ignore", invalid="ignore"):
        s = np.where(denom > 1e-12, np.clip((Bv * F - C * E) / denom, 0, 1), 0.0)
        t = (Bv * s + F) / E
        s = np.where(t < 0, np.clip(-C / A, 0, 1), np.where(t > 1, np.clip((Bv - C) / A, 0, 1),
                                                             s))
    return np.where(A > 1e-12, s, 0.0)


def capsule_cylinder_distance(a, b, capsule_radius, radius, half):
    """Signed gap (m) between capsules a-b (cylinder frame, axis z, centre 0) and the solid
    cylinder: < 0 when they overlap."""
    s = _segment_parameter(a, b, half)
    x = a + s[..., None] * (b - a)
    rho = np.hypot(x[..., 0], x[..., 1])
    az = np.abs(x[..., 2])
    dr, dz = rho - radius, az - half
    outside = np.hypot(np.maximum(dr, 0), np.maximum(dz, 0))
    inside = np.minimum(np.maximum(dr, dz), 0)
    return outside + inside - capsule_radius


def finger_closure(model: Model, q: np.ndarray, centre, radius: float, half: float,
                   depth: float, n_grid: int = 241) -> np.ndarray:
    """The posture q (n,) with each digit's joints flexed, proximal to distal, until its own
    phalanx touches the cylinder shrunk by ``depth`` (radius - depth, half height - depth),
    centred at ``centre`` (upright); a joint that never touches stops at its upper limit."""
    q = np.array(q, dtype=float)
    centre = np.asarray(centre, dtype=float)
    digits = sorted({name.split("_")[0] for name in model.meta["fingertips"]})
    prefix = model.meta.get("finger_prefix", "")  # the humanoid's right hand: "r_"
    for digit in digits:
        for j, name in enumerate(model.body_names):
            if not name.startswith(prefix + digit + "_"):
                continue
            grid = np.linspace(model.joint_lower[j], model.joint_upper[j], n_grid)
            Q = np.repeat(q[None, :], n_grid, axis=0)
            Q[:, j] = grid
            rot, pos = kinematics.body_transforms(model, Q)
            a = kinematics.point_world(rot, pos, j, model.capsule_from[j]) - centre
            b = kinematics.point_world(rot, pos, j, model.capsule_to[j]) - centre
            gap = capsule_cylinder_distance(a, b, model.capsule_radius[j], radius - depth,
                                            half - depth)
            touching = np.flatnonzero(gap <= 0)
            q[j] = grid[touching[0]] if touching.size else grid[-1]
    return q


def grasp_pose(model: Model, radius: float, height: float, palm_gap: float,
               mcp_offset: float) -> np.ndarray:
    """Wrist position (3,) that puts the palm ``palm_gap`` from the cylinder's side, its axis
    ``mcp_offset`` proximal of the middle finger's MCP joint, and the thumb just above its top
    (cylinder standing on the table at CYLINDER_X, CYLINDER_Y)."""
    q = model.q_initial.copy()
    rot, pos = kinematics.body_transforms(model, q)
    palm = model.dof_index("wrist_flex")
    a = kinematics.point_world(rot, pos, palm, model.capsule_from[palm])
    b = kinematics.point_world(rot, pos, palm, model.capsule_to[palm])
    palm_surface_y = max(a[1], b[1]) + model.capsule_radius[palm]
    mcp_x = pos[model.dof_index("middle_mcp"), 0]
    thumb = [j for j, n in enumerate(model.body_names) if n.startswith("thumb_")]
    thumb_low = min(min(kinematics.point_world(rot, pos, j, p)[2] for p in
                        (model.capsule_from[j], model.capsule_to[j])) - model.capsule_radius[j]
                    for j in thumb)
    top = TABLE_HEIGHT + height
    return np.array([CYLINDER_X - (mcp_x - mcp_offset),
                     CYLINDER_Y - (palm_surface_y + palm_gap + radius),
                     top + THUMB_CLEARANCE - thumb_low])


@dataclass
class GraspPlan:
    """Per instance: the four EP postures, the cylinder, the phase steps."""

    eps: np.ndarray  # (N, 4, n)
    q_start: np.ndarray  # (N, n)
    cylinder: Cylinder
    values: dict
    ramp_steps: np.ndarray  # (N, 4)
    hold_steps: np.ndarray  # (N, 4)
    phase_start: dict  # phase name -> time (s) its EP is set
    duration: float


def phase_timing(v: dict, N: int, dt: float):
    """Ramp and hold steps (N, 4) of the four EPs, the phases' start times (s) and the run's
    duration, from the timing parameters (one clock for the whole batch)."""
    steps = {k: (max(1, round(r / dt)), None if h is None else max(1, round(h / dt)))
             for k, (r, h) in TIMING.items()}
    lift_ramp = np.maximum(1, np.round(v["lift_time"] / dt)).astype(np.int64)
    lift_hold = lift_ramp + np.round(v["hold"] / dt).astype(np.int64)
    close_ramp = np.maximum(1, np.round(v["close_time"] / dt)).astype(np.int64)
    close_hold = close_ramp + steps["close"][1] - steps["close"][0]
    if np.ptp(lift_hold) > 0 or np.ptp(close_hold) > 0:
        raise InputError("grasp.hold", v["hold"].tolist(), "hold, lift_time and close_time "
                         "must be the "
                         "same for every instance of a run (the phases share one clock)")
    ramp = np.array([[steps[k][0] for k in TIMING]] * N, dtype=np.int64)
    ramp[:, 1], ramp[:, 2] = close_ramp, lift_ramp
    hold = np.zeros((N, 4), dtype=np.int64)
    hold[:, 0], hold[:, 1] = steps["reach"][1], close_hold
    hold[:, 2] = lift_hold
    hold[:, 3] = 0
    t_lift = (steps["reach"][1] + int(close_hold[0])) * dt
    t_release = t_lift + float(lift_hold[0]) * dt
    duration = t_release + 1.5
    return ramp, hold, {"reach": 0.0, "close": steps["reach"][1] * dt, "lift": t_lift,
                        "hold": t_lift + float(lift_ramp[0]) * dt, "release": t_release}, duration


def plan_grasp(model: Model, params: dict, *, dt: float = 1e-3) -> GraspPlan:
    v = grasp_values(params)
    N = len(v["depth"])
    n = model.n_dof
    base = [model.dof_index(k) for k in ("base_x", "base_y", "base_z")]
    eps = np.zeros((N, 4, n))
    q_start = np.zeros((N, n))
    for i in range(N):
        wrist = grasp_pose(model, v["radius"][i], v["height"][i], v["palm_gap"][i],
                           v["mcp_offset"][i])
        open_q = model.q_initial.copy()
        open_q[base] = wrist
        centre = (CYLINDER_X, CYLINDER_Y, TABLE_HEIGHT + 0.5 * v["height"][i])
        closed = finger_closure(model, open_q, centre, v["radius"][i], 0.5 * v["height"][i],
                                v["depth"][i])
        if v["thumb"][i] < 0.5:
            thumb = [j for j, name in enumerate(model.body_names) if name.startswith("thumb_")]
            closed[thumb] = open_q[thumb]
        lifted = closed.copy()
        lifted[base[2]] += v["lift"][i]
        released = open_q.copy()
        released[base[2]] += v["lift"][i]
        eps[i] = [open_q, closed, lifted, released]
        q_start[i] = open_q
        q_start[i, base[1]] -= APPROACH
        q_start[i, base[2]] += 0.05
    ramp, hold, phase_start, duration = phase_timing(v, N, dt)
    cylinder = Cylinder(mass=v["mass"], radius=v["radius"], height=v["height"],
                        position=np.stack([np.full(N, CYLINDER_X), np.full(N, CYLINDER_Y),
                                           TABLE_HEIGHT + 0.5 * v["height"]], axis=1))
    return GraspPlan(eps, q_start, cylinder, v, ramp, hold, phase_start, duration)


def grasp_batch(model: Model, plan: GraspPlan) -> Batch:
    fingers = np.isin(model.spring_names, model.meta["finger_springs"])
    v = plan.values
    K = np.where(fingers, model.spring_stiffness * v["finger_k_scale"][:, None],
                 model.spring_stiffness)
    # B ~ sqrt(K) keeps each finger joint's damping ratio at the hand's default (0.7)
    B = np.where(fingers, model.spring_damping
                 * (v["finger_b_scale"] * np.sqrt(v["finger_k_scale"]))[:, None],
                 model.spring_damping)
    batch = Batch.build(model, plan.eps, q_initial=plan.q_start, stiffness=K, damping=B,
                        ramp_steps=plan.ramp_steps, rest_mode="hold",
                        labels={k: val for k, val in v.items()})
    batch.ep_hold_steps = plan.hold_steps
    return batch


@dataclass
class GraspRun:
    model: Model
    batch: Batch
    plan: GraspPlan
    trajectory: Trajectory
    scores: dict
    options: dict


def run_grasp(params: dict | None = None, *, model: Model | str = "hand-grasp",
              dt: float = 5e-4, record_every: int = 20, device: str = "cpu",
              precision: str = "float32", workers: int = 1, duration: float | None = None,
              table: Ground | None = None, hand_contact: HandContact | None = None,
              progress: bool = False) -> GraspRun:
    """Plan, simulate and score a batch of grasps (N from the longest parameter array).
    ``hand_contact`` overrides the hand-cylinder contact law (its friction must then agree
    with the ``friction`` parameter)."""
    model = get_model(model) if isinstance(model, str) else model
    if "finger_springs" not in model.meta:
        raise InputError("model", model.name, "grasping needs the hand-grasp or the "
                         "(fixed-base) humanoid model")
    table_height = TABLE_HEIGHT
    if "base" in model.meta:  # the humanoid: its arm carries the hand
        from .grasp_humanoid import plan_humanoid_grasp
        plan, table_height = plan_humanoid_grasp(model, params or {}, dt=dt)
    else:
        plan = plan_grasp(model, params or {}, dt=dt)
    batch = grasp_batch(model, plan)
    table = table or default_table(table_height)
    # one contact law per run: the friction of the first instance (laws are per shape)
    friction = float(plan.values["friction"][0])
    if np.ptp(plan.values["friction"]) > 0:
        raise InputError("grasp.friction", plan.values["friction"].tolist(),
                         "must be one value per run (the contact law is shared)")
    contact = hand_contact or HandContact(friction=friction)
    if contact.friction != friction:
        raise InputError("hand_contact.friction", contact.friction,
                         f"differs from the grasp parameter friction={friction}")
    duration = plan.duration if duration is None else duration
    scene = Scene(cylinder=plan.cylinder, table=table, hand_contact=contact)
    traj = simulate(batch, scene, duration=duration, dt=dt, record_every=record_every,
                    device=device, precision=precision, workers=workers, progress=progress)
    scores = score_grasp(traj, plan.phase_start, model=model, lift=plan.values["lift"],
                         height=plan.values["height"], table_height=table_height,
                         mass=plan.values["mass"])
    options = dict(duration=duration, dt=dt, record_every=record_every, device=device,
                   precision=precision, workers=workers, table=vars(table),
                   hand_contact=vars(contact), phase_start=plan.phase_start,
                   table_height=table_height,
                   shape_names=contact.shapes(model)["names"])
    return GraspRun(model, batch, plan, traj, scores, options)
