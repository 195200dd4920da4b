"""The paper's 33-DOF humanoid (Gu & Ballard §III, Fig. 4), on a fixed or a planar base.

Degrees of freedom (body index == joint index; ``base="planar"`` puts ``base_x``, ``base_z``,
``pelvis`` first, shifting the rest by 3)::

     0 r_hip   1 r_knee   2 r_ankle   3 l_hip   4 l_knee   5 l_ankle          legs (sagittal)
     6 torso                                                                  lean at the waist
     7 r_shoulder_flex  8 r_shoulder_abd  9 r_shoulder_rot  10 r_elbow
    11 r_wrist_flex    12 r_wrist_dev                                         right arm
    13 r_thumb_mcp 14 r_thumb_ip  15-17 r_index_mcp/pip/dip  18-20 r_middle_*
    21-23 r_ring_*  24-26 r_little_*                                          right hand (14)
    27 l_shoulder_flex 28 l_shoulder_abd 29 l_shoulder_rot 30 l_elbow
    31 l_wrist_flex    32 l_wrist_dev                                         left arm

A body is named after the joint that moves it: ``r_hip`` is the right thigh, ``r_knee`` the
shank, ``r_ankle`` the foot, ``torso`` the upper trunk (with the head), ``r_shoulder_rot`` the
upper arm, ``r_elbow`` the forearm, ``r_wrist_dev`` the hand (the right palm carries the
fingers; the left hand is one rigid segment, fingers included). ``r_shoulder_flex``,
``r_shoulder_abd`` and ``r_wrist_flex`` (and their left twins) are massless frames of the 3-DOF
shoulders and 2-DOF wrists, all at the joint centre.

World: x forward, y left, z up, gravity -z. At q = 0 the body stands upright, arms hanging with
the palms facing the thighs (thumbs forward), fingers straight, soles at z = 0.

* ``base="fixed"``: the pelvis is welded to the world with the hip joint centres at 0.530 H;
  the legs hang from it and reach the ground exactly (0.245 + 0.246 + 0.039 = 0.530). The pelvis
  is then no body: its mass (de Leva's lower trunk) is in ``meta["base_mass_kg"]`` and the
  model's ``total_mass`` is the body mass less that. 33 DOF.
* ``base="planar"``: a sagittal floating base, massless slides ``base_x`` (+x) and ``base_z``
  (+z, so q = 0 stands on the ground), then the pitch hinge ``pelvis`` (+y, positive tilts the
  pelvis forward) whose body is the pelvis. No springs on the base. 36 DOF, 33 springs.

Sign conventions (all angles are the joint coordinates q, radians; 0 = upright standing):
flexion / dorsiflexion positive, as the normative gait data of ``REFERENCES.md``. Hip: axis -y
(flexion swings the thigh forward); knee: +y (flexion swings the shank back); ankle: -y
(dorsiflexion lifts the toes); torso: +y (forward lean positive). Shoulder flexion: -y (arm
forward and up); abduction: -x right / +x left (arm out sideways); rotation about the humeral
long axis: +z right / -z left (internal rotation positive); elbow: -y (flexion positive); wrist
flexion: +x right / -x left (hand towards the palm); wrist deviation: -y (radial deviation,
towards the thumb, positive). Fingers: see :mod:`warp_ep.models.hand` (flexion positive). The
anatomical sagittal leg angles of gait analysis are thus simply ``q`` in degrees: hip = thigh
relative to the pelvis, knee = shank relative to the thigh, ankle = foot relative to the shank
with 0 at the standing posture (:func:`sagittal_leg_angles`).

Anthropometry (``REFERENCES.md``; :mod:`warp_ep.models.anthropometry`): de Leva (1996) masses,
centres of mass and radii of gyration; Drillis & Contini lengths (fractions of H: thigh 0.245,
shank 0.246, foot 0.152, ankle height 0.039, hip height 0.530, shoulder height 0.818,
shoulder width 0.259, upper arm 0.186, forearm 0.146, hand 0.108). Trunk: de Leva's trunk
(C7 - mid-hip, 43.46 % [42.57 %] of body mass) is split with de Leva's own three sub-segments
(his Table 4, approx.): lower trunk (mid-hip - omphalion, 11.17 % [12.47 %]) = the pelvis;
middle (omphalion - xiphoid, 16.33 % [14.65 %]) + upper trunk (xiphoid - suprasternale,
15.96 % [15.45 %]) = the upper trunk body, to which the passive head (6.94 % [6.68 %],
vertex - C7) is added by the parallel-axis theorem. The sub-segment lengths (145.7, 215.5,
170.7 mm [181.5, 205.3, 142.5 mm] of a 1741 [1735] mm body) stack up from the hip joint
centres: the waist (torso hinge) sits at the omphalion, 0.084 H above them. The hip joint
centres are 0.100 H apart (a modelling assumption, approx.). The ankle is above a point 20 % of
the foot length in front of the heel; the foot's centre of mass is at de Leva's 44.15 %
[40.14 %] from the heel, half the ankle height above the sole.

Joint limits (degrees; AAOS normal ranges of motion, approx.): hip -30..120 (extension 30,
flexion 120), knee 0..140, ankle -50..20 (plantarflexion 50, dorsiflexion 20), torso -25..80
(thoracolumbar extension 25, flexion 80), shoulder rotation -90..70 (external 90, internal
70), elbow 0..145, wrist flexion -70..80, wrist deviation -30..20 (ulnar 30, radial 20);
fingers in :mod:`warp_ep.models.hand`. Narrowed: shoulder flexion -30..130 (human -60..180) and
shoulder abduction -30..75 (human 0..180, here with 30 of adduction across the body). One
spring's length is monotone over at most half a turn, so no range may exceed 170 degrees (5
degrees kept off each dead pose; flexion keeps 10 so that overshoots do not flip it), and the
flexion-abduction-rotation chain is singular (gimbal lock: the humeral axis lines up with the
flexion axis, and the massless frames between let the two spin against each other with no
inertia) at 90 degrees of abduction, which the 75-degree limit and a high-centred abduction
spring keep away from. Elevation above the shoulder is by flexion (to 130).

Springs: one per DOF (paper Fig. 3), spanning exactly that joint. Each starts from nominal
points on the two bodies it joins, which :func:`~warp_ep.models.hand.hinge_spring_points` turns
about the joint axis until the points are 90 degrees apart (seen along the axis) at the
spring's centre angle (:func:`~warp_ep.models.hand.spring_centre`, halfway between the
mid-range and the rest posture q = 0 as far as the limits allow), so that the length is
strictly monotone over the limits with the dead poses (spring through the axis, or shortest)
beyond them. Nominal points: segment midpoints for the hip (a pelvis point 0.10 H/1.75 above
the hip joint to mid-thigh) and ankle (mid-shank to mid-foot), a pelvis point 0.6 of the way
down from the waist to mid upper trunk for the torso, a trunk point 0.15 m below the shoulder
to a 0.10 m lever on the flexion frame, short levers (0.06 / 0.12 m) on the two massless
shoulder frames, points 0.05 m in front of the humeral axis (at the shoulder and at mid upper
arm) for rotation, mid-forearm to a 0.04 m lever for wrist flexion, a 0.04 m lever to the hand
for deviation. The knee and elbow, which rest at a limit (straight), get an extensor-side lever
instead: from mid-thigh (mid upper arm) to a point on the shank (forearm) that points back up
the thigh (upper arm) a quarter of its length, like a long patella (olecranon) -- a flexor
between two midpoints would be nearly dead at the straight rest posture (little stiffness
there, and a fast shoulder or hip swing flips it past the dead pose: in a test of 40 reaches
midpoint springs flipped the elbow in 15, these in none).

Default spring constants: each joint's rotational stiffness ``K (dl/dq)^2`` peaks, over its
limits, at :data:`JOINT_STIFFNESS` (N m/rad for 70 kg and 1.75 m, scaled by mass x height), and
is critically damped against the joint's effective inertia at q = 0 (other joints free, base
locked); the stiffness at q = 0 is in ``meta["joint_stiffness_at_rest"]`` (hips 260, knees
1760, ankles 560, torso 270 N m/rad; the ankles' more than the m g h / 2 each of them needs
to hold the standing body up).
Fingers as in :mod:`warp_ep.models.hand` (35 Hz). ``stiffness`` / ``damping`` override them: a
scalar for every spring or ``{spring name: value}`` (spring names = joint names).

End effector: the right index fingertip (``meta["palm_centre"]`` names the palm centre, for
grasps). Contact spheres: ``r_heel``, ``r_toe``, ``l_heel``, ``l_toe`` (bottoms at z = 0 at
q = 0; 25 / 20 mm radius at the back of the heel and the tip of the toes) and, with the fixed
base only (see ``finger_contacts``), the five right fingertips ``r_<digit>_tip``.
"""

