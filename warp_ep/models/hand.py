"""The paper's 14-DOF hand (Gu & Ballard §III-C, Fig. 4): thumb 2 DOF, four fingers 3 DOF each.

This module holds the hand that both models share: :func:`hand_geometry` computes the palm and
phalanges for a body of given height and mass, :func:`add_fingers` adds the fingers (bodies,
springs, fingertip contact spheres) to any :class:`ModelBuilder` under a given parent body (the
humanoid's right palm, or the palm of :func:`build_hand`), and :func:`build_hand` is the hand on
its own. :func:`hinge_spring_points` places a spring across any hinge so that its length is
strictly monotone over the joint's range; the humanoid uses it for every joint.

Hand frame ``H`` (a right hand): origin at the wrist joint centre, ``x`` distal (wrist to the
fingertips), ``y`` radial (towards the thumb), ``z`` dorsal (out of the back of the hand), so
the palm faces ``-z``. Every finger flexion axis is ``+y``: a positive angle turns the finger
from ``+x`` towards ``-z``, into the palm (flexion positive).

Geometry and mass (sources in ``REFERENCES.md``):

* Hand length ``L`` (wrist to the tip of the middle finger) = 0.108 H (Drillis & Contini).
* Metacarpal and phalanx lengths: Buchholz et al. (1992) fractions of ``L``
  (:data:`~warp_ep.models.anthropometry.PHALANX_FRACTION`). The metacarpals start at a carpal
  row ``L (1 - 0.277 - 0.170 - 0.108) - 0.373 L = 0.072 L`` distal of the wrist (de Leva's
  wrist-to-MET3 landmark length minus the third metacarpal), so the middle fingertip lies
  exactly ``L`` from the wrist. Metacarpals are parallel to ``x``; the four MCP joints sit at
  ``y = (+0.021, 0, -0.019, -0.037) m x L / 0.189 m`` (index .. little; approx., a finger's
  breadth apart, the middle finger on the wrist-MET3 line).
* The thumb's metacarpal is rigid (part of the palm) and posed half opposed: from its CMC joint
  at ``(0.10, 0.13, -0.05) L`` it points along ``(1, 0.45, -0.45)`` (distal, radial, palmar);
  its two DOF are the MCP and IP flexion hinges, about an axis chosen so that flexion sweeps the
  thumb tip across the palm towards the little finger (the thumb nail faces radially-dorsally).
  This is a modelling choice: the paper gives the thumb 2 DOF without saying which.
* Phalanges are solid cylinders of density 1.1 g/cm^3
  (:data:`~warp_ep.models.anthropometry.FINGER_DENSITY`) with radii 10 / 9 / 8 mm (proximal /
  middle / distal; little finger x 0.85, thumb 11 / 10 mm), scaled by ``L / 0.189 m``.
* Palm: de Leva's hand segment (0.61 % of body mass [0.56 % female], wrist-MET3 landmark)
  *minus* the phalanges, so the hand's mass is de Leva's. The palm's centre of mass is placed so
  that the composite hand at q = 0 (fingers straight) has de Leva's centre of mass (79.0 %
  [74.74 %] of the wrist-MET3 length along the MET3 line); its inertia is that of a uniform
  plate 0.40 L x 0.45 L x 0.16 L. (Matching de Leva's hand inertia as well is impossible: what
  is left after subtracting straight, spread phalanges violates the triangle inequality of
  principal moments.) See :func:`hand_geometry`.

Springs: one per DOF, like an extensor tendon on the back of the finger: from the middle of the
proximal segment (the metacarpal, inside the palm, for the MCP joints) to a lever on the distal
segment that points back along the proximal one, half as far from the joint, turned about the
joint axis by :func:`hinge_spring_points` so that the length is strictly monotone over the
limits with the most slack (the dead pose furthest away) on the side of the straight rest
posture. (A spring between the two midpoints -- the paper's placement -- is nearly dead at
the straight rest posture, and flips when the arm's swing flicks the finger past it.) Joint
limits (AAOS ranges of motion, approx.): MCP 0..90, PIP 0..110, DIP 0..90, thumb MCP 0..60,
thumb IP -15..80 degrees.

Default spring constants: each finger joint's rotational stiffness ``k = K (dl/dq)^2`` peaks,
over its limits, at ``I (2 pi 35 Hz)^2`` with ``I`` the joint's effective inertia at q = 0
(``1 / (M^-1)_jj``, the other joints free: smaller than ``M_jj``, which is what sets the fastest
modes of a chain of light phalanges), damped at 0.7 of critical (``b = 2 * 0.7 sqrt(k I)``),
converted to K and B through the spring's largest moment arm (``K = k / r^2``, ``B = b / r^2``).
The fastest mode of the default springs is then about 600 1/s, inside the stability region of
both integrators at dt = 1 ms (RK4 to 2.8 / dt, semi-implicit Euler to 2 / dt); pass
``stiffness`` / ``damping`` to change them.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import ModelError
from . import anthropometry, kinematics
from .builder import ModelBuilder
from .model import Model

DEG = np.pi / 180.0
REF_HAND_LENGTH = 0.108 * 1.75  # m, hand length of the 1.75 m reference body
FINGERS = ("index", "middle", "ring", "little")
FINGER_JOINTS = ("mcp", "pip", "dip")
THUMB_JOINTS = ("mcp", "ip")
#: joint limits in degrees (AAOS normal ranges of motion, approx.)
FINGER_LIMITS_DEG = {"mcp": (0.0, 90.0), "pip": (0.0, 110.0), "dip": (0.0, 90.0)}
THUMB_LIMITS_DEG = {"mcp": (0.0, 60.0), "ip": (-15.0, 80.0)}
WRIST_FLEX_LIMITS_DEG = (-70.0, 80.0)  # extension 70, flexion 80 (AAOS)
#: MCP joint positions across the palm, m for the reference hand (index .. little)
MCP_Y = {"index": 0.021, "middle": 0.0, "ring": -0.019, "little": -0.037}
#: phalanx radii (proximal, middle, distal), m for the reference hand
FINGER_RADII = {"index": (0.010, 0.009, 0.008), "middle": (0.010, 0.009, 0.008),
                "ring": (0.010, 0.009, 0.008), "little": (0.0085, 0.00765, 0.0068)}
THUMB_RADII = (0.011, 0.010)
THUMB_CMC = (0.10, 0.13, -0.05)  # fractions of the hand length, hand frame
THUMB_DIRECTION = (1.0, 0.45, -0.45)  # hand frame, normalised
FLEXION_AXIS = (0.0, 1.0, 0.0)  # every finger joint, in its own (hand-aligned) frame
FINGER_FREQUENCY_HZ = 35.0  # default natural frequency of each finger joint (see docstring)
FINGER_DAMPING_RATIO = 0.7
WRIST_STIFFNESS = 5.0  # N m/rad, build_hand's wrist (70 kg, 1.75 m; scaled by m g H)
EXTENSOR_LEVER = 0.5  # child lever / parent attachment distance, joints resting at a limit
SPRING_MARGIN_DEG = 5.0  # least angle kept between a spring's ends and a dead (aligned) pose


# ---- springs across a hinge ---------------------------------------------------------------
def _rotate(axis: np.ndarray, angle: float, v: np.ndarray) -> np.ndarray:
    return kinematics.axis_angle_matrix(axis, angle) @ v


def _wrap(a: float) -> float:
    return float((a + np.pi) % (2.0 * np.pi) - np.pi)


@dataclass(frozen=True)
class HingeSpring:
    """Where :func:`hinge_spring_points` put a spring: ``point_parent`` in the parent frame,
    ``point_child`` in the child frame, ``centre`` (rad) the joint angle where the two points
    are 90 degrees apart seen along the axis (midway between the dead poses), ``moment_arm``
    the largest |dl/dq| (m) over the limits, ``rest_moment_arm`` |dl/dq| at the rest posture,
    the signed angle ``psi0`` (rad, about the joint axis, from the parent point to the child
    point) at q = 0, and ``rotation`` (rad) by which the nominal points were turned."""

    point_parent: np.ndarray
    point_child: np.ndarray
    centre: float
    moment_arm: float
    rest_moment_arm: float
    psi0: float
    rotation: float


def spring_centre(limits, rest: float = 0.0, margin_deg: float = SPRING_MARGIN_DEG) -> float:
    """The joint angle at which a spring's two points are 90 degrees apart about the axis, i.e.
    the middle of its 180-degree monotone window: halfway between the mid-range and the angle
    nearest ``rest`` that the window allows (``rest`` clipped to
    ``[hi - (90 - margin), lo + (90 - margin)]``, so that the window covers the limits with
    ``margin`` to spare at both ends). Centring on the mid-range gives both ends of the range
    the same slack before a dead pose; moving towards the rest posture gives more slack on
    that side and more stiffness there. Halfway flipped the fewest joints in a test of 80
    random whole-body EPs and reaches (3 s each, default K and B)."""
    lo, hi = float(limits[0]), float(limits[1])
    half = 0.5 * np.pi - margin_deg * DEG
    if hi - lo > 2.0 * half + 1e-12:
        raise ModelError(f"joint range [{lo / DEG:.1f}, {hi / DEG:.1f}] deg is wider than "
                         f"{180 - 2 * margin_deg:.0f} deg: no single spring can be monotone over "
                         "it; narrow the limits")
    near_rest = float(np.clip(rest, hi - half, lo + half))
    return 0.5 * (near_rest + 0.5 * (lo + hi))


def hinge_spring_points(joint_pos, joint_rot, axis, limits, parent_point, child_point, *,
                        parent_share: float = 0.5, rest: float = 0.0,
                        margin_deg: float = SPRING_MARGIN_DEG) -> HingeSpring:
    """Spring attachment points across one hinge whose length is strictly monotone over limits.

    ``joint_pos``/``joint_rot``/``axis`` are the child body's joint (as in
    :meth:`ModelBuilder.add_body`); ``parent_point`` (parent frame) and ``child_point`` (child
    frame) are the nominal attachments, e.g. the two segment midpoints. Seen along the axis, the
    spring length is ``l^2 = h^2 + a^2 + b^2 - 2 a b cos(psi)`` with ``a``, ``b`` the distances
    of the points from the axis, ``h`` their axial separation and ``psi = psi0 + q`` the angle
    between them; it is strictly monotone exactly while ``psi`` stays inside one half-turn
    ``(0, pi)`` or ``(-pi, 0)``, and its moment arm ``a b sin(psi) / l`` vanishes at the ends
    (the dead poses), where the spring can no longer hold the joint: pushed past one, it pushes
    the joint on, away from its EP. The points are therefore turned about the axis (the parent
    point by ``-parent_share * rotation``, the child point by the rest) so that ``psi`` is
    +-90 degrees at :func:`spring_centre` (as near ``rest`` as the limits allow), choosing the
    half-turn that needs the smaller rotation; the dead poses then lie at least ``margin_deg``
    outside the limits, and as far as possible beyond the limit next to the rest posture. Two
    midpoints of a straight limb (psi = 180) thus move off the bone axis to the side that
    flexion closes, like a flexor's insertion.
    """
    centre = spring_centre(limits, rest, margin_deg)
    o = np.asarray(joint_pos, dtype=float)
    R = np.asarray(joint_rot, dtype=float)
    n_c = np.asarray(axis, dtype=float) / np.linalg.norm(axis)
    n = R @ n_c  # axis in the parent frame
    a_vec = np.asarray(parent_point, dtype=float) - o
    b_vec = R @ np.asarray(child_point, dtype=float)  # child point at q = 0, relative to o
    a_perp = a_vec - (a_vec @ n) * n
    b_perp = b_vec - (b_vec @ n) * n
    ra, rb = np.linalg.norm(a_perp), np.linalg.norm(b_perp)
    if ra < 1e-6 or rb < 1e-6:
        raise ModelError("a spring attachment lies on the joint axis; give it an offset")
    psi_nat = float(np.arctan2(n @ np.cross(a_perp, b_perp), a_perp @ b_perp))
    options = [_wrap(t - psi_nat) for t in (0.5 * np.pi - centre, -0.5 * np.pi - centre)]
    rotation = min(options, key=abs)
    a_new = o + _rotate(n, -parent_share * rotation, a_vec)
    b_new = R.T @ _rotate(n, (1.0 - parent_share) * rotation, b_vec)
    psi0 = psi_nat + rotation
    h = (b_vec - a_vec) @ n

    def arm(q):
        psi = psi0 + np.asarray(q, dtype=float)
        return np.abs(ra * rb * np.sin(psi)
                      / np.sqrt(h * h + ra * ra + rb * rb - 2.0 * ra * rb * np.cos(psi)))

    peak = float(arm(np.linspace(float(limits[0]), float(limits[1]), 181)).max())
    return HingeSpring(a_new, b_new, centre, peak, float(arm(rest)), float(psi0),
                       float(rotation))


def joint_space_inertia(model: Model, q=None) -> np.ndarray:
    """The joint-space mass matrix M(q) (n x n) from host kinematics: sum over bodies of
    ``m Jv^T Jv + Jw^T I Jw`` with each body's centre-of-mass Jacobian."""
    q = model.q_initial if q is None else np.asarray(q, dtype=float)
    rot, pos = kinematics.body_transforms(model, q)
    n = model.n_dof
    com = pos + np.einsum("nij,nj->ni", rot, model.body_com)
    inertia_w = np.einsum("nij,njk,nlk->nil", rot, model.body_inertia, rot)
    axes = np.einsum("nij,nj->ni", rot, model.joint_axis)
    M = np.zeros((n, n))
    for b in range(n):
        if model.body_mass[b] <= 0.0:
            continue
        jv, jw = np.zeros((3, n)), np.zeros((3, n))
        j = b
        while j >= 0:
            if model.joint_type[j] == 1:  # prismatic
                jv[:, j] = axes[j]
            else:
                jw[:, j] = axes[j]
                jv[:, j] = np.cross(axes[j], com[b] - pos[j])
            j = int(model.parent[j])
        M += model.body_mass[b] * jv.T @ jv + jw.T @ inertia_w[b] @ jw
    return M


