"""The grasping hand: the 14-DOF hand of :mod:`warp_ep.models.hand` on a moving wrist base.

18 DOF: three spring-driven slides (world x, y, z) stand in for the arm that carries the
wrist, then the wrist-flexion hinge (the palm body) and the 14 finger joints. The hand is
posed for a side grasp of an upright cylinder, thumb up: hand frame ``H`` (x distal, y radial,
z dorsal) = world ``(x, z, -y)``, so the fingers point along world +x, the palm faces world
+y, and every finger flexes about the vertical (closing from +x towards +y). The wrist hinge is
about the vertical too, so the weight of a held object loads the slides, not the wrist.

Each slide has one spring from a point 1 m behind it on its parent (length ``1 + q``, moment
arm 1, so K is in N/m); default K = 3000 N/m (a 0.4 kg object sags the base by 1.3 mm),
B = 100 N s/m (about 0.9 of critical with the hand and object). Finger and wrist springs are
the hand's defaults (:mod:`warp_ep.models.hand`), scaled by ``finger_stiffness_scale`` /
``finger_damping_scale`` on the 14 finger springs.

This stands in for the humanoid's arm (see docs/grasping.md): the 33-DOF humanoid's reach
planner places the wrist, but the lift and the hold need the arm's springs to carry the
object too, which this model reduces to the three base springs.
"""

from __future__ import annotations

import numpy as np

from ..errors import ModelError
from . import anthropometry
from .builder import ModelBuilder
from .hand import (DEG, FLEXION_AXIS, WRIST_FLEX_LIMITS_DEG, WRIST_STIFFNESS, SpringPlan,
                   add_fingers, add_planned_springs, hand_geometry, hinge_spring_points)
from .model import PRISMATIC, Model

#: hand frame H in the world (columns: H's x, y, z): fingers +x, thumb up, palm facing +y
HAND_IN_WORLD = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]])
SLIDES = (("base_x", (1.0, 0.0, 0.0)), ("base_y", (0.0, 1.0, 0.0)), ("base_z", (0.0, 0.0, 1.0)))
BASE_STIFFNESS = 3000.0  # N/m
BASE_DAMPING = 100.0  # N s/m
BASE_RANGE = 1.0  # m, each slide's travel either way


def build_grasp_hand(height: float = 1.75, mass: float = 70.0, sex: str = "male",
                     base_stiffness: float = BASE_STIFFNESS,
                     base_damping: float = BASE_DAMPING,
                     finger_stiffness_scale: float = 1.0,
                     finger_damping_scale: float = 1.0) -> Model:
    """The hand on three spring-driven slides (module docstring); q = 0 puts the wrist at the
    world origin. End effector: the palm centre."""
    for name, value in (("base_stiffness", base_stiffness), ("base_damping", base_damping),
                        ("finger_stiffness_scale", finger_stiffness_scale),
                        ("finger_damping_scale", finger_damping_scale)):
        if not (np.isfinite(value) and value >= 0):
            raise ModelError(f"{name}={value!r} must be finite and >= 0")
    geom = hand_geometry(height, mass, sex)
    b = ModelBuilder("hand-grasp")
    parent = -1
    for name, axis in SLIDES:
        parent = b.add_body(name, parent, joint_type=PRISMATIC, axis=axis,
                            limits=(-BASE_RANGE, BASE_RANGE))
    limits = (WRIST_FLEX_LIMITS_DEG[0] * DEG, WRIST_FLEX_LIMITS_DEG[1] * DEG)
    palm = b.add_body("wrist_flex", parent, axis=FLEXION_AXIS, rot=HAND_IN_WORLD,
                      limits=limits, mass=geom.palm_mass, com=geom.palm_com,
                      inertia=geom.palm_inertia, capsule=geom.palm_capsule)
    forearm_point = HAND_IN_WORLD @ np.array(
        [-0.5 * anthropometry.LENGTH_FRACTION["forearm"] * height, 0.0, 0.0])
    wrist = hinge_spring_points(np.zeros(3), HAND_IN_WORLD, FLEXION_AXIS, limits, forearm_point,
                                geom.palm_com * [1.0, 0.0, 0.0], parent_share=0.2)
    load_scale = (mass / 70.0) * (height / 1.75)
    plans = [SpringPlan("wrist_flex", parent, wrist.point_parent, palm, wrist.point_child, palm,
                        wrist.moment_arm, wrist.rest_moment_arm,
                        joint_stiffness=WRIST_STIFFNESS * load_scale)]
    finger_plans, tips = add_fingers(b, palm, geom)
    plans += finger_plans
    ee = ("wrist_flex", tuple(geom.palm_centre))
    scale_k = {p.name: None for p in finger_plans}
    rest_k = add_planned_springs(b, plans, end_effector=ee)
    # finger springs scaled after the defaults are known (add_planned_springs set them)
    for spring in b._springs:
        if spring.name in scale_k:
            spring.stiffness *= finger_stiffness_scale
            spring.damping *= finger_damping_scale
    for k, (name, axis) in enumerate(SLIDES):
        behind = -np.asarray(axis)  # 1 m behind the slide, on its parent (world for base_x)
        b.add_spring(name, k - 1, behind, k, (0.0, 0.0, 0.0), base_stiffness, base_damping)
    return b.build(
        end_effector=ee,
        description="The 14-DOF hand of Gu & Ballard Fig. 4 on a wrist hinge carried by three "
                    "spring-driven slides (grasping)",
        meta={"height_m": height, "mass_kg": mass, "sex": sex, "hand_length_m": geom.length,
              "ground_z": 0.0,  # the table top of the grasp task (warp_ep.grasp)
              "hand_mass_kg": geom.mass, "hand_in_world": HAND_IN_WORLD.tolist(),
              "finger_stiffness_scale": finger_stiffness_scale,
              "finger_damping_scale": finger_damping_scale,
              "base_stiffness": base_stiffness, "base_damping": base_damping,
              "palm_centre": {"body": "wrist_flex", "point": geom.palm_centre.tolist()},
              "fingertips": {k: {"body": v[0], "point": list(v[1])} for k, v in tips.items()},
              "finger_springs": [p.name for p in finger_plans],
              "joint_stiffness_peak": {k: v * (finger_stiffness_scale if k in scale_k else 1)
                                       for k, v in rest_k["peak"].items()}})