from __future__ import annotations

import numpy as np

from ..errors import InputError
from . import anthropometry
from .builder import ModelBuilder
from .hand import (EXTENSOR_LEVER, SpringPlan, add_fingers, add_planned_springs,
                   hand_geometry, hinge_spring_points)
from .model import PRISMATIC, Model

DEG = np.pi / 180.0
BASES = ("fixed", "planar")

#: de Leva (1996) Table 4 trunk sub-segments: mass %, COM % from the cranial end,
#: radii of gyration % (sagittal, transverse, longitudinal), length mm (of a 1741 / 1735 mm body)
DE_LEVA_TRUNK = {
    "male": {"lower": (11.17, 61.15, 61.5, 55.1, 58.7, 145.7),
             "middle": (16.33, 45.02, 48.2, 38.3, 46.8, 215.5),
             "upper": (15.96, 50.66, 50.5, 32.0, 46.5, 170.7)},
    "female": {"lower": (12.47, 49.20, 43.3, 40.2, 44.4, 181.5),
               "middle": (14.65, 45.12, 43.3, 35.4, 41.5, 205.3),
               "upper": (15.45, 50.50, 46.6, 31.4, 44.9, 142.5)},
}
DE_LEVA_STATURE_MM = {"male": 1741.0, "female": 1735.0}
HEAD_LENGTH_MM = {"male": 242.9, "female": 243.7}  # de Leva, vertex - C7
HIP_SEPARATION = 0.100  # fraction of H between the hip joint centres (approx.)
HEEL_FRACTION = 0.20  # heel behind the ankle, fraction of the foot length (approx.)

