"""Grasping with the 33-DOF humanoid's right arm and hand (paper §III-C, Fig. 10: "Humanoid
reaching and grasping the object").

The same four EPs as :mod:`warp_ep.grasp` -- reach, close, lift, release -- but the wrist is
carried by the arm's springs, and every arm posture comes from the motor planner
(:func:`warp_ep.plan.minimum_energy_posture`, Eq. 3: least potential energy with the palm on
the target), with the hand's fingers and the wrist held, as the paper plans the hand shape
separately from the arm:

* **grasp pose**: the palm centre on a point in front of the right shoulder at elbow height.
  Eq. 3 lets the upper arm hang and bends the elbow (~80 degrees), so the forearm is nearly
  level and, with the wrist at 0, the palm faces the body's midline (+y), thumb up, every
  finger flexing about the vertical: a side grasp of an upright cylinder. The cylinder is then
  placed from the hand's pose, as :func:`warp_ep.grasp.grasp_pose` places it for the
  ``hand-grasp`` model (its axis ``palm_gap`` + radius off the palm along the palm normal,
  ``mcp_offset`` proximal of the middle MCP joint, its top just under the thumb); the table
  is the plane under it.
* **reach**: the run starts still at an approach posture, planned for the palm ``APPROACH`` m
  back along the palm normal and 5 cm up, and the reach EP moves it to the grasp pose.
* **close**: the finger EPs inside the object (:func:`warp_ep.grasp.finger_closure`).
* **lift**: Eq. 3 for the wrist joint centre raised by ``lift`` (wrist held), then the two
  wrist angles that bring the palm back to its grasp orientation (least squares over a grid
  within the limits): a lift with the forearm tilting up would otherwise tip the cylinder.
* **release**: the lifted arm with the fingers open.

The object's weight is not in the planner's gravity-holding rest lengths (``rest_mode =
"hold"`` holds the body's own weight at each EP), so a held cylinder sags the arm slightly.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from . import plan as planner
from .errors import InputError
from .grasp import (APPROACH, THUMB_CLEARANCE, GraspPlan, finger_closure, grasp_values,
                    phase_timing)
from .models import Model, kinematics
from .objects import Cylinder

#: the planner holds these right-arm joints at 0 besides the hand's (model.meta["hand_dofs"])
HELD_WRIST = ("r_wrist_flex", "r_wrist_dev")
#: grasp pose of the palm centre relative to the right shoulder joint: forward, left, and
#: down to the elbow height (the segment lengths of the model scale it)
REACH_FORWARD = 0.35  # m in front of the shoulder
WRIST_GRID = 61  # samples per wrist angle of the lift's orientation fit


def _planning_model(model: Model, body: int, point) -> Model:
    """The model with the planner's end effector at ``point`` of ``body`` and the wrist held."""
    meta = dict(model.meta)
    meta["hand_dofs"] = list(meta["hand_dofs"]) + list(HELD_WRIST)
    return dataclasses.replace(model, end_effector_body=body,
                               end_effector_point=np.asarray(point, dtype=float), meta=meta)


def _plan(model: Model, targets: np.ndarray, q_start: np.ndarray, what: str) -> np.ndarray:
    result = planner.minimum_energy_posture(model, targets, q_start)
    if not result.reachable.all():
        i = int(np.flatnonzero(~result.reachable)[0])
        raise InputError(f"grasp.{what}[{i}]", targets[i].round(4).tolist(),
                         f"the arm cannot reach this point (residual "
                         f"{result.residual[i]:.3g} m)")
    return result.q


def _palm_frame(model: Model, q: np.ndarray):
    """Palm body rotation (N, 3, 3) and origin (N, 3) at postures q (N, n)."""
    palm = model.dof_index(model.meta["palm_centre"]["body"])
    rot, pos = kinematics.body_transforms(model, q)
    return rot[:, palm], pos[:, palm]


def _cylinder_from_hand(model: Model, q: np.ndarray, v: dict):
    """Cylinder axis (x, y) and top height under the thumb for the open hand at q (N, n)."""
    palm = model.dof_index(model.meta["palm_centre"]["body"])
    rot, pos = kinematics.body_transforms(model, q)
    normal = rot[:, palm][:, :, 1]  # the palm's normal: body y (faces +y in the grasp pose)
    a = np.einsum("nij,j->ni", rot[:, palm], model.capsule_from[palm]) + pos[:, palm]
    b = np.einsum("nij,j->ni", rot[:, palm], model.capsule_to[palm]) + pos[:, palm]
    surface = np.maximum(np.einsum("ni,ni->n", a, normal), np.einsum("ni,ni->n", b, normal))
    surface = surface + model.capsule_radius[palm]
    mcp = pos[:, model.dof_index("r_middle_mcp")]
    fingers = -rot[:, palm][:, :, 2]  # distal along the hand: body -z
    # the axis point: on the MCP row less mcp_offset, out along the normal to the surface plus
    # the gap plus the radius (the normal and the finger direction are nearly level)
    axis = (mcp - v["mcp_offset"][:, None] * fingers
            + (surface - np.einsum("ni,ni->n", mcp, normal)
               + v["palm_gap"] + v["radius"])[:, None] * normal)
    thumb = [j for j, name in enumerate(model.body_names) if name.startswith("r_thumb_")]
    lows = []
    for j in thumb:
        for p in (model.capsule_from[j], model.capsule_to[j]):
            lows.append(np.einsum("nij,j->ni", rot[:, j], p)[:, 2] + pos[:, j, 2]
                        - model.capsule_radius[j])
    top = np.min(lows, axis=0) - THUMB_CLEARANCE
    return axis[:, :2], top


