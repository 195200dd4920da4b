"""The walking machinery on the planar humanoid: gait EPs, contacts, push-off, falls."""

import numpy as np
import pytest

from warp_ep.errors import InputError
from warp_ep.models import get_model
from warp_ep.scores import normative_gait_curves
from warp_ep.walk import foot_contacts, gait_eps, run_walk, walk_batch, _values

MODEL = get_model("humanoid-walk")


def test_gait_eps_follow_the_normative_curves_mirrored():
    v = _values({"lead": 0.0, "amplitude": 1.0}, 1)
    eps = gait_eps(MODEL, v)
    r = [MODEL.dof_index(f"r_{j}") for j in ("hip", "knee", "ankle")]
    l_ = [MODEL.dof_index(f"l_{j}") for j in ("hip", "knee", "ankle")]
    expected_r = normative_gait_curves(np.array([0, 25, 50, 75.0]))
    expected_l = normative_gait_curves(np.array([50, 75, 0, 25.0]))
    lo, hi = np.degrees(MODEL.joint_lower[r]), np.degrees(MODEL.joint_upper[r])
    np.testing.assert_allclose(np.degrees(eps[0][:, r]), np.clip(expected_r, lo, hi), atol=1e-9)
    np.testing.assert_allclose(np.degrees(eps[0][:, l_]), np.clip(expected_l, lo, hi), atol=1e-9)


def test_walkers_stand_on_the_ground_then_step_and_cycle():
    run = run_walk({"stiffness_scale": [1.8], "damping_scale": [0.5], "push": [0.027],
                    "stride_time": [1.18], "lead": [6.0], "torso_lean": [11.9],
                    "speed0": [0.94], "ramp": [0.6]}, duration=1.5, dt=5e-4, record_every=20)
    contact = foot_contacts(run.model, run.trajectory)
    early = run.trajectory.t < 0.1
    assert contact[0, early].any()  # starts (2 mm above) on the ground
    assert contact[0, :, 0].any() and contact[0, :, 1].any()  # both feet touch down
    assert (run.trajectory.ep_start_step[0] > 0).sum() >= 3  # the cycle advanced
    x = run.trajectory.q[0, :, MODEL.dof_index("base_x")]
    assert np.nanmax(x) > 0.8  # it travels forward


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
    from warp_ep.batch import Batch, Ground, simulate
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
        traj = simulate(batch, duration=5.0, dt=5e-4, record_every=200, ground=Ground(),
                        fall_body="pelvis", fall_height=0.55)
        status[scale] = int(traj.status[0])
    assert status[1.0] == 3  # fallen
    assert status[2.0] in (0, 1)  # still standing after 5 s


def test_short_contact_gaps_are_closed():
    from warp_ep.walk import _close_gaps

    on = np.array([[1, 1, 0, 1, 1, 0, 0, 0, 0, 1, 0]], dtype=bool)
    closed = _close_gaps(on, 2)
    assert closed[0].tolist() == [True, True, True, True, True, False, False, False, False,
                                  True, False]