def effective_joint_inertia(model: Model, dofs, q=None) -> np.ndarray:
    """Each joint's inertia as its spring sees it with the other joints of ``dofs`` free and
    every other joint (a floating base) locked: ``1 / (M_dd^-1)_jj`` over the sub-matrix of
    ``dofs``. Smaller than the diagonal ``M_jj`` (the locked view); for a chain of light
    phalanges much smaller, which is what sets the fastest modes."""
    dofs = np.asarray(sorted(set(int(d) for d in dofs)))
    M = joint_space_inertia(model, q)[np.ix_(dofs, dofs)]
    eff = 1.0 / np.diag(np.linalg.inv(M))
    out = np.full(model.n_dof, np.nan)
    out[dofs] = eff
    return out


def resolve_spring_constants(names, default_k, default_b, stiffness, damping):
    """Per-spring (K, B): defaults, overridden by a scalar (every spring) or a mapping
    ``{spring name: value}`` (those springs) in ``stiffness`` / ``damping``."""
    K = np.array([default_k[s] for s in names], dtype=float)
    B = np.array([default_b[s] for s in names], dtype=float)
    for arr, value, what in ((K, stiffness, "stiffness"), (B, damping, "damping")):
        if value is None:
            continue
        if isinstance(value, dict):
            unknown = set(value) - set(names)
            if unknown:
                raise ModelError(f"{what}: unknown spring names {sorted(unknown)}; springs are "
                                 f"{list(names)}")
            for k, v in value.items():
                arr[list(names).index(k)] = float(v)
        else:
            arr[:] = float(value)
        if not np.all(np.isfinite(arr)) or np.any(arr < 0):
            raise ModelError(f"{what} must be finite and >= 0, got {value!r}")
    return K, B


