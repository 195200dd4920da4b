"""The walking machinery on the planar humanoid: gait EPs, the balance rule, contacts, push-off,
falls, and the shipped walking and running parameters."""

import numpy as np
import pytest

from warp_ep.batch import rest_lengths
from warp_ep.errors import InputError
from warp_ep.gait_rule import SLOT_DOFS, spring_length_fit
from warp_ep.models import get_model
from warp_ep.walk import (RUN_PARAMS, WALK_PARAMS, balance_targets, foot_contacts, run_walk,
                          walk_batch, _values)

MODEL = get_model("humanoid-walk")
#: the balance rule switched off: leg and trunk EPs fixed in joint space, no foot placement
NO_BALANCE = {"c_d": 0.0, "c_v": 0.0, "pelvis_gain": 0.0, "pelvis_damping": 0.0}


def test_spring_length_fit_is_exact_for_the_hinge_springs():
    """l(q)^2 = a + b cos q + c sin q holds for a spring fixed to the two bodies of a hinge, so
    the kernel's rest length for a rest angle is that spring's length at the angle."""
    fit = spring_length_fit(MODEL)
    rng = np.random.default_rng(0)
    for slot, name in enumerate(SLOT_DOFS):
        j = MODEL.dof_index(name)
        k = list(MODEL.spring_names).index(name)
        q = np.repeat(MODEL.q_initial[None], 5, axis=0)
        q[:, j] = rng.uniform(MODEL.joint_lower[j], MODEL.joint_upper[j], 5)
        length = rest_lengths(MODEL, q, MODEL.spring_stiffness, mode="kinematic")[:, k]
        model_sq = fit[slot, 0] + fit[slot, 1] * np.cos(q[:, j]) + fit[slot, 2] * np.sin(q[:, j])
        np.testing.assert_allclose(np.sqrt(model_sq), length, atol=1e-9)


def test_balance_targets_per_phase_and_mirrored_schedule():
    v = _values({"swing_hip": 30.0, "swing_hip_late": 10.0, "swing_knee": 50.0,
                 "swing_knee_late": 4.0}, 2)
    target, gain = balance_targets(v)
    assert target.shape == (2, 4, 7) and gain.shape == (2, 4)
    np.testing.assert_allclose(np.degrees(target[0, :, 0]), [30, 10, 30, 10])
    np.testing.assert_allclose(np.degrees(target[0, :, 1]), [50, 4, 50, 4])
    batch = walk_batch(MODEL, {"lift_time": 0.2}, dt=1e-3)
    assert batch.gait.stance[0].tolist() == [0, 0, 1, 1]  # right stance, then left
    assert batch.gait.switch_foot[0].tolist() == [-1, 1, -1, 0]  # reach ends on touchdown
    assert batch.ep_hold_steps[0, 0] == 200


def test_walkers_stand_on_the_ground_then_step_and_cycle():
    run = run_walk({}, duration=2.0, dt=5e-4, record_every=20)
    contact = foot_contacts(run.model, run.trajectory)
    early = run.trajectory.t < 0.1
    assert contact[0, early].any()  # starts (2 mm above) on the ground
    assert contact[0, :, 0].any() and contact[0, :, 1].any()  # both feet touch down
    assert (run.trajectory.ep_start_step[0] > 0).sum() >= 3  # the cycle advanced
    x = run.trajectory.q[0, :, MODEL.dof_index("base_x")]
    assert np.nanmax(x) > 1.0  # it travels forward


def test_the_balance_rule_keeps_a_pushed_walker_up():
    """A walker shoved forward (30 % faster start) keeps walking with the balance rule and
    falls with it switched off (same EPs otherwise)."""
    speed = 1.3 * WALK_PARAMS["speed0"][0]
    params = {"speed0": [speed, speed]}
    for name, off in NO_BALANCE.items():
        params[name] = [WALK_PARAMS[name][0], off]
    runs = run_walk(params, duration=6.0, dt=5e-4, record_every=20)
    status = runs.trajectory.status
    assert status[0] in (0, 1) and runs.scores["steps"][0] >= 5
    assert status[1] == 3  # fallen


def test_a_limp_walker_is_flagged_fallen():
    run = run_walk({"stiffness_scale": [0.05], "damping_scale": [0.05]}, duration=3.0,
                   dt=5e-4, record_every=20)
    assert run.trajectory.status[0] == 3
    assert run.scores["fell"][0] == 1.0


def test_bad_walk_parameters_name_the_field():
    with pytest.raises(InputError, match=r"walk.push\[0\]"):
        walk_batch(MODEL, {"push": [-1.0]})
    with pytest.raises(InputError, match="walk.strid"):
        walk_batch(MODEL, {"strid_time": 1.0})


