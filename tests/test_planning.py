"""Planning (paper Eq. 1-3): Torres-Zipser gradient, energy minimisation, via points."""

import numpy as np
import pytest

from warp_ep import plan
from warp_ep.errors import InputError
from warp_ep.models import get_model, kinematics

ARM = get_model("arm3")
TARGETS = np.array([[0.45, -0.2], [0.3, 0.1], [0.5, 0.3], [0.35, -0.4], [0.6, -0.05]])


def test_torres_zipser_reaches_and_records_its_path():
    result = plan.torres_zipser(ARM, TARGETS, tol=1e-4)
    assert np.all(result.residual < 1e-4)
    hand = result.hand_path(ARM)
    start = kinematics.end_effector(ARM, ARM.q_initial)
    np.testing.assert_allclose(hand[:, 0], np.broadcast_to(start, hand[:, 0].shape), atol=1e-12)
    final = kinematics.end_effector(ARM, result.q)
    np.testing.assert_allclose(final[:, [0, 2]], TARGETS, atol=1e-4)
    # the distance to the target never grows along the recorded path
    dist = np.linalg.norm(hand - result.targets[:, None, :], axis=-1)
    assert np.all(np.diff(dist, axis=1) <= 1e-12)


def test_energy_minimum_hits_target_below_gradient_energy():
    tz = plan.torres_zipser(ARM, TARGETS)
    em = plan.minimum_energy_posture(ARM, TARGETS)
    assert np.all(em.residual < 1e-3)
    hand = kinematics.end_effector(ARM, em.q)
    np.testing.assert_allclose(hand[:, [0, 2]], TARGETS, atol=1e-3)
    assert np.all(em.potential < tz.potential)
    assert np.all(em.q >= ARM.joint_lower - 1e-12) and np.all(em.q <= ARM.joint_upper + 1e-12)
    np.testing.assert_allclose(em.potential, kinematics.potential_energy(ARM, em.q), rtol=1e-9)


def test_energy_minimum_is_the_same_from_several_starts():
    rng = np.random.default_rng(7)
    reference = plan.minimum_energy_posture(ARM, TARGETS).q
    for _ in range(3):
        start = np.clip(ARM.q_initial + rng.uniform(-0.4, 0.4, size=(len(TARGETS), 3)),
                        ARM.joint_lower, ARM.joint_upper)
        q = plan.minimum_energy_posture(ARM, TARGETS, start).q
        assert np.abs(q - reference).max() < 1e-4


def test_energy_minimum_is_a_constrained_minimum():
    """No feasible neighbour on the target (found by projecting perturbations) has less energy."""
    em = plan.minimum_energy_posture(ARM, TARGETS[:1])
    q_star = em.q[0]
    for delta in np.linspace(-0.05, 0.05, 11):
        start = q_star + np.array([delta, 0.0, 0.0])
        projected = plan.torres_zipser(ARM, TARGETS[:1], start, tol=1e-7).q[0]
        if np.linalg.norm(kinematics.end_effector(ARM, projected)[[0, 2]] - TARGETS[0]) < 1e-6:
            assert kinematics.potential_energy(ARM, projected) >= em.potential[0] - 1e-7


def test_unreachable_targets_are_reported_not_clamped():
    targets = np.array([[0.45, -0.2], [1.5, 0.0], [0.2, -0.5]])  # ok, too far, outside limits
    em = plan.minimum_energy_posture(ARM, targets)
    assert em.reachable.tolist() == [True, False, False]
    assert em.residual[1] > 0.5
    assert em.residual[2] > 0.01


def test_bad_targets_name_the_field():
    with pytest.raises(InputError, match=r"targets\[1, 0\]"):
        plan.minimum_energy_posture(ARM, np.array([[0.4, 0.0], [np.nan, 0.1]]))
    with pytest.raises(InputError, match="targets"):
        plan.minimum_energy_posture(ARM, np.zeros((2, 4)))


def test_via_point_clears_the_desk():
    start = kinematics.end_effector(ARM, ARM.q_initial)[None]
    desk = plan.Box(center=(0.55, 0.0, -0.25), size=(0.3, 1.0, 0.04))
    target = np.array([[0.55, 0.0, -0.18]])  # just above the desk top, hand starts below it
    via, needs = plan.choose_via_point(start, target, desk, clearance=0.05)
    assert needs[0]
    lo = np.asarray(desk.center) - np.asarray(desk.size) / 2
    hi = np.asarray(desk.center) + np.asarray(desk.size) / 2
    assert not plan._segment_hits_box(start, via, lo, hi)[0]
    assert not plan._segment_hits_box(via, target, lo, hi)[0]
    assert plan._segment_hits_box(start, target, lo, hi)[0]
    schedule = plan.plan_reach(ARM, target, obstacle=desk)
    assert schedule.n_eps.tolist() == [2]
    assert schedule.reachable.all()
    hand = kinematics.end_effector(ARM, schedule.ep_q[0])
    np.testing.assert_allclose(hand, schedule.ep_points[0], atol=1e-3)