@dataclass
class SpringPlan:
    """A spring waiting for its constants: placed geometry plus the joint's target stiffness
    (N m/rad, or None: from ``frequency_hz``) and damping ratio."""

    name: str
    body_a: int
    point_a: np.ndarray
    body_b: int
    point_b: np.ndarray
    dof: int
    moment_arm: float  # the largest |dl/dq| over the joint's limits, m
    rest_moment_arm: float  # |dl/dq| at the rest posture q = 0, m
    joint_stiffness: float | None = None
    frequency_hz: float | None = None
    damping_ratio: float = 1.0


def add_planned_springs(builder: ModelBuilder, plans: list[SpringPlan], *, end_effector,
                        stiffness=None, damping=None) -> dict:
    """Turn joint targets into spring K, B and add the springs; returns ``{"at_rest": {spring
    name: K (dl/dq)^2 at q = 0}, "peak": {spring name: its largest value over the limits}}``
    (the joint stiffness each spring gives, N m/rad).

    A joint's rotational stiffness ``K (dl/dq)^2`` varies with q through the moment arm; the
    target is its largest value over the limits (so ``K = k / moment_arm^2`` with the largest
    moment arm), which bounds the fastest mode. Damping: ``B = 2 zeta sqrt(k I) / moment_arm^2``
    with ``I`` the joint's effective inertia at q = 0 (:func:`effective_joint_inertia`). Needs
    the joint inertias, so it builds the (spring-less) model once first."""
    probe = builder.build(end_effector=end_effector, check_springs=False)
    m_jj = effective_joint_inertia(probe, [p.dof for p in plans])
    default_k, default_b = {}, {}
    for p in plans:
        inertia = m_jj[p.dof]
        k_rot = p.joint_stiffness if p.joint_stiffness is not None \
            else inertia * (2.0 * np.pi * p.frequency_hz) ** 2
        b_rot = 2.0 * p.damping_ratio * np.sqrt(k_rot * inertia)
        default_k[p.name] = k_rot / p.moment_arm ** 2
        default_b[p.name] = b_rot / p.moment_arm ** 2
    names = [p.name for p in plans]
    K, B = resolve_spring_constants(names, default_k, default_b, stiffness, damping)
    rest, peak = {}, {}
    for p, k, b in zip(plans, K, B):
        builder.add_spring(p.name, p.body_a, p.point_a, p.body_b, p.point_b, k, b)
        rest[p.name] = float(k * p.rest_moment_arm ** 2)
        peak[p.name] = float(k * p.moment_arm ** 2)
    return {"at_rest": rest, "peak": peak}