#: joint limits, degrees (see the module docstring)
LIMITS_DEG = {
    "hip": (-30.0, 120.0), "knee": (0.0, 140.0), "ankle": (-50.0, 20.0),
    "torso": (-25.0, 80.0),
    "shoulder_flex": (-30.0, 130.0), "shoulder_abd": (-30.0, 75.0),
    "shoulder_rot": (-90.0, 70.0), "elbow": (0.0, 145.0),
    "wrist_flex": (-70.0, 80.0), "wrist_dev": (-30.0, 20.0),
}
#: human ranges the limits above were narrowed from (degrees)
HUMAN_RANGE_DEG = {"shoulder_flex": (-60.0, 180.0), "shoulder_abd": (0.0, 180.0)}
#: default joint stiffness, N m/rad for 70 kg, 1.75 m (scaled by mass x height)
JOINT_STIFFNESS = {
    "hip": 800.0, "knee": 3000.0, "ankle": 600.0, "torso": 400.0,
    "shoulder_flex": 80.0, "shoulder_abd": 80.0, "shoulder_rot": 40.0, "elbow": 60.0,
    "wrist_flex": 5.0, "wrist_dev": 5.0,
}
DAMPING_RATIO = 1.0
#: the abduction spring is centred high, so that it still pushes back hard near the gimbal
#: lock of the flexion-abduction-rotation chain at 90 degrees of abduction
ABD_SPRING_CENTRE_DEG = 60.0
#: capsule radii, m for 1.75 m (scaled by H)
RADII = {"pelvis": 0.09, "torso": 0.11, "thigh": 0.065, "shank": 0.045, "foot": 0.025,
         "upper_arm": 0.045, "forearm": 0.035, "hand": 0.025}
HEEL_RADIUS = 0.025  # m for 1.75 m
TOE_RADIUS = 0.020
#: the right hand's frame H (columns: distal, radial, dorsal) in the world-aligned forearm
#: frame at q = 0: fingers down, thumb forward, palm facing the thigh (+y)
RIGHT_HAND_ROT = np.array([[0.0, 1.0, 0.0],
                           [0.0, 0.0, -1.0],
                           [-1.0, 0.0, 0.0]])