def test_quiet_standing_needs_stiffer_springs_than_the_defaults():
    """The body on its feet is a multi-joint inverted pendulum: leaning 3 deg forward (centre of
    mass over the middle of the foot), the humanoid stands 5 s with springs twice the defaults
    and falls with the defaults (a finding to build the gait on, see docs/walking.md)."""
    from warp_ep.batch import Batch, simulate
    from warp_ep.scene import FallTest, Ground, Scene
    from warp_ep.walk import standing_height

    lean = 3 * np.pi / 180
    q0 = MODEL.q_initial.copy()[None]
    for name in ("r_ankle", "l_ankle", "pelvis"):
        q0[0, MODEL.dof_index(name)] = lean  # the body leans forward, feet flat
    q0[0, MODEL.dof_index("base_z")] = standing_height(MODEL, q0)[0] - 2.5e-4
    status = {}
    for scale in (1.0, 2.0):
        batch = Batch.build(MODEL, q0, q_initial=q0, stiffness=MODEL.spring_stiffness * scale,
                            damping=MODEL.spring_damping * scale, rest_mode="kinematic")
        traj = simulate(batch, Scene(ground=Ground(), fall=FallTest("pelvis", 0.55)),
                        duration=5.0, dt=5e-4, record_every=200)
        status[scale] = int(traj.status[0])
    assert status[1.0] == 3  # fallen
    assert status[2.0] in (0, 1)  # still standing after 5 s


def test_short_contact_gaps_are_closed():
    from warp_ep.walk import _close_gaps

    on = np.array([[1, 1, 0, 1, 1, 0, 0, 0, 0, 1, 0]], dtype=bool)
    closed = _close_gaps(on, 2)
    assert closed[0].tolist() == [True, True, True, True, True, False, False, False, False,
                                  True, False]


@pytest.mark.slow
def test_the_shipped_defaults_walk_like_a_person():
    """The walking check: with the shipped WALK_PARAMS the humanoid takes >= 20 steps
    without falling at human speed, cadence and stance fraction, near the normative curves."""
    run = run_walk({}, duration=15.0, dt=5e-4, record_every=1)
    s = {k: float(np.asarray(v, dtype=float)[0]) for k, v in run.scores.items()}
    assert run.trajectory.status[0] in (0, 1)  # not fallen, not diverged
    assert s["steps"] >= 20
    assert 0.8 <= s["speed"] <= 1.6
    assert 90.0 <= s["cadence"] <= 130.0
    assert 0.55 <= s["stance_fraction"] <= 0.68
    assert s["flight_fraction"] == 0.0
    assert s["joint_rmse"] < 10.0  # the target (9.7 deg measured over 20 s)


@pytest.mark.slow
@pytest.mark.parametrize("precision", ["float32", "float64"])
def test_a_stronger_push_runs_with_flight_phases(precision):
    """RUN_PARAMS (a stronger push than walking's) gives flight phases, both feet off the
    ground, on most strides over 15 s. Which strides fly is round-off sensitive (the push and
    the touchdown that fires it are threshold crossings), so the fraction is held, not every
    stride: measured (AMD EPYC, AVX2) 22 of 34 strides in float32, 20 of 21 in float64."""
    assert RUN_PARAMS["push"] > 5 * WALK_PARAMS["push"][0]
    run = run_walk(RUN_PARAMS, duration=15.0, dt=5e-4, record_every=1, precision=precision)
    s = run.scores
    assert run.trajectory.status[0] == 0  # still running at the end
    assert s["strides"][0] >= 10
    assert s["flight_strides"][0] >= 0.5 * s["strides"][0]


def test_a_flight_phase_needs_both_feet_off_long_enough():
    from warp_ep.walk import strides_with_flight

    frame = 0.01
    right = np.array([0, 1, 1, 1, 0, 0, 0, 0, 0, 0, 1, 1, 1, 0, 0, 0, 0, 0, 0, 1], dtype=bool)
    left = np.array([0, 0, 0, 0, 0, 0, 1, 1, 0, 0, 0, 0, 0, 0, 0, 1, 1, 0, 0, 0], dtype=bool)
    contacts = np.stack([right, left], axis=-1)[None]
    # strides [1, 10) and [10, 19): both-off runs of 2 frames (20 ms) each, then 2 and 2
    assert strides_with_flight(contacts, frame, min_flight=0.02)[0] == 2
    assert strides_with_flight(contacts, frame, min_flight=0.03)[0] == 0
    left[8:10] = True  # the first stride's late gap closes; its early one (frames 4-5) stays
    contacts = np.stack([right, left], axis=-1)[None]
    assert strides_with_flight(contacts, frame, min_flight=0.02)[0] == 2
    left[4:6] = True
    contacts = np.stack([right, left], axis=-1)[None]
    assert strides_with_flight(contacts, frame, min_flight=0.02)[0] == 1


def test_the_recorder_interval_does_not_change_the_walk():
    """Recording a frame recomputes the kinematics scratch at the new state; the balance rule
    keeps its own copy of the last dynamics call's (gait.remember_kinematics), so a walk
    recorded every step and every 20th step is the same motion, bit for bit."""
    every = run_walk({}, duration=3.0, dt=5e-4, record_every=1)
    sparse = run_walk({}, duration=3.0, dt=5e-4, record_every=20)
    np.testing.assert_array_equal(every.trajectory.q[:, ::20], sparse.trajectory.q)
    np.testing.assert_array_equal(every.trajectory.qd[:, ::20], sparse.trajectory.qd)