# ---- geometry -----------------------------------------------------------------------------
@dataclass(frozen=True)
class Digit:
    """One finger or the thumb in the hand frame: ``base`` = its first joint (MCP), ``rot`` =
    its frame (columns: distal, flexion axis, dorsal) in the hand frame, ``metacarpal_mid`` =
    the middle of its metacarpal (a palm point), and per phalanx length, radius, mass."""

    name: str
    joints: tuple[str, ...]
    base: np.ndarray
    rot: np.ndarray
    metacarpal_mid: np.ndarray
    lengths: tuple[float, ...]
    radii: tuple[float, ...]
    masses: tuple[float, ...]
    limits_deg: tuple[tuple[float, float], ...]


@dataclass(frozen=True)
class HandGeometry:
    """Everything about the hand in the hand frame ``H`` (see the module docstring)."""

    length: float  # wrist to middle fingertip, m
    met3_length: float  # de Leva's wrist-to-MET3 landmark length, m
    mass: float  # de Leva hand mass (palm + phalanges), kg
    com: np.ndarray  # de Leva hand centre of mass (the composite at q = 0), H frame
    inertia: np.ndarray  # de Leva hand inertia about com, H frame
    digits: tuple[Digit, ...]
    palm_mass: float
    palm_com: np.ndarray
    palm_inertia: np.ndarray
    palm_capsule: tuple[np.ndarray, np.ndarray, float]
    palm_centre: np.ndarray  # middle of the palm (between the MCP row and the wrist), H frame
    scale: float  # L / reference hand length

    @property
    def phalanx_mass(self) -> float:
        return float(sum(sum(d.masses) for d in self.digits))


