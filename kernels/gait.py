"""State-dependent walking EPs (paper §III-B, the "second category": plan the foot placement,
then the leg EP), a SIMBICON-style balance rule (Yin, Loken & van de Panne 2007) in EP form.

The gait cycle has four phases (the four EPs of paper Fig. 8): right stance with the left leg
lifting (phase 0, on phase time), right stance with the left leg reaching until the left foot
touches the ground (phase 1, on contact), then the mirror (phases 2, 3). In every step the
rest lengths of the leg and trunk springs are set from rest *angles* chosen from the state:

* swing hip: the swing thigh held at a world angle ``phi = phi_0 + c_d d + c_v v`` (forward
  positive), where ``d`` is the horizontal offset of the whole-body centre of mass in front of
  the stance ankle and ``v`` its forward velocity (the foot-placement rule); rest angle
  ``phi + pelvis`` (thigh world angle = hip - pelvis pitch);
* stance hip: the pelvis held in the world frame, rest angle ``q_hip - k_p (pelvis - pelvis_0)
  - k_d pelvis_rate``, plus the offset whose torque cancels the reactions of the swing hip and
  trunk springs on the pelvis (SIMBICON's ``tau_stance = -tau_torso - tau_swing``);
* trunk: the upper trunk held at a world pitch, rest angle ``trunk_0 - pelvis``;
* knees and ankles: per-phase rest angles (from the normative curves, then searched).

A rest angle becomes a rest length through the spring's exact hinge geometry: a spring joining
points fixed to the two bodies of one hinge has ``l(q)^2 = a + b cos q + c sin q``; ``(a, b, c)``
are fitted per spring on the host (``fit``), so ``l_r = l(angle)`` costs one sqrt. Every other
spring (arms) keeps following the EP schedule.

Slots (per instance): dofs ``r_hip r_knee r_ankle l_hip l_knee l_ankle torso pelvis``; targets
per phase ``swing_thigh knee_swing ankle_swing knee_stance ankle_stance trunk pelvis`` (rad);
gains ``c_d (rad/m) c_v (rad s/m) k_p (-) k_d (s)``.

The CPU SIMD fast path repeats this rule over lanes of 8 instances (simd_gait.py, same function
names); a change here needs the same change there (tests/test_simd_gait.py holds the two to
each other).
"""

from types import SimpleNamespace

import warp as wp

N_SLOTS = 7  # controlled springs: both legs' hip, knee, ankle, and the torso
TORSO_SLOT = 6
PELVIS_SLOT = 7  # in `dof` only: the pelvis pitch coordinate
TARGETS = ("swing_thigh", "knee_swing", "ankle_swing", "knee_stance", "ankle_stance", "trunk",
           "pelvis")
GAINS = ("c_d", "c_v", "k_p", "k_d")