def table_box(cylinder_start, table_height: float) -> dict:
    """The table under a humanoid grasp's cylinder, as a box obstacle for pictures and USD:
    0.3 x 0.35 m, its near corner under the cylinder, from the ground to ``table_height``."""
    x, y = float(cylinder_start[0]), float(cylinder_start[1])
    return {"kind": "box", "center": (x + 0.1, y - 0.1, 0.5 * table_height),
            "size": (0.3, 0.35, table_height)}


def _orient_wrist(model: Model, q: np.ndarray, target_rot: np.ndarray) -> np.ndarray:
    """q with the two wrist angles set to bring the palm's rotation closest (Frobenius) to
    ``target_rot`` (N, 3, 3), searched on a grid over the wrist's limits."""
    flex, dev = (model.dof_index(n) for n in HELD_WRIST)
    gf = np.linspace(model.joint_lower[flex], model.joint_upper[flex], WRIST_GRID)
    gd = np.linspace(model.joint_lower[dev], model.joint_upper[dev], WRIST_GRID)
    F, D = (g.ravel() for g in np.meshgrid(gf, gd, indexing="ij"))
    out = q.copy()
    for i in range(len(q)):
        Q = np.repeat(q[i][None], F.size, axis=0)
        Q[:, flex], Q[:, dev] = F, D
        rot, _ = _palm_frame(model, Q)
        best = np.argmin(((rot - target_rot[i]) ** 2).sum(axis=(1, 2)))
        out[i, flex], out[i, dev] = F[best], D[best]
    return out


def plan_humanoid_grasp(model: Model, params: dict, *, dt: float = 1e-3,
                        table_height: float | None = None) -> tuple[GraspPlan, float]:
    """The grasp plan of :mod:`warp_ep.grasp` for the humanoid, and the table height (m): by
    default the height that puts the default cylinder's top under the thumb at elbow height."""
    if model.meta.get("base") != "fixed" or "palm_centre" not in model.meta:
        raise InputError("model", model.name, "the humanoid grasp needs the fixed-base humanoid")
    v = grasp_values(params)
    N = len(v["depth"])
    palm_body = model.dof_index(model.meta["palm_centre"]["body"])
    palm_model = _planning_model(model, palm_body, model.meta["palm_centre"]["point"])
    _, pos0 = kinematics.body_transforms(model, model.q_initial[None])
    shoulder = pos0[0, model.dof_index("r_shoulder_flex")]
    elbow = pos0[0, model.dof_index("r_elbow")]
    q0 = np.repeat(model.q_initial[None], N, axis=0)

    # grasp pose: first at elbow height, then moved so that each cylinder's top (on the one
    # table) is under the thumb; the hand keeps its orientation to < 1 degree over such shifts
    palm_target = np.repeat([[shoulder[0] + REACH_FORWARD, shoulder[1], elbow[2]]], N, axis=0)
    q_open = _plan(palm_model, palm_target, q0, "grasp_pose")
    _, top = _cylinder_from_hand(model, q_open, v)
    if table_height is None:
        table_height = float(top[0] - v["height"][0])
    palm_target[:, 2] += table_height + v["height"] - top
    q_open = _plan(palm_model, palm_target, q_open, "grasp_pose")
    axis_xy, top = _cylinder_from_hand(model, q_open, v)

    rot_open, _ = _palm_frame(model, q_open)
    normal = rot_open[:, :, 1].copy()
    normal[:, 2] = 0.0
    normal /= np.linalg.norm(normal, axis=1, keepdims=True)
    approach_target = palm_target - APPROACH * normal + np.array([0.0, 0.0, 0.05])
    q_start = _plan(palm_model, approach_target, q_open, "approach")

    eps = np.zeros((N, 4, model.n_dof))
    centre = np.column_stack([axis_xy, table_height + 0.5 * v["height"]])
    closed = np.array([finger_closure(model, q_open[i], centre[i], v["radius"][i],
                                      0.5 * v["height"][i], v["depth"][i]) for i in range(N)])
    thumb = [j for j, name in enumerate(model.body_names) if name.startswith("r_thumb_")]
    no_thumb = v["thumb"] < 0.5
    closed[np.ix_(no_thumb, thumb)] = q_open[np.ix_(no_thumb, thumb)]
    wrist = model.dof_index("r_wrist_flex")
    wrist_model = _planning_model(model, wrist, np.zeros(3))
    wrist_pos = kinematics.body_transforms(model, closed)[1][:, wrist]
    lifted = _plan(wrist_model, wrist_pos + v["lift"][:, None] * np.array([0.0, 0.0, 1.0]),
                   closed, "lift")
    lifted = _orient_wrist(model, lifted, rot_open)
    hand = [model.dof_index(name) for name in model.meta["finger_springs"]]
    released = lifted.copy()
    released[:, hand] = q_open[:, hand]
    eps[:, 0], eps[:, 1], eps[:, 2], eps[:, 3] = q_open, closed, lifted, released
    ramp, hold, phase_start, duration = phase_timing(v, N, dt)
    cylinder = Cylinder(mass=v["mass"], radius=v["radius"], height=v["height"],
                        position=centre)
    return GraspPlan(eps, q_start, cylinder, v, ramp, hold, phase_start, duration), table_height