def _cylinder(mass: float, radius: float, length: float) -> np.ndarray:
    """Solid cylinder along x about its centre."""
    return np.diag([0.5 * mass * radius ** 2,
                    mass * (3 * radius ** 2 + length ** 2) / 12.0,
                    mass * (3 * radius ** 2 + length ** 2) / 12.0])


def _shift(d: np.ndarray) -> np.ndarray:
    """Parallel-axis matrix |d|^2 I - d d^T."""
    return float(d @ d) * np.eye(3) - np.outer(d, d)


def thumb_frame() -> np.ndarray:
    """Thumb frame in the hand frame: x along the thumb, z its nail side (radial-dorsal)."""
    x = np.asarray(THUMB_DIRECTION, dtype=float)
    x /= np.linalg.norm(x)
    z = np.array([0.0, 1.0, 0.3])
    z -= (z @ x) * x
    z /= np.linalg.norm(z)
    y = np.cross(z, x)
    return np.column_stack([x, y, z])


def hand_geometry(height: float = 1.75, mass: float = 70.0, sex: str = "male",
                  hand_length: float | None = None) -> HandGeometry:
    """The hand of a body of ``height`` m and ``mass`` kg (see the module docstring)."""
    L = anthropometry.LENGTH_FRACTION["hand"] * height if hand_length is None else hand_length
    met3 = anthropometry.hand_met3_length(L)
    seg = anthropometry.segment("hand", height, mass, sex, length=L, inertia_length=met3)
    s = L / REF_HAND_LENGTH
    rho = anthropometry.FINGER_DENSITY
    carpal = met3 - anthropometry.PHALANX_FRACTION["middle"][0] * L
    digits = []
    for name in FINGERS:
        mc, *phal = anthropometry.PHALANX_FRACTION[name]
        lengths = tuple(f * L for f in phal)
        radii = tuple(r * s for r in FINGER_RADII[name])
        masses = tuple(rho * np.pi * r * r * ln for r, ln in zip(radii, lengths))
        base = np.array([carpal + mc * L, MCP_Y[name] * s, 0.0])
        digits.append(Digit(name, FINGER_JOINTS, base, np.eye(3),
                            base - np.array([0.5 * mc * L, 0.0, 0.0]), lengths, radii, masses,
                            tuple(FINGER_LIMITS_DEG[j] for j in FINGER_JOINTS)))
    mc, prox, _, dist = anthropometry.PHALANX_FRACTION["thumb"]
    rot_t = thumb_frame()
    cmc = np.asarray(THUMB_CMC) * L
    base = cmc + mc * L * rot_t[:, 0]
    lengths = (prox * L, dist * L)
    radii = tuple(r * s for r in THUMB_RADII)
    masses = tuple(rho * np.pi * r * r * ln for r, ln in zip(radii, lengths))
    digits.insert(0, Digit("thumb", THUMB_JOINTS, base, rot_t, 0.5 * (cmc + base), lengths,
                           radii, masses, tuple(THUMB_LIMITS_DEG[j] for j in THUMB_JOINTS)))

    # de Leva's hand (about its own axes: long = x, sagittal = flexion axis y, frontal = z)
    com = np.array([seg.com, 0.0, 0.0])
    inertia = np.diag([seg.inertia_long, seg.inertia_sagittal, seg.inertia_frontal])
    # the phalanges at q = 0 (fingers straight), hand frame
    parts = []
    for d in digits:
        start = d.base.copy()
        for ln, r, m in zip(d.lengths, d.radii, d.masses):
            c = start + d.rot[:, 0] * (0.5 * ln)
            parts.append((m, c, d.rot @ _cylinder(m, r, ln) @ d.rot.T))
            start = start + d.rot[:, 0] * ln
    m_f = sum(p[0] for p in parts)
    palm_mass = seg.mass - m_f
    if palm_mass <= 0.2 * seg.mass:
        raise ModelError(f"the phalanges ({m_f:.3f} kg) leave too little of de Leva's hand mass "
                         f"({seg.mass:.3f} kg) for the palm")
    palm_com = (seg.mass * com - sum(p[0] * p[1] for p in parts)) / palm_mass
    # A uniform plate of the palm (0.40 L long, 0.45 L broad, 0.16 L thick) about its centre
    # of mass. (Subtracting the phalanges from de Leva's hand inertia instead leaves a tensor
    # that violates the triangle inequality of principal moments: de Leva's hand was not
    # measured with straight, spread fingers.)
    box = np.array([0.40 * L, 0.45 * L, 0.16 * L])
    palm_inertia = palm_mass / 12.0 * np.diag([box[1] ** 2 + box[2] ** 2,
                                               box[0] ** 2 + box[2] ** 2,
                                               box[0] ** 2 + box[1] ** 2])
    r_palm = 0.13 * L
    y_mid = 0.5 * (MCP_Y["index"] + MCP_Y["little"]) * s
    palm_capsule = (np.array([0.20 * L, y_mid, 0.0]), np.array([0.36 * L, y_mid, 0.0]), r_palm)
    palm_centre = np.array([0.5 * (carpal + digits[2].base[0]), y_mid, -0.5 * 0.16 * L])
    return HandGeometry(L, met3, seg.mass, com, inertia, tuple(digits), palm_mass, palm_com,
                        palm_inertia, palm_capsule, palm_centre, s)


