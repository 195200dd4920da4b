"""The ABA kernel against an independent Lagrangian mass-matrix solve (tests/reference.py)."""

import numpy as np
import pytest

from warp_ep.batch import forward_dynamics
from warp_ep.models import get_model

from reference import forward_dynamics as reference_dynamics
from reference import random_tree_model


#: the engine's shipped configurations (lane width by device and precision, warp_ep/simd.py)
#: and their tolerance against the float64 Lagrangian solve, relative to the largest qdd (the
#: humanoid's fingers at random postures and speeds reach 1e6 rad/s^2: a condition number of ~1e7)
PRECISION_TOLERANCE = {"float64": 1e-8, "float32": 5e-3}


@pytest.mark.parametrize("precision", list(PRECISION_TOLERANCE))
@pytest.mark.parametrize("model", [get_model("arm3"), get_model("humanoid"), random_tree_model(0),
                                   random_tree_model(1, n_bodies=9)], ids=lambda m: m.name)
def test_aba_matches_mass_matrix_solve(model, precision):
    """The engine's ABA (8 float32 lanes, or one float64 lane, per thread) against
    M(q) qdd = tau(q, qd) - C(q, qd) solved with NumPy's dense solver (tests/reference.py)."""
    rng = np.random.default_rng(42)
    M = 11  # not a multiple of the lane width: the padded lanes must not leak
    q = rng.uniform(-1.5, 1.5, size=(M, model.n_dof))
    qd = rng.normal(scale=2.0, size=(M, model.n_dof))
    rest = rng.uniform(0.05, 0.3, size=(M, model.n_springs))
    K = rng.uniform(0, 2000, size=(M, model.n_springs))
    B = rng.uniform(0, 50, size=(M, model.n_springs))
    qdd = forward_dynamics(model, q, qd, rest, K, B, precision=precision)
    assert qdd.dtype == np.dtype(precision)
    for i in range(M):
        expected = reference_dynamics(model, q[i], qd[i], rest[i], K[i], B[i])
        scale = max(1.0, np.abs(expected).max())
        np.testing.assert_allclose(qdd[i], expected, atol=PRECISION_TOLERANCE[precision] * scale,
                                   rtol=0)


def test_float32_agrees_with_float64():
    model = get_model("arm3")
    rng = np.random.default_rng(3)
    q = rng.uniform(-1, 1, size=(16, 3))
    qd = rng.normal(size=(16, 3))
    args = (q, qd, np.full((16, 3), 0.2), np.full((16, 3), 3000.0), np.full((16, 3), 100.0))
    a64 = forward_dynamics(model, *args, precision="float64")
    a32 = forward_dynamics(model, *args, precision="float32")
    np.testing.assert_allclose(a32, a64, rtol=1e-3, atol=1e-2)


def test_joint_springs_are_linear_torques():
    """Joint mode: tau = -K (q - q_r) - B qd on top of gravity-free rigid-body dynamics."""
    from dataclasses import replace

    model = replace(get_model("arm3"), gravity=np.zeros(3))
    q = np.array([[0.3, 0.5, 0.1]])
    K, B = np.array([10.0, 20.0, 5.0]), np.array([1.0, 2.0, 0.5])
    qd = np.array([[0.2, -0.1, 0.4]])
    rest = np.array([[0.1, 0.2, 0.3]])
    qdd = forward_dynamics(model, q, qd, rest, K, B, spring_mode="joint")
    # zero velocity and rest = q gives no acceleration at all
    still = forward_dynamics(model, q, 0 * qd, q, K, B, spring_mode="joint")
    assert np.abs(still).max() < 1e-12
    from reference import mass_matrix, coriolis

    tau = -K * (q[0] - rest[0]) - B * qd[0]
    expected = np.linalg.solve(mass_matrix(model, q[0]), tau - coriolis(model, q[0], qd[0]))
    np.testing.assert_allclose(qdd[0], expected, atol=1e-8)


def test_child_flags_drive_the_fused_pass():
    """The ABA's leaves-to-root pass lets a parent's first-reached (highest-numbered) child write
    its sums, so the flags must name exactly one such child per parent."""
    from warp_ep.simulator import child_flags

    has_children, first_child = child_flags([-1, 0, 1, 1, 0, 4, -1])
    assert has_children.tolist() == [1, 1, 0, 0, 1, 0, 0]
    assert first_child.tolist() == [0, 0, 0, 1, 1, 1, 0]
    with pytest.raises(ValueError):
        child_flags([-1, 2, 0])


@pytest.mark.parametrize("name", ["arm3", "humanoid", "humanoid-walk"])
def test_generalized_gravity_is_minus_the_potential_energy_gradient(name):
    """statics.gravity_force (behind the "hold" rest lengths and the planner's gradient) against
    G = -dPE/dq by central differences of models.kinematics.potential_energy (float64)."""
    from warp_ep import simulator as sim
    from warp_ep.models.kinematics import potential_energy

    model = get_model(name)
    rng = np.random.default_rng(3)
    q = rng.uniform(model.joint_lower, model.joint_upper, size=(5, model.n_dof))
    gravity = sim.postures_kernel_call(model, "generalized_gravity", q, device="cpu",
                                       precision="float64",
                                       out_shape=lambda rows: (rows, model.n_dof))
    h = 1e-6
    numeric = np.empty_like(q)
    for j in range(model.n_dof):
        step = np.zeros(model.n_dof)
        step[j] = h
        above, below = potential_energy(model, q + step), potential_energy(model, q - step)
        numeric[:, j] = -(above - below) / (2 * h)
    assert np.abs(numeric).max() > 10.0  # a loaded posture, not a trivial comparison
    np.testing.assert_allclose(gravity, numeric, atol=1e-6 * np.abs(numeric).max())