def _diag_inertia(seg_mass, r_sag, r_front, r_long, length):
    """Vertical segment, world-aligned: x antero-posterior (frontal moment), y medio-lateral
    (sagittal), z long."""
    k = lambda r: seg_mass * (r / 100.0 * length) ** 2  # noqa: E731
    return np.diag([k(r_front), k(r_sag), k(r_long)])


def _parallel(mass, d):
    d = np.asarray(d, dtype=float)
    return mass * (float(d @ d) * np.eye(3) - np.outer(d, d))


def _combine(parts):
    """(mass, com, inertia about com) of rigid parts given as (mass, com, inertia about own com)."""
    m = sum(p[0] for p in parts)
    c = sum(p[0] * np.asarray(p[1], dtype=float) for p in parts) / m
    inertia = sum(p[2] + _parallel(p[0], np.asarray(p[1]) - c) for p in parts)
    return m, c, inertia


def trunk_geometry(height: float, mass: float, sex: str) -> dict:
    """Heights (m above the soles) of the trunk landmarks and the pelvis / upper-trunk mass
    properties (pelvis frame at the mid-hip point, upper-trunk frame at the waist)."""
    table = DE_LEVA_TRUNK[sex]
    scale = height / DE_LEVA_STATURE_MM[sex]
    lengths = {k: v[5] * scale for k, v in table.items()}
    hip_z = anthropometry.LENGTH_FRACTION["hip_height"] * height
    waist_z = hip_z + lengths["lower"]
    xiphoid_z = waist_z + lengths["middle"]
    supra_z = xiphoid_z + lengths["upper"]
    head_len = HEAD_LENGTH_MM[sex] * scale
    c7_z = height - head_len
    head = anthropometry.segment("head", height, mass, sex, length=head_len)

    def sub(key):
        pct, com_pct, r_sag, r_tr, r_long, _ = table[key]
        seg_m = mass * pct / 100.0
        return seg_m, com_pct / 100.0, _diag_inertia(seg_m, r_sag, r_tr, r_long, lengths[key])

    m_low, c_low, i_low = sub("lower")
    m_mid, c_mid, i_mid = sub("middle")
    m_up, c_up, i_up = sub("upper")
    pelvis = (m_low, np.array([0.0, 0.0, lengths["lower"] * (1.0 - c_low)]), i_low)
    head_i = np.diag([head.inertia_frontal, head.inertia_sagittal, head.inertia_long])
    parts = [
        (m_mid, np.array([0.0, 0.0, lengths["middle"] * (1.0 - c_mid)]), i_mid),
        (m_up, np.array([0.0, 0.0, lengths["middle"] + lengths["upper"] * (1.0 - c_up)]), i_up),
        (head.mass, np.array([0.0, 0.0, height - head.com - waist_z]), head_i),
    ]
    upper = _combine(parts)
    return {"hip_z": hip_z, "waist_z": waist_z, "xiphoid_z": xiphoid_z, "supra_z": supra_z,
            "c7_z": c7_z, "head_length": head_len, "lengths": lengths, "pelvis": pelvis,
            "upper": upper, "head_mass": head.mass,
            "middle_mass": m_mid, "upper_trunk_mass": m_up}


