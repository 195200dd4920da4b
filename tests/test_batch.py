"""Batches: independence of instances, divergence isolation, input validation, workers."""

from dataclasses import replace

import numpy as np
import pytest

from warp_ep import plan
from warp_ep.batch import Batch, simulate
from warp_ep.errors import InputError
from warp_ep.models import get_model

ARM = get_model("arm3")


def random_batch(N, seed=0):
    rng = np.random.default_rng(seed)
    q = rng.uniform(ARM.joint_lower, ARM.joint_upper, size=(N, 3))
    q0 = np.clip(ARM.q_initial + rng.uniform(-0.2, 0.2, size=(N, 3)), ARM.joint_lower,
                 ARM.joint_upper)
    return Batch.build(ARM, q, q_initial=q0, stiffness=rng.uniform(2e3, 2e4, size=(N, 3)),
                       damping=rng.uniform(100, 600, size=(N, 3)),
                       ramp_steps=rng.integers(50, 500, size=N))


def test_batch_of_4096_equals_each_instance_alone():
    batch = random_batch(4096)
    together = simulate(batch, duration=0.5, record_every=25)
    for i in np.random.default_rng(1).choice(4096, size=24, replace=False):
        alone = simulate(batch.select([i]), duration=0.5, record_every=25)
        assert np.array_equal(alone.q[0], together.q[i])
        assert np.array_equal(alone.hand[0], together.hand[i])


@pytest.mark.slow
def test_every_instance_of_4096_alone():
    batch = random_batch(4096, seed=5)
    together = simulate(batch, duration=0.3, record_every=30)
    for i in range(4096):
        alone = simulate(batch.select([i]), duration=0.3, record_every=30)
        assert np.array_equal(alone.q[0], together.q[i]), i


def test_diverging_instances_are_flagged_and_isolated():
    batch = random_batch(16, seed=2)
    bad = batch.select(slice(None))
    bad.stiffness = bad.stiffness.copy()
    bad.stiffness[3] = 1e9  # explicit Euler at 1 ms cannot integrate this
    bad.qd_initial = bad.qd_initial.copy()
    bad.qd_initial[7, 1] = np.nan  # bypasses validation: the kernel must still cope
    clean = simulate(batch, duration=0.5, record_every=10)
    mixed = simulate(bad, duration=0.5, record_every=10)
    assert mixed.status[3] == 2 and mixed.status[7] == 2
    others = [i for i in range(16) if i not in (3, 7)]
    assert np.array_equal(mixed.q[others], clean.q[others])
    assert np.all(mixed.status[others] != 2)
    assert np.isnan(mixed.q[3, -1]).all()  # frames after divergence are NaN, not garbage


def test_workers_give_identical_results():
    batch = random_batch(64, seed=3)
    one = simulate(batch, duration=0.3, record_every=10, workers=1)
    two = simulate(batch, duration=0.3, record_every=10, workers=2)
    assert np.array_equal(one.q, two.q) and np.array_equal(one.status, two.status)


def test_ep_schedule_switches_to_the_second_ep():
    desk = plan.Box(center=(0.55, 0.0, -0.25), size=(0.3, 1.0, 0.04))
    schedule = plan.plan_reach(ARM, np.array([[0.55, 0.0, -0.18]]), obstacle=desk)
    batch = Batch.build(ARM, schedule.ep_q, n_eps=schedule.n_eps, ramp_steps=400,
                        switch_tol=0.1)
    traj = simulate(batch, duration=2.5, record_every=10)
    assert traj.ep_start_step[0, 1] > 0  # the second EP was set during the run
    np.testing.assert_allclose(traj.hand[0, -1], [0.55, 0.0, -0.18], atol=5e-3)
    # before the switch, the rest lengths ramped towards the via point's
    assert traj.status[0] != 2


@pytest.mark.parametrize("precision", ["float32", "float64"])
def test_hold_rest_lengths_of_repeated_rows_are_those_of_each_row(precision):
    """On the CPU rest_lengths solves each distinct (posture, stiffness) row once and copies it
    to its repeats; the result is the statics kernel's row for row, bit for bit."""
    from warp_ep import simulator as sim
    from warp_ep.batch import rest_lengths

    model = get_model("humanoid")
    rng = np.random.default_rng(2)
    q = model.q_initial + 0.3 * rng.uniform(-1, 1, (40, model.n_dof))
    K = model.spring_stiffness * rng.uniform(0.5, 2.0, (40, 1))
    take = rng.integers(0, 40, 300)
    q, K = q[take], K[take]
    q[:5] = q[5]  # the same posture under other stiffnesses stays its own row
    ref = sim.postures_kernel_call(
        model, "hold_rest_lengths", q, device="cpu", precision=precision,
        extra=(sim.to_device(K, sim.kernels(precision).types.scalar, "cpu"), 0),
        out_shape=lambda r: (r, model.n_springs))
    rest = rest_lengths(model, q, K, precision=precision)
    assert np.array_equal(rest, ref)
    assert len(np.unique(rest, axis=0)) == len(np.unique(np.concatenate([q, K], 1), axis=0))
    # one row repeated (the initial posture of a batch): solved once on any device
    same = rest_lengths(model, np.repeat(q[:1], 50, axis=0), np.repeat(K[:1], 50, axis=0),
                        precision=precision)
    assert same.shape == (50, model.n_springs) and np.array_equal(same, np.repeat(ref[:1], 50, 0))


