"""EP schedules for gait: phase-time switching, cycles, and the touchdown push-off."""

import numpy as np

from warp_ep.batch import Batch, simulate
from warp_ep.models import PRISMATIC, ModelBuilder, get_model
from warp_ep.scene import Ground, Scene


def test_cyclic_time_switched_schedule_alternates():
    arm = get_model("arm3")
    a, b = arm.q_initial, arm.q_initial + np.array([0.4, 0.3, 0.0])
    batch = Batch.build(arm, np.stack([a, b])[None], ramp_steps=100)
    batch.ep_hold_steps = np.array([[300, 300]])
    batch.cycle_start = np.array([0])
    traj = simulate(batch, duration=2.0, record_every=10, precision="float64")
    # 2000 steps, a switch every 300: the last switches were to EP 0 at 1800, to EP 1 at 1500
    assert traj.ep_start_step[0].tolist() == [1800, 1500]
    shoulder = traj.q[0, :, 0]
    t = traj.t
    # the shoulder goes back and forth between the two EPs
    assert shoulder[np.searchsorted(t, 0.59)] > a[0] + 0.3
    assert shoulder[np.searchsorted(t, 0.89)] < a[0] + 0.1


def hanging_ball():
    b = ModelBuilder("hanging-ball")
    b.add_body("z", -1, joint_type=PRISMATIC, axis=(0, 0, 1), mass=1.0, inertia=(1e-3,) * 3,
               limits=(-1, 2), q_initial=0.05)
    b.add_spring("cord", -1, (0.0, 0.0, 1.0), 0, (0.0, 0.0, 0.0), 50.0, 5.0)
    b.add_contact_sphere("ball", 0, (0, 0, 0), 0.05)
    return b.build(end_effector=("z", (0, 0, 0)), check_springs=False)


def test_push_fires_on_touchdown_and_lasts_push_steps():
    model = hanging_ball()
    q0 = np.array([[0.1]])  # 5 cm above the ground; the cord lets it down onto it
    batch = Batch.build(model, [[0.04]], q_initial=q0, stiffness=50.0, damping=5.0,
                        ramp_steps=1, rest_mode="kinematic")
    batch.push_contact = np.array([[0]])
    batch.push_spring = np.array([[0]])
    batch.push_amount = np.array([0.1])
    batch.push_steps = np.array([1000])
    on_ground = Scene(ground=Ground())
    pushed = simulate(batch, on_ground, duration=3.0, record_every=1, precision="float64")
    batch.push_amount = np.array([0.0])
    plain = simulate(batch, on_ground, duration=3.0, record_every=1, precision="float64")
    f_push, f_plain = pushed.contact_force[0, :, 0], plain.contact_force[0, :, 0]
    touch = int(np.argmax(f_plain > 0))
    assert touch > 0 and np.array_equal(f_push[:touch], f_plain[:touch])
    # during the push the cord is 0.1 m longer: K * 0.1 = 5 N more on the ground
    mid = touch + 900  # the landing transient has died down
    np.testing.assert_allclose(f_push[mid] - f_plain[mid], 5.0, atol=0.5)
    # and it ends: long after, the two runs carry the same load again
    np.testing.assert_allclose(f_push[-1], f_plain[-1], atol=0.05)