# ---- fingers on a builder -----------------------------------------------------------------
def add_fingers(builder: ModelBuilder, parent: int, geom: HandGeometry, *,
                palm_rot=None, palm_origin=(0.0, 0.0, 0.0), prefix: str = "",
                frequency_hz: float = FINGER_FREQUENCY_HZ,
                damping_ratio: float = FINGER_DAMPING_RATIO,
                contacts: bool = True) -> tuple[list[SpringPlan], dict]:
    """Add the thumb and four fingers under ``parent`` (the palm body, or -1: the palm is
    welded to the world). ``palm_rot``/``palm_origin`` place the hand frame H in the parent's
    frame (in the world for parent -1). Adds bodies and (``contacts``) fingertip contact
    spheres (``<prefix><digit>_tip``, centre one radius short of the tip); returns the springs
    as :class:`SpringPlan` (added later by :func:`add_planned_springs`, which needs the
    finished tree) and ``{digit: (tip body name, tip point)}``."""
    P = np.eye(3) if palm_rot is None else np.asarray(palm_rot, dtype=float)
    O = np.asarray(palm_origin, dtype=float)
    plans, tips = [], {}
    for d in geom.digits:
        rot = P @ d.rot  # digit frame in the parent frame
        pos = O + P @ d.base
        par = parent
        prev_point = O + P @ d.metacarpal_mid  # nominal spring end on the palm
        for k, (joint, ln, r, m, lim) in enumerate(zip(d.joints, d.lengths, d.radii, d.masses,
                                                       d.limits_deg)):
            name = f"{prefix}{d.name}_{joint}"
            last = k == len(d.joints) - 1
            limits = (lim[0] * DEG, lim[1] * DEG)
            cap_end = ln - r if last else ln
            idx = builder.add_body(
                name, par, axis=FLEXION_AXIS, pos=pos, rot=rot if k == 0 else np.eye(3),
                limits=limits, mass=m, com=(0.5 * ln, 0.0, 0.0), inertia=_cylinder(m, r, ln),
                capsule=((0.0, 0.0, 0.0), (cap_end, 0.0, 0.0), r))
            # extensor-side lever on the child, pointing back along the parent segment
            lever = EXTENSOR_LEVER * np.linalg.norm(
                (rot.T if k == 0 else np.eye(3)) @ (prev_point - pos))
            spring = hinge_spring_points(pos, rot if k == 0 else np.eye(3), FLEXION_AXIS,
                                         limits, prev_point, (-lever, 0.0, 0.0),
                                         parent_share=0.0)
            plans.append(SpringPlan(name, par, spring.point_parent, idx, spring.point_child,
                                    idx, spring.moment_arm, spring.rest_moment_arm,
                                    frequency_hz=frequency_hz,
                                    damping_ratio=damping_ratio))
            prev_point = np.array([0.5 * ln, 0.0, 0.0])
            par, pos = idx, np.array([ln, 0.0, 0.0])
            if last:
                if contacts:
                    builder.add_contact_sphere(f"{prefix}{d.name}_tip", idx, (ln - r, 0.0, 0.0),
                                               r)
                tips[d.name] = (name, (ln, 0.0, 0.0))
    return plans, tips