def test_kinematic_rest_lengths_sag_under_gravity_hold_does_not():
    ep = plan.minimum_energy_posture(ARM, [[0.45, -0.2]]).q
    hold = simulate(Batch.build(ARM, ep, rest_mode="hold"), duration=2.0)
    sag = simulate(Batch.build(ARM, ep, rest_mode="kinematic"), duration=2.0)
    assert np.abs(hold.q[0, -1] - ep[0]).max() < 2e-3
    assert np.abs(sag.q[0, -1] - ep[0]).max() > 0.02
    # without gravity the kinematic rest lengths are exact
    flat = replace(ARM, gravity=np.zeros(3))
    exact = simulate(Batch.build(flat, ep, rest_mode="kinematic"), duration=2.0)
    assert np.abs(exact.q[0, -1] - ep[0]).max() < 2e-3


@pytest.mark.parametrize("kwargs, field", [
    (dict(stiffness=-1.0), "stiffness[0, 0]"),
    (dict(damping=[1.0, -2.0, 3.0]), "damping[0, 1]"),
    (dict(ramp_steps=0), "ramp_steps[0, 0]"),
    (dict(q_initial=[np.nan, 0, 0]), "q_initial[0, 0]"),
    (dict(stiffness=np.ones((2, 3))), "stiffness"),
    (dict(switch_tol=0.0), "switch_tol[0]"),
    (dict(rest_mode="floppy"), "rest_mode"),
])
def test_bad_batch_inputs_name_the_field(kwargs, field):
    with pytest.raises(InputError) as err:
        Batch.build(ARM, ARM.q_initial[None], **kwargs)
    assert str(err.value).startswith(field)


@pytest.mark.parametrize("kwargs, field", [
    (dict(dt=0.0), "dt"), (dict(duration=-1.0), "duration"), (dict(integrator="leapfrog"),
                                                               "integrator"),
    (dict(device="gpu0"), "device"), (dict(precision="float16"), "precision"),
    (dict(record_every=0), "record_every"), (dict(outputs=("hand", "joints")), "outputs"),
])
def test_bad_run_options_name_the_field(kwargs, field):
    batch = Batch.build(ARM, ARM.q_initial[None])
    with pytest.raises(InputError) as err:
        simulate(batch, **kwargs)
    assert str(err.value).startswith(field)


@pytest.mark.parametrize("precision, workers", [("float32", 1), ("float64", 1), ("float32", 2)])
def test_outputs_brings_back_only_the_named_frames(precision, workers):
    """simulate(outputs=...) returns the named per-frame arrays as the full run does and the
    others with 0 frames; statuses and EP switch steps always come back."""
    from warp_ep.batch import FRAME_OUTPUTS

    batch = random_batch(19, seed=4)
    run = dict(duration=0.2, record_every=20, precision=precision, workers=workers)
    full = simulate(batch, **run)
    hand_only = simulate(batch, outputs=("hand",), **run)
    assert len(hand_only) == 19 and hand_only.hand.shape == (19, 11, 3)
    assert np.array_equal(hand_only.hand, full.hand, equal_nan=True)
    assert np.array_equal(hand_only.status, full.status)
    assert np.array_equal(hand_only.ep_start_step, full.ep_start_step)
    for name in FRAME_OUTPUTS:
        if name != "hand":
            skipped, kept = getattr(hand_only, name), getattr(full, name)
            assert skipped.shape == (19, 0, *kept.shape[2:]), name
    energy_and_q = simulate(batch, outputs=["energy", "q"], **run)
    assert np.array_equal(energy_and_q.energy, full.energy, equal_nan=True)
    assert np.array_equal(energy_and_q.q, full.q, equal_nan=True)
    assert energy_and_q.hand.shape == (19, 0, 3) and energy_and_q.qd.shape == (19, 0, 3)
    qd_only = simulate(batch, outputs="qd", **run)  # qd without the energy: no rest lengths
    assert np.array_equal(qd_only.qd, full.qd, equal_nan=True)


def test_unknown_model_name():
    from warp_ep.errors import ModelError

    with pytest.raises(ModelError, match="octopus"):
        get_model("octopus")
