"""The walking balance rule, over lanes: state-dependent walking EPs (paper §III-B, the
"second category": plan the foot placement, then the leg EP), a SIMBICON-style balance rule
(Yin, Loken & van de Panne 2007) in EP form.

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

Over lanes, what differs between lanes is the phase (each lane's current EP): it picks the
targets and which leg stands. So the targets are gathered per lane (:func:`phase_target`),
every leg spring's rest angle is formed for both roles and the lane's role is selected
(:func:`select`), and the stance hip's rule is evaluated for the stance leg of each lane. The
arithmetic stays elementwise; sin / cos are those of lanes.py. The host side (the slots, the
hinge fits, the per-phase targets) is warp_ep/gait_rule.py.
"""


from types import SimpleNamespace

import warp as wp

TORSO_SLOT = 6  # the slot of the torso spring (0-5: both legs' hip, knee, ankle)
PELVIS_SLOT = 7  # in `dof` only: the pelvis pitch coordinate


def make_simd_gait(L: SimpleNamespace, ModelArrays, LaneScratch, LaneContact):
    W = L.width
    real = L.real
    lane, ilane = L.lane, L.ilane

    @wp.struct
    class LaneGait:
        """gait.Gait over lanes: the model's indices (shared), per-lane targets and gains."""
        enabled: int  # 0: no state-dependent EPs (every spring follows the EP schedule)
        dof: wp.array(dtype=wp.int32)  # [8] the slots' joint coordinates, then the pelvis
        spring: wp.array(dtype=wp.int32)  # [7] the slots' springs
        fit: wp.array2d(dtype=real)  # [7, 3] l^2 = fit0 + fit1 cos q + fit2 sin q
        foot_body: wp.array(dtype=wp.int32)  # [2] right, left foot body (origin = ankle)
        foot_contact: wp.array2d(dtype=wp.int32)  # [2, 2] heel and toe sphere of each foot
        stance: wp.array2d(dtype=ilane)  # [group, phase] 0 right / 1 left stance
        switch_foot: wp.array2d(dtype=ilane)  # [group, phase] foot ending it (-1: time)
        target: wp.array3d(dtype=lane)  # [group, phase, 7] see gait.TARGETS
        gain: wp.array2d(dtype=lane)  # [group, 4] see gait.GAINS
        # [group, 4] the last dynamics call's centre of mass forward position and velocity,
        # right and left ankle forward position (gait.Gait.memory)
        memory: wp.array2d(dtype=lane)

    @wp.func
    def select(mask: ilane, a: lane, b: lane):
        """a in the lanes where mask != 0, b elsewhere."""
        out = b
        for l in range(W):
            if mask[l] != 0:
                out[l] = a[l]
        return out

    @wp.func
    def phase_target(rule: LaneGait, g: int, phase: ilane, t: int):
        """Target t (gait.TARGETS) of each lane's phase."""
        out = lane()
        for l in range(W):
            out[l] = rule.target[g, phase[l], t][l]
        return out

    @wp.func
    def rest_length_at(rule: LaneGait, slot: int, angle: lane):
        """gait.rest_length_at: rest length of a slot's spring that makes ``angle`` its rest
        angle."""
        sn, c = L.sincos(angle)
        sq = lane(rule.fit[slot, 0]) + c * rule.fit[slot, 1] + sn * rule.fit[slot, 2]
        return L.sqrt(wp.max(sq, lane(real(1e-8))))

    @wp.func
    def set_rest_angle(m: ModelArrays, rule: LaneGait, rest: wp.array2d(dtype=lane), g: int,
                       slot: int, angle: lane):
        """gait.set_rest_angle: the angle clamped to the joint's limits, as a rest length."""
        j = rule.dof[slot]
        a = wp.min(wp.max(angle, lane(m.joint_lower[j])), lane(m.joint_upper[j]))
        rest[g, rule.spring[slot]] = rest_length_at(rule, slot, a)

    @wp.func
    def com_forward(m: ModelArrays, g: int, s: LaneScratch):
        """gait.com_forward: forward (x) position and velocity of the whole-body centre of
        mass (needs the kinematics and body velocities in s)."""
        total = real(0.0)
        x = lane()
        v = lane()
        for b in range(m.n_dof):
            mass = m.body_mass[b]
            if mass > real(0.0):
                com = L.load3(s.pos, g, b) + L.rotate_const(L.load33(s.rot, g, b),
                                                            m.body_com[b])
                x = x + com[0] * mass
                velocity = L.point_velocity(L.load3(s.vel_w, g, b), L.load3(s.vel_v, g, b),
                                            com)
                v = v + velocity[0] * mass
                total = total + mass
        return x / total, v / total

    @wp.func
    def foot_down(rule: LaneGait, c: LaneContact, g: int, l: int, foot: int):
        """gait.foot_down for lane l."""
        return c.normal_force[g, rule.foot_contact[foot, 0]][l] > real(0.0) or \
            c.normal_force[g, rule.foot_contact[foot, 1]][l] > real(0.0)

    @wp.func
    def phase_may_end(rule: LaneGait, c: LaneContact, g: int, l: int, phase: int):
        """gait.phase_may_end for lane l: false while a contact-ended phase waits for its foot
        to touch the ground."""
        ok = bool(True)
        if rule.enabled != 0:
            foot = rule.switch_foot[g, phase][l]
            if foot >= 0:
                ok = foot_down(rule, c, g, l, foot)
        return ok

    @wp.func
    def length_and_arm(rule: LaneGait, slot: int, angle: lane):
        """gait.length_and_arm: length l(angle) of a slot's spring and dl/dq there."""
        sn, c = L.sincos(angle)
        length = L.sqrt(wp.max(lane(rule.fit[slot, 0]) + c * rule.fit[slot, 1]
                               + sn * rule.fit[slot, 2], lane(real(1e-8))))
        return length, wp.cw_div(c * rule.fit[slot, 2] - sn * rule.fit[slot, 1],
                                 length * real(2.0))

    @wp.func
    def elastic_torque(rule: LaneGait, stiffness: wp.array2d(dtype=lane),
                       rest: wp.array2d(dtype=lane), q: wp.array2d(dtype=lane), g: int,
                       slot: int):
        """gait.elastic_torque: generalised force of a slot's spring on its joint,
        -K (l - l_r) dl/dq."""
        k = rule.spring[slot]
        length, arm = length_and_arm(rule, slot, q[g, rule.dof[slot]])
        return L.mul(L.mul(-stiffness[g, k], length - rest[g, k]), arm)

    @wp.func
    def balance_rest_lengths(m: ModelArrays, rule: LaneGait, stiffness: wp.array2d(dtype=lane),
                             q: wp.array2d(dtype=lane), qd: wp.array2d(dtype=lane),
                             rest: wp.array2d(dtype=lane), phase: ilane, g: int):
        """gait.balance_rest_lengths over lanes, ``phase`` each lane's current EP: overwrite the
        leg and trunk rest lengths with the balance rule's, from the kinematics of the last
        dynamics call (one step old) kept by :func:`remember_kinematics`."""
        if rule.enabled != 0:
            stance = ilane()
            for l in range(W):
                stance[l] = rule.stance[g, phase[l]][l]
            right_stance = ilane()  # 1 where the right leg stands (the left one swings)
            for l in range(W):
                if stance[l] == 0:
                    right_stance[l] = 1
            pelvis = q[g, rule.dof[PELVIS_SLOT]]
            pelvis_rate = qd[g, rule.dof[PELVIS_SLOT]]
            com_x = rule.memory[g, 0]
            com_v = rule.memory[g, 1]
            d = com_x - select(right_stance, rule.memory[g, 2], rule.memory[g, 3])
            thigh = phase_target(rule, g, phase, 0) + L.mul(rule.gain[g, 0], d) \
                + L.mul(rule.gain[g, 1], com_v)
            knee_swing = phase_target(rule, g, phase, 1)
            ankle_swing = phase_target(rule, g, phase, 2)
            knee_stance = phase_target(rule, g, phase, 3)
            ankle_stance = phase_target(rule, g, phase, 4)
            for side in range(2):  # 0 right, 1 left: each side's role differs between lanes
                swings = ilane()
                for l in range(W):
                    if stance[l] != side:
                        swings[l] = 1
                # the swing hip's rest angle on both hips; the stance hip's is replaced below
                set_rest_angle(m, rule, rest, g, 3 * side, thigh + pelvis)
                set_rest_angle(m, rule, rest, g, 3 * side + 1,
                               select(swings, knee_swing, knee_stance))
                set_rest_angle(m, rule, rest, g, 3 * side + 2,
                               select(swings, ankle_swing, ankle_stance))
            set_rest_angle(m, rule, rest, g, TORSO_SLOT, phase_target(rule, g, phase, 5) - pelvis)
            # stance hip: the pelvis's world pitch PD, plus the reactions of the swing hip and
            # the trunk springs on the pelvis cancelled (SIMBICON: tau_stance = -tau_torso -
            # tau_swing), for the stance leg of each lane
            swing_torque = select(right_stance, elastic_torque(rule, stiffness, rest, q, g, 3),
                                  elastic_torque(rule, stiffness, rest, q, g, 0))
            length_r, arm_r = length_and_arm(rule, 0, q[g, rule.dof[0]])
            length_l, arm_l = length_and_arm(rule, 3, q[g, rule.dof[3]])
            length = select(right_stance, length_r, length_l)
            arm = select(right_stance, arm_r, arm_l)
            spring_r = rule.spring[0]
            spring_l = rule.spring[3]
            stiffness_hip = select(right_stance, stiffness[g, spring_r], stiffness[g, spring_l])
            stiff = L.mul(L.mul(stiffness_hip, arm), arm)  # the joint's rotational stiffness
            pelvis_target = phase_target(rule, g, phase, 6)
            torque = L.mul(-stiff, L.mul(rule.gain[g, 2], pelvis - pelvis_target)
                           + L.mul(rule.gain[g, 3], pelvis_rate)) \
                + elastic_torque(rule, stiffness, rest, q, g, TORSO_SLOT) - swing_torque
            offset = wp.min(wp.max(wp.cw_div(torque, stiff), lane(real(-1.0))),
                            lane(real(1.0)))  # rad
            stance_rest = length + L.mul(arm, offset)
            rest[g, spring_r] = select(right_stance, stance_rest, rest[g, spring_r])
            rest[g, spring_l] = select(right_stance, rest[g, spring_l], stance_rest)

    @wp.func
    def remember_kinematics(m: ModelArrays, rule: LaneGait, g: int, s: LaneScratch):
        """gait.remember_kinematics: keep what the balance rule needs of the kinematics now in
        s (after a dynamics call), so that the motion does not depend on the recorder."""
        if rule.enabled != 0:
            com_x, com_v = com_forward(m, g, s)
            rule.memory[g, 0] = com_x
            rule.memory[g, 1] = com_v
            for foot in range(2):
                rule.memory[g, 2 + foot] = s.pos[g, rule.foot_body[foot], 0]

    return SimpleNamespace(LaneGait=LaneGait, balance_rest_lengths=balance_rest_lengths,
                           remember_kinematics=remember_kinematics, phase_may_end=phase_may_end,
                           com_forward=com_forward, rest_length_at=rest_length_at)