def build_hand(height: float = 1.75, mass: float = 70.0, sex: str = "male", stiffness=None,
               damping=None, wrist: bool = True) -> Model:
    """The 14-DOF hand on a fixed forearm: 15 DOF (wrist flexion + 14), or 14 with
    ``wrist=False``.

    World frame = hand frame H at q = 0: the wrist at the origin, fingers forward (+x), thumb
    to the left (+y), palm facing down (-z), gravity -z. Every body needs a joint, so with
    ``wrist=True`` (default) the palm is the root body on a wrist-flexion hinge (axis +y,
    -70..80 deg, flexion positive) held by a spring from a point on the (fixed, not modelled)
    forearm; with ``wrist=False`` the palm is welded to the world: it is no body, its mass is
    recorded in ``meta["base_mass_kg"]``, and the five digits hang from the world.
    ``stiffness``/``damping``: None (defaults, see the module docstring), a scalar K / B for
    every spring, or ``{spring name: value}``. End effector: the index fingertip.
    """
    geom = hand_geometry(height, mass, sex)
    b = ModelBuilder("hand")
    plans: list[SpringPlan] = []
    load_scale = (mass / 70.0) * (height / 1.75)
    if wrist:
        limits = (WRIST_FLEX_LIMITS_DEG[0] * DEG, WRIST_FLEX_LIMITS_DEG[1] * DEG)
        palm = b.add_body("wrist_flex", -1, axis=FLEXION_AXIS, limits=limits,
                          mass=geom.palm_mass, com=geom.palm_com, inertia=geom.palm_inertia,
                          capsule=geom.palm_capsule)
        forearm_point = np.array([-0.5 * anthropometry.LENGTH_FRACTION["forearm"] * height,
                                  0.0, 0.0])
        spring = hinge_spring_points(np.zeros(3), np.eye(3), FLEXION_AXIS, limits,
                                     forearm_point, geom.palm_com * [1.0, 0.0, 0.0],
                                     parent_share=0.2)
        plans.append(SpringPlan("wrist_flex", -1, spring.point_parent, palm, spring.point_child,
                                palm, spring.moment_arm, spring.rest_moment_arm,
                                joint_stiffness=WRIST_STIFFNESS * load_scale))
        parent = palm
    else:
        parent = -1
    finger_plans, tips = add_fingers(b, parent, geom)
    plans += finger_plans
    ee = tips["index"]
    rest_k = add_planned_springs(b, plans, end_effector=ee, stiffness=stiffness,
                                 damping=damping)
    return b.build(
        end_effector=ee,
        description="The 14-DOF hand of Gu & Ballard Fig. 4 (thumb 2, fingers 3 each)"
                    + (" on a wrist-flexion hinge" if wrist else ", palm welded to the world"),
        meta={"height_m": height, "mass_kg": mass, "sex": sex, "wrist": wrist,
              "hand_length_m": geom.length, "hand_mass_kg": geom.mass,
              "base_mass_kg": 0.0 if wrist else geom.palm_mass,
              "palm_centre": {"body": "wrist_flex" if wrist else None,
                              "point": geom.palm_centre.tolist()},
              "fingertips": {k: {"body": v[0], "point": list(v[1])} for k, v in tips.items()},
              "end_effector": "index fingertip",
              "joint_stiffness_at_rest": rest_k["at_rest"],
              "joint_stiffness_peak": rest_k["peak"]})