def make_gait(T: SimpleNamespace, sp, st, kin, contacts):
    scalar = T.scalar
    ModelArrays, Scratch = st.ModelArrays, st.Scratch
    Contact = contacts.Contact

    @wp.struct
    class Gait:
        """The balance rule's model indices (shared) and per-instance targets and gains."""
        enabled: int  # 0: no state-dependent EPs (every spring follows the EP schedule)
        dof: wp.array(dtype=wp.int32)  # [8] the slots' joint coordinates, then the pelvis
        spring: wp.array(dtype=wp.int32)  # [7] the slots' springs
        fit: wp.array2d(dtype=scalar)  # [7, 3] l^2 = fit0 + fit1 cos q + fit2 sin q
        foot_body: wp.array(dtype=wp.int32)  # [2] right, left foot body (origin = ankle)
        foot_contact: wp.array2d(dtype=wp.int32)  # [2, 2] heel and toe sphere of each foot
        stance: wp.array2d(dtype=wp.int32)  # [instance, phase] 0 right / 1 left stance
        switch_foot: wp.array2d(dtype=wp.int32)  # [instance, phase] foot ending it (-1: time)
        target: wp.array3d(dtype=scalar)  # [instance, phase, 7] see TARGETS
        gain: wp.array2d(dtype=scalar)  # [instance, 4] see GAINS
        # [instance, 4] what the rule reads of the last dynamics call's kinematics: the centre
        # of mass's forward position and velocity, the right and left ankle's forward position
        # (kept here, not read from the scratch, which the recorder overwrites)
        memory: wp.array2d(dtype=scalar)

    @wp.func
    def rest_length_at(g: Gait, slot: int, angle: scalar):
        """Rest length of a slot's spring that makes ``angle`` its rest angle."""
        sq = g.fit[slot, 0] + g.fit[slot, 1] * wp.cos(angle) + g.fit[slot, 2] * wp.sin(angle)
        return wp.sqrt(wp.max(sq, scalar(1e-8)))

    @wp.func
    def set_rest_angle(m: ModelArrays, g: Gait, rest: wp.array2d(dtype=scalar), i: int,
                       slot: int, angle: scalar):
        j = g.dof[slot]
        a = wp.clamp(angle, m.joint_lower[j], m.joint_upper[j])
        rest[i, g.spring[slot]] = rest_length_at(g, slot, a)

    @wp.func
    def com_forward(m: ModelArrays, i: int, s: Scratch):
        """Forward (x) position and velocity of the whole-body centre of mass (needs the
        kinematics and body velocities in s)."""
        total = scalar(0.0)
        x = scalar(0.0)
        v = scalar(0.0)
        for b in range(m.n_dof):
            mass = m.body_mass[b]
            if mass > scalar(0.0):
                c = kin.world_com(m, i, b, s)
                x = x + mass * c[0]
                v = v + mass * sp.point_velocity(s.vel[i, b], c)[0]
                total = total + mass
        return x / total, v / total

    @wp.func
    def foot_down(g: Gait, c: Contact, i: int, foot: int):
        return c.normal_force[i, g.foot_contact[foot, 0]] > scalar(0.0) or \
            c.normal_force[i, g.foot_contact[foot, 1]] > scalar(0.0)

    @wp.func
    def phase_may_end(g: Gait, c: Contact, i: int, phase: int):
        """False while a contact-ended phase waits for its foot to touch the ground."""
        ok = bool(True)
        if g.enabled != 0:
            foot = g.switch_foot[i, phase]
            if foot >= 0:
                ok = foot_down(g, c, i, foot)
        return ok

    @wp.func
    def length_and_arm(g: Gait, slot: int, angle: scalar):
        """Length l(angle) of a slot's spring and dl/dq there."""
        c = wp.cos(angle)
        sn = wp.sin(angle)
        length = wp.sqrt(wp.max(g.fit[slot, 0] + g.fit[slot, 1] * c + g.fit[slot, 2] * sn,
                                scalar(1e-8)))
        return length, (g.fit[slot, 2] * c - g.fit[slot, 1] * sn) / (scalar(2.0) * length)

    @wp.func
    def elastic_torque(g: Gait, stiffness: wp.array2d(dtype=scalar),
                       rest: wp.array2d(dtype=scalar), q: wp.array2d(dtype=scalar), i: int,
                       slot: int):
        """Generalised force of a slot's spring on its joint, -K (l - l_r) dl/dq."""
        k = g.spring[slot]
        length, arm = length_and_arm(g, slot, q[i, g.dof[slot]])
        return -stiffness[i, k] * (length - rest[i, k]) * arm

    @wp.func
    def balance_rest_lengths(m: ModelArrays, g: Gait, stiffness: wp.array2d(dtype=scalar),
                             q: wp.array2d(dtype=scalar), qd: wp.array2d(dtype=scalar),
                             rest: wp.array2d(dtype=scalar), phase: int, i: int, s: Scratch):
        """Overwrite the leg and trunk rest lengths with the balance rule's (module doc).
        Uses the kinematics of the last dynamics call (one step old), as kept by
        :func:`remember_kinematics`."""
        if g.enabled != 0:
            stance = g.stance[i, phase]
            swing = 1 - stance
            pelvis = q[i, g.dof[PELVIS_SLOT]]
            pelvis_rate = qd[i, g.dof[PELVIS_SLOT]]
            com_x = g.memory[i, 0]
            com_v = g.memory[i, 1]
            d = com_x - g.memory[i, 2 + stance]
            thigh = g.target[i, phase, 0] + g.gain[i, 0] * d + g.gain[i, 1] * com_v
            set_rest_angle(m, g, rest, i, 3 * swing, thigh + pelvis)
            set_rest_angle(m, g, rest, i, 3 * swing + 1, g.target[i, phase, 1])
            set_rest_angle(m, g, rest, i, 3 * swing + 2, g.target[i, phase, 2])
            set_rest_angle(m, g, rest, i, 3 * stance + 1, g.target[i, phase, 3])
            set_rest_angle(m, g, rest, i, 3 * stance + 2, g.target[i, phase, 4])
            set_rest_angle(m, g, rest, i, TORSO_SLOT, g.target[i, phase, 5] - pelvis)
            # stance hip: the pelvis's world pitch PD, plus the reactions of the swing hip and
            # the trunk springs on the pelvis cancelled (SIMBICON's tau_stance = -tau_torso -
            # tau_swing); pelvis pitch about +y gets -tau_torso + tau_stance + tau_swing
            hip = 3 * stance
            k = g.spring[hip]
            length, arm = length_and_arm(g, hip, q[i, g.dof[hip]])
            stiff = stiffness[i, k] * arm * arm  # the joint's rotational stiffness
            torque = -stiff * (g.gain[i, 2] * (pelvis - g.target[i, phase, 6])
                               + g.gain[i, 3] * pelvis_rate) \
                + elastic_torque(g, stiffness, rest, q, i, TORSO_SLOT) \
                - elastic_torque(g, stiffness, rest, q, i, 3 * swing)
            offset = wp.clamp(torque / stiff, scalar(-1.0), scalar(1.0))  # rad
            rest[i, k] = length + arm * offset

    @wp.func
    def remember_kinematics(m: ModelArrays, g: Gait, i: int, s: Scratch):
        """Keep what the balance rule needs of the kinematics now in s (after a dynamics call),
        so that recording a frame, which recomputes s at the new state, cannot change the
        next step: the motion is the same whatever the recorder's interval."""
        if g.enabled != 0:
            com_x, com_v = com_forward(m, i, s)
            g.memory[i, 0] = com_x
            g.memory[i, 1] = com_v
            for foot in range(2):
                g.memory[i, 2 + foot] = s.pos[i, g.foot_body[foot]][0]

    return SimpleNamespace(Gait=Gait, balance_rest_lengths=balance_rest_lengths,
                           remember_kinematics=remember_kinematics,
                           phase_may_end=phase_may_end, com_forward=com_forward,
                           rest_length_at=rest_length_at)
