"""The paper's planar 3-DOF arm (Gu & Ballard Fig. 1 and 3): shoulder, elbow and wrist hinges in
a vertical plane under gravity, one damped spring per joint between the two segments it joins.

World frame: x forward, y to the left, z up; the shoulder is the origin and the arm moves in the
x-z plane. Every hinge turns about the body's -y axis, so a positive angle turns the distal
segment from +x towards +z (counter-clockwise seen from +y... i.e. flexion raises the arm).
Segment lengths, masses, centres of mass and inertias are de Leva / Drillis-Contini values for a
1.75 m, 70 kg adult (:mod:`warp_ep.models.anthropometry`).

Springs (paper Fig. 3) attach to the midpoints of the two segments meeting at a joint. A spring
through two midpoints is collinear with the joint when the joint is straight, where it has no
moment arm and cannot hold the joint, so each attachment sits ``moment_arm`` off the segment axis
on the flexor side, the way a muscle inserts on the bone's surface. The shoulder spring's upper
end is a point fixed on the trunk, below and behind the shoulder.
"""

from __future__ import annotations

import numpy as np

from . import anthropometry
from .builder import ModelBuilder
from .model import Model

DEG = np.pi / 180.0
HINGE_AXIS = (0.0, -1.0, 0.0)
TRUNK_POINT = (-0.0388, 0.0, -0.1449)  # 0.15 m from the shoulder, 15 deg behind the vertical
DEFAULT_K = 10000.0  # N/m; with the moment arms below this holds the arm against gravity
DEFAULT_B = 470.0  # N s/m; with T = 600 steps one speed peak, ~0.9 s reaches (see docs)


def build_arm3(height: float = 1.75, mass: float = 70.0, sex: str = "male",
               stiffness: float = DEFAULT_K, damping: float = DEFAULT_B,
               moment_arm: float = 0.03) -> Model:
    upper = anthropometry.segment("upper_arm", height, mass, sex)
    fore = anthropometry.segment("forearm", height, mass, sex)
    hand_len = anthropometry.LENGTH_FRACTION["hand"] * height
    hand = anthropometry.segment("hand", height, mass, sex, length=hand_len,
                                 inertia_length=anthropometry.hand_met3_length(hand_len))

    b = ModelBuilder("arm3")
    parent = -1
    pos = (0.0, 0.0, 0.0)
    radii = {"upper_arm": 0.045, "forearm": 0.035, "hand": 0.025}
    limits = {"shoulder": (-95 * DEG, 60 * DEG), "elbow": (0.0, 145 * DEG),
              "wrist": (-20 * DEG, 80 * DEG)}
    q0 = {"shoulder": -80 * DEG, "elbow": 20 * DEG, "wrist": 10 * DEG}
    ids = {}
    for joint, seg in (("shoulder", upper), ("elbow", fore), ("wrist", hand)):
        ids[joint] = b.add_body(
            joint, parent, axis=HINGE_AXIS, pos=pos, limits=limits[joint],
            mass=seg.mass, com=(seg.com, 0.0, 0.0),
            # body x is the segment's long axis, y medio-lateral (sagittal rotations), z the rest
            inertia=(seg.inertia_long, seg.inertia_sagittal, seg.inertia_frontal),
            capsule=((0.0, 0.0, 0.0), (seg.length, 0.0, 0.0), radii[seg.name]),
            q_initial=q0[joint])
        parent, pos = ids[joint], (seg.length, 0.0, 0.0)

    # Flexor-side midpoint attachments (local +z is the side a positive angle bends towards).
    mid = {j: s.length / 2 for j, s in (("shoulder", upper), ("elbow", fore), ("wrist", hand))}
    b.add_spring("shoulder", -1, TRUNK_POINT, ids["shoulder"],
                 (mid["shoulder"], 0.0, moment_arm), stiffness, damping)
    b.add_spring("elbow", ids["shoulder"], (mid["shoulder"], 0.0, moment_arm),
                 ids["elbow"], (mid["elbow"], 0.0, moment_arm), stiffness, damping)
    b.add_spring("wrist", ids["elbow"], (mid["elbow"], 0.0, moment_arm),
                 ids["wrist"], (mid["wrist"], 0.0, moment_arm), stiffness, damping)
    return b.build(
        end_effector=("wrist", (hand.length, 0.0, 0.0)),
        planar_axes=(0, 2),
        description="Planar 3-DOF arm of Gu & Ballard Fig. 1/3 (shoulder at the origin, x-z plane)",
        meta={"height_m": height, "mass_kg": mass, "sex": sex, "moment_arm_m": moment_arm,
              "reach_m": upper.length + fore.length + hand.length})