def build_humanoid(base: str = "fixed", height: float = 1.75, mass: float = 70.0,
                   sex: str = "male", stiffness=None, damping=None,
                   finger_contacts: bool | None = None) -> Model:
    """The 33-DOF humanoid of Gu & Ballard Fig. 4; see the module docstring.

    ``base``: "fixed" (pelvis welded at hip height, 33 DOF) or "planar" (slide x, slide z,
    pelvis pitch in front, 36 DOF). ``stiffness`` / ``damping``: None (defaults), a scalar K / B
    for every spring, or ``{spring name: value}``. ``finger_contacts``: give the five right
    fingertips contact spheres (default: with the fixed base, for grasping; not with the planar
    base, whose ground contact law, stiff enough to carry the body on its heels, makes a
    fingertip of a few grams that hits the floor in a fall blow up at dt = 0.5-1 ms).
    """
    if base not in BASES:
        raise InputError("base", base, f"must be one of {list(BASES)}")
    if finger_contacts is None:
        finger_contacts = base == "fixed"
    anthropometry.segment("thigh", height, mass, sex)  # validates height, mass, sex
    H, s = height, height / 1.75
    load = (mass / 70.0) * (height / 1.75)
    frac = anthropometry.LENGTH_FRACTION
    thigh = anthropometry.segment("thigh", H, mass, sex)
    shank = anthropometry.segment("shank", H, mass, sex)
    foot = anthropometry.segment("foot", H, mass, sex)
    upper_arm = anthropometry.segment("upper_arm", H, mass, sex)
    forearm = anthropometry.segment("forearm", H, mass, sex)
    hand_len = frac["hand"] * H
    hand_seg = anthropometry.segment("hand", H, mass, sex, length=hand_len,
                                     inertia_length=anthropometry.hand_met3_length(hand_len))
    hand = hand_geometry(H, mass, sex)
    trunk = trunk_geometry(H, mass, sex)
    ankle_h = frac["ankle_height"] * H
    hip_z, waist_z = trunk["hip_z"], trunk["waist_z"]
    hip_y = 0.5 * HIP_SEPARATION * H
    shoulder_y = 0.5 * frac["shoulder_width"] * H
    shoulder_z = frac["shoulder_height"] * H
    lim = {k: (v[0] * DEG, v[1] * DEG) for k, v in LIMITS_DEG.items()}

    b = ModelBuilder("humanoid" if base == "fixed" else "humanoid-walk")
    plans: list[SpringPlan] = []

    def body(name, parent, **kw):
        return b.add_body(name, parent, **kw)

    def spring(name, parent, child, joint_pos, axis, limits, p_point, c_point, klass,
               rot=np.eye(3), parent_share=0.5, to_world=np.zeros(3), rest=0.0):
        """Place a spring across child's joint; parent points of a world-parented joint are
        given in the pelvis frame and shifted to the world by ``to_world``."""
        hs = hinge_spring_points(joint_pos, rot, axis, limits, p_point, c_point,
                                 parent_share=parent_share, rest=rest)
        plans.append(SpringPlan(name, parent, hs.point_parent + to_world, child,
                                hs.point_child, child, hs.moment_arm, hs.rest_moment_arm,
                                joint_stiffness=JOINT_STIFFNESS[klass] * load,
                                damping_ratio=DAMPING_RATIO))

    # ---- base and pelvis ---------------------------------------------------------------
    if base == "planar":
        bx = body("base_x", -1, joint_type=PRISMATIC, axis=(1.0, 0.0, 0.0),
                  limits=(-100.0, 100.0))
        bz = body("base_z", bx, joint_type=PRISMATIC, axis=(0.0, 0.0, 1.0),
                  pos=(0.0, 0.0, hip_z), limits=(-hip_z, 1.0))
        m_p, c_p, i_p = trunk["pelvis"]
        pelvis = body("pelvis", bz, axis=(0.0, 1.0, 0.0), limits=(-90 * DEG, 90 * DEG),
                      mass=m_p, com=c_p, inertia=i_p,
                      capsule=((0.0, -hip_y, 0.3 * trunk["lengths"]["lower"]),
                               (0.0, hip_y, 0.3 * trunk["lengths"]["lower"]),
                               RADII["pelvis"] * s))
        pelvis_origin = np.zeros(3)  # pelvis-frame points are pelvis-body points
        base_mass = 0.0
    else:
        pelvis = -1
        pelvis_origin = np.array([0.0, 0.0, hip_z])  # pelvis frame in the world
        base_mass = trunk["pelvis"][0]

    # ---- legs ----------------------------------------------------------------------------
    heel_x = -HEEL_FRACTION * foot.length
    toe_x = (1.0 - HEEL_FRACTION) * foot.length
    r_heel, r_toe = HEEL_RADIUS * s, TOE_RADIUS * s
    feet = {}
    for side, sign in (("r", -1.0), ("l", 1.0)):
        hip_pos = np.array([0.0, sign * hip_y, 0.0])
        th = body(f"{side}_hip", pelvis, axis=(0.0, -1.0, 0.0), pos=hip_pos + pelvis_origin,
                  limits=lim["hip"], mass=thigh.mass, com=(0.0, 0.0, -thigh.com),
                  inertia=np.diag([thigh.inertia_frontal, thigh.inertia_sagittal,
                                   thigh.inertia_long]),
                  capsule=((0.0, 0.0, 0.0), (0.0, 0.0, -thigh.length), RADII["thigh"] * s))
        spring(f"{side}_hip", pelvis, th, hip_pos, (0.0, -1.0, 0.0), lim["hip"],
               hip_pos + [0.0, 0.0, 0.10 * s], (0.0, 0.0, -0.5 * thigh.length), "hip",
               to_world=pelvis_origin)
        sh = body(f"{side}_knee", th, axis=(0.0, 1.0, 0.0), pos=(0.0, 0.0, -thigh.length),
                  limits=lim["knee"], mass=shank.mass, com=(0.0, 0.0, -shank.com),
                  inertia=np.diag([shank.inertia_frontal, shank.inertia_sagittal,
                                   shank.inertia_long]),
                  capsule=((0.0, 0.0, 0.0), (0.0, 0.0, -shank.length), RADII["shank"] * s))
        spring(f"{side}_knee", th, sh, (0.0, 0.0, -thigh.length), (0.0, 1.0, 0.0),
               lim["knee"], (0.0, 0.0, -0.5 * thigh.length),
               (0.0, 0.0, 0.5 * EXTENSOR_LEVER * thigh.length), "knee", parent_share=0.0)
        ft = body(f"{side}_ankle", sh, axis=(0.0, -1.0, 0.0), pos=(0.0, 0.0, -shank.length),
                  limits=lim["ankle"], mass=foot.mass,
                  com=(heel_x + foot.com, 0.0, -0.5 * ankle_h),
                  inertia=np.diag([foot.inertia_long, foot.inertia_sagittal,
                                   foot.inertia_frontal]),
                  capsule=((heel_x + RADII["foot"] * s, 0.0, -ankle_h + RADII["foot"] * s),
                           (toe_x - RADII["foot"] * s, 0.0, -ankle_h + RADII["foot"] * s),
                           RADII["foot"] * s))
        spring(f"{side}_ankle", sh, ft, (0.0, 0.0, -shank.length), (0.0, -1.0, 0.0),
               lim["ankle"], (0.0, 0.0, -0.5 * shank.length),
               (0.5 * (heel_x + toe_x), 0.0, -0.5 * ankle_h), "ankle")
        b.add_contact_sphere(f"{side}_heel", ft, (heel_x + r_heel, 0.0, -ankle_h + r_heel),
                             r_heel)
        b.add_contact_sphere(f"{side}_toe", ft, (toe_x - r_toe, 0.0, -ankle_h + r_toe), r_toe)
        feet[side] = [f"{side}_heel", f"{side}_toe"]

    # ---- torso ---------------------------------------------------------------------------
    low = trunk["lengths"]["lower"]
    waist = np.array([0.0, 0.0, low])
    m_t, c_t, i_t = trunk["upper"]
    torso = body("torso", pelvis, axis=(0.0, 1.0, 0.0), pos=waist + pelvis_origin,
                 limits=lim["torso"], mass=m_t, com=c_t, inertia=i_t,
                 capsule=((0.0, 0.0, 0.0), (0.0, 0.0, trunk["c7_z"] - waist_z),
                          RADII["torso"] * s))
    spring("torso", pelvis, torso, waist, (0.0, 1.0, 0.0), lim["torso"],
           (0.0, 0.0, 0.4 * low), (0.0, 0.0, 0.5 * (trunk["supra_z"] - waist_z)), "torso",
           to_world=pelvis_origin)

    # ---- arms ----------------------------------------------------------------------------
    tips = {}
    for side, sign in (("r", -1.0), ("l", 1.0)):
        sh_pos = np.array([0.0, sign * shoulder_y, shoulder_z - waist_z])
        ax_abd = (sign, 0.0, 0.0)
        ax_rot = (0.0, 0.0, -sign)
        ax_wflex = (-sign, 0.0, 0.0)
        fl = body(f"{side}_shoulder_flex", torso, axis=(0.0, -1.0, 0.0), pos=sh_pos,
                  limits=lim["shoulder_flex"])
        spring(f"{side}_shoulder_flex", torso, fl, sh_pos, (0.0, -1.0, 0.0),
               lim["shoulder_flex"], sh_pos + [0.0, 0.0, -0.15 * s], (0.0, 0.0, -0.10 * s),
               "shoulder_flex")
        ab = body(f"{side}_shoulder_abd", fl, axis=ax_abd, limits=lim["shoulder_abd"])
        spring(f"{side}_shoulder_abd", fl, ab, np.zeros(3), ax_abd, lim["shoulder_abd"],
               (0.0, 0.0, -0.06 * s), (0.0, 0.0, -0.12 * s), "shoulder_abd",
               rest=ABD_SPRING_CENTRE_DEG * DEG)
        ua = body(f"{side}_shoulder_rot", ab, axis=ax_rot, limits=lim["shoulder_rot"],
                  mass=upper_arm.mass, com=(0.0, 0.0, -upper_arm.com),
                  inertia=np.diag([upper_arm.inertia_frontal, upper_arm.inertia_sagittal,
                                   upper_arm.inertia_long]),
                  capsule=((0.0, 0.0, 0.0), (0.0, 0.0, -upper_arm.length),
                           RADII["upper_arm"] * s))
        spring(f"{side}_shoulder_rot", ab, ua, np.zeros(3), ax_rot, lim["shoulder_rot"],
               (0.05 * s, 0.0, 0.0), (0.05 * s, 0.0, -0.5 * upper_arm.length), "shoulder_rot")
        fa = body(f"{side}_elbow", ua, axis=(0.0, -1.0, 0.0),
                  pos=(0.0, 0.0, -upper_arm.length), limits=lim["elbow"], mass=forearm.mass,
                  com=(0.0, 0.0, -forearm.com),
                  inertia=np.diag([forearm.inertia_frontal, forearm.inertia_sagittal,
                                   forearm.inertia_long]),
                  capsule=((0.0, 0.0, 0.0), (0.0, 0.0, -forearm.length),
                           RADII["forearm"] * s))
        spring(f"{side}_elbow", ua, fa, (0.0, 0.0, -upper_arm.length), (0.0, -1.0, 0.0),
               lim["elbow"], (0.0, 0.0, -0.5 * upper_arm.length),
               (0.0, 0.0, 0.5 * EXTENSOR_LEVER * upper_arm.length), "elbow", parent_share=0.0)
        wf = body(f"{side}_wrist_flex", fa, axis=ax_wflex, pos=(0.0, 0.0, -forearm.length),
                  limits=lim["wrist_flex"])
        spring(f"{side}_wrist_flex", fa, wf, (0.0, 0.0, -forearm.length), ax_wflex,
               lim["wrist_flex"], (0.0, 0.0, -0.5 * forearm.length), (0.0, 0.0, -0.04 * s),
               "wrist_flex", parent_share=0.1)
        if side == "r":  # the palm; the fingers hang from it
            R = RIGHT_HAND_ROT
            hd = body("r_wrist_dev", wf, axis=(0.0, -1.0, 0.0), limits=lim["wrist_dev"],
                      mass=hand.palm_mass, com=R @ hand.palm_com,
                      inertia=R @ hand.palm_inertia @ R.T,
                      capsule=(R @ hand.palm_capsule[0], R @ hand.palm_capsule[1],
                               hand.palm_capsule[2]))
        else:  # de Leva's whole hand as one rigid segment (flexion axis x: sagittal moment)
            hd = body("l_wrist_dev", wf, axis=(0.0, -1.0, 0.0), limits=lim["wrist_dev"],
                      mass=hand_seg.mass, com=(0.0, 0.0, -hand_seg.com),
                      inertia=np.diag([hand_seg.inertia_sagittal, hand_seg.inertia_frontal,
                                       hand_seg.inertia_long]),
                      capsule=((0.0, 0.0, 0.0), (0.0, 0.0, -hand_seg.length),
                               RADII["hand"] * s))
        spring(f"{side}_wrist_dev", wf, hd, np.zeros(3), (0.0, -1.0, 0.0), lim["wrist_dev"],
               (0.0, 0.0, 0.04 * s), (0.0, 0.0, -0.05 * s), "wrist_dev", parent_share=1.0)
        if side == "r":
            finger_plans, tips = add_fingers(b, hd, hand, palm_rot=RIGHT_HAND_ROT,
                                             prefix="r_", contacts=finger_contacts)
            plans += finger_plans

    ee_body, ee_point = tips["index"]
    rest_k = add_planned_springs(b, plans, end_effector=(ee_body, ee_point),
                                 stiffness=stiffness, damping=damping)
    order = [p.name for p in plans]
    segments = {
        "thigh": thigh.length, "shank": shank.length, "foot": foot.length,
        "ankle_height": ankle_h, "upper_arm": upper_arm.length, "forearm": forearm.length,
        "hand": hand_len, "lower_trunk": trunk["lengths"]["lower"],
        "middle_trunk": trunk["lengths"]["middle"], "upper_trunk": trunk["lengths"]["upper"],
        "head": trunk["head_length"],
    }
    return b.build(
        end_effector=(ee_body, ee_point),
        description=("33-DOF humanoid of Gu & Ballard Fig. 4 "
                     + ("(pelvis welded at hip height, legs hanging to the ground)"
                        if base == "fixed" else
                        "on a planar floating base (slide x, slide z, pelvis pitch)")),
        meta={"height_m": height, "mass_kg": mass, "sex": sex, "base": base, "ground_z": 0.0,
              # joints the reach planner holds (plan.py): the right hand's fingers, and the
              # torso (Eq. 3 on an upright trunk, an inverted pendulum, bows it to a limit)
              "hand_dofs": [p.name for p in finger_plans] + ["torso"],
              "base_mass_kg": base_mass, "leg_length_m": hip_z,
              "hip_height_m": hip_z, "waist_height_m": waist_z,
              "shoulder_height_m": shoulder_z,
              "segment_lengths_m": segments,
              "mass_split": {"pelvis_lower_trunk_kg": trunk["pelvis"][0],
                             "torso_middle_upper_trunk_head_kg": trunk["upper"][0],
                             "head_kg": trunk["head_mass"]},
              "joint_limits_deg": dict(LIMITS_DEG),
              "narrowed_from_deg": dict(HUMAN_RANGE_DEG),
              "feet": feet,
              "pelvis_body": "pelvis" if base == "planar" else None,
              # grasping (warp_ep.grasp_humanoid): the right hand's finger springs, the
              # bodies that touch a grasped object, the digit bodies' name prefix
              "finger_springs": [p.name for p in finger_plans],
              "grasp_bodies": ["r_elbow", "r_wrist_dev"] + [p.name for p in finger_plans],
              "finger_prefix": "r_",
              "palm_centre": {"body": "r_wrist_dev",
                              "point": (RIGHT_HAND_ROT @ hand.palm_centre).tolist()},
              "fingertips": {k: {"body": v[0], "point": list(v[1])} for k, v in tips.items()},
              "end_effector": "right index fingertip",
              "joint_stiffness_at_rest": rest_k["at_rest"],
              "joint_stiffness_peak": rest_k["peak"],
              "spring_order": order})


def sagittal_leg_angles(model: Model, q, side: str = "r") -> np.ndarray:
    """Anatomical sagittal (hip, knee, ankle) angles in degrees, shape ``q.shape[:-1] + (3,)``.

    Flexion / dorsiflexion positive, 0 at upright standing, as the normative gait curves of
    :mod:`warp_ep.scores.gait`: hip = thigh relative to the pelvis, knee = shank relative to the
    thigh, ankle = foot relative to the shank. With this model's sign conventions these are the
    joint coordinates themselves (converted to degrees).
    """
    if side not in ("r", "l"):
        raise InputError("side", side, "must be 'r' or 'l'")
    q = np.asarray(q, dtype=float)
    idx = [model.dof_index(f"{side}_{j}") for j in ("hip", "knee", "ankle")]
    return np.degrees(q[..., idx])
