"""The "eulerdamp" integrator (semi-implicit Euler with the springs' damping linearly
implicit, kernels/simd_step.py): its accelerations (M + diag(armature) + h D)^-1 f against the
NumPy solve on every kernel route, its scratch, and the stability it buys at large damping.
MuJoCo parity: tests/test_mujoco_parity.py."""

import numpy as np
import pytest

import warp_ep.simd as simd_module
from warp_ep import plan
from warp_ep.batch import DIVERGED, Batch, forward_dynamics, simulate
from warp_ep.errors import InputError
from warp_ep.models import get_model
from warp_ep.simd import forward_dynamics_simd

from reference import coriolis, damping_diagonal, generalized_forces, mass_matrix
from test_armature import H, MODELS, ROUTES, reference_cases, with_armature
from test_simd import _arm_with_an_antagonist, random_states

ARM = get_model("arm3")
HUMANOID = get_model("humanoid")


@pytest.mark.parametrize("route", list(ROUTES))
@pytest.mark.parametrize("index", range(len(MODELS)), ids=[m.name for m in MODELS])
def test_eulerdamp_accelerations_solve_m_plus_h_d(index, route):
    """float64, every route: "eulerdamp" solves (M + diag(armature) + h diag(D)) qdd = f, D
    the springs' B (dl/dq_j)^2 at their joints (tests/reference.py, from point Jacobians), to
    1e-8 of the largest qdd, at h = 10 ms so that h D is not small against M. The antagonist
    arm has a second spring on one joint, which the one-lane tree pass leaves to
    apply_springs."""
    model, (q, qd, rest, K, B), explicit, implicit = reference_cases(index)
    if route == "lane1-link" and model.name == "arm3_biarticular":
        pytest.skip("two springs on one body: not a link-frame model (simd.uses_link_frame)")
    scale = np.abs(explicit).max()
    qdd = forward_dynamics_simd(model, q, qd, rest, K, B, precision="float64",
                                integrator="eulerdamp", dt=H, **ROUTES[route])
    assert np.abs(qdd - implicit).max() < 1e-8 * scale, route
    assert np.abs(implicit - explicit).max() > 1e-3 * scale  # the term is there to be found


@pytest.mark.parametrize("route", list(ROUTES))
def test_joint_springs_damping_is_implicit_with_coefficient_b(route):
    """Joint mode, tau = -K (q - q_r) - B qd: D at each joint is the sum of its springs' B."""
    model = with_armature(ARM, seed=3)
    q, qd, _rest, K, B = random_states(model, 5, seed=8)
    rest = q[:, model.spring_dof] + 0.1
    qdd = forward_dynamics_simd(model, q, qd, rest, K, B, spring_mode="joint", precision="float64",
                                integrator="eulerdamp", dt=H, **ROUTES[route])
    for i in range(len(q)):
        tau = generalized_forces(model, q[i], qd[i], rest[i], 0 * K[i], 0 * B[i])  # gravity
        np.add.at(tau, model.spring_dof, -K[i] * (q[i, model.spring_dof] - rest[i])
                  - B[i] * qd[i, model.spring_dof])
        D = damping_diagonal(model, q[i], B[i], spring_mode="joint")
        assert np.array_equal(D, B[i])  # (arm3: one spring a joint)
        M = mass_matrix(model, q[i]) + np.diag(model.joint_armature + H * D)
        expected = np.linalg.solve(M, tau - coriolis(model, q[i], qd[i]))
        np.testing.assert_allclose(qdd[i], expected, rtol=0, atol=1e-8 * np.abs(expected).max())


def test_float32_eulerdamp_follows_float64():
    model = with_armature(HUMANOID)
    q, qd, rest, K, B = random_states(model, 11, seed=9)
    a64 = forward_dynamics(model, q, qd, rest, K, B, integrator="eulerdamp", precision="float64")
    a32 = forward_dynamics(model, q, qd, rest, K, B, integrator="eulerdamp", precision="float32")
    assert np.abs(a32 - a64).max() < 5e-3 * np.abs(a64).max()


@pytest.mark.parametrize("width", [8, 1])
def test_eulerdamp_never_reads_scratch_it_did_not_write(width, monkeypatch):
    """test_simd's scratch check for the eulerdamp kernels (its damping sums included): NaN-
    filled scratch gives the zeroed scratch's trajectory and accelerations bit for bit."""
    monkeypatch.setattr(simd_module, "DEFAULT_WIDTH", width)
    model = with_armature(_arm_with_an_antagonist())
    ep_q = np.tile(model.q_initial + 0.2, (5, 1))
    batch = Batch.build(model, ep_q, stiffness=model.spring_stiffness,
                        damping=model.spring_damping, ramp_steps=100)
    q, qd, rest, K, B = random_states(model, 5, seed=4)
    runs, accelerations = [], []
    for fill in (0.0, float("nan")):
        monkeypatch.setattr(simd_module, "SCRATCH_FILL", fill)
        runs.append(simulate(batch, duration=0.2, integrator="eulerdamp", record_every=20))
        accelerations.append(forward_dynamics_simd(model, q, qd, rest, K, B, width=width,
                                                   integrator="eulerdamp"))
    assert (runs[0].status != DIVERGED).all()
    for field in ("q", "qd", "energy"):
        assert np.array_equal(getattr(runs[1], field), getattr(runs[0], field), equal_nan=True)
    assert np.isfinite(accelerations[0]).all()
    assert np.array_equal(accelerations[1], accelerations[0])


def test_bad_integrator_is_refused_naming_the_field():
    q, qd, rest, K, B = random_states(ARM, 1, seed=0)
    with pytest.raises(InputError, match="integrator"):
        forward_dynamics(ARM, q, qd, rest, K, B, integrator="implicit")


# ---- stability ----------------------------------------------------------------------------------
def test_eulerdamp_is_stable_where_explicit_damping_diverges():
    """arm3 at dt = 1 ms, 3 s reaches to one target over a grid of K (8 values, log-spaced
    1e3..1e5 N/m) x B (0 and 7 values log-spaced 5..5000 N s/m), all 64 in one batch.

    Measured (float32, 8 lanes): "eulerdamp" keeps every instance running with a peak |qd| of
    at most 4.4 rad/s (the slowest: large B); explicit "euler" diverges in 9 instances and
    spins 7 more at 200-840 rad/s, all at B >= 1581 N s/m (the light hand: h B r^2 / I
    past 2), and where B <= 500 it has the peak speeds of "eulerdamp" to within 0.04 rad/s."""
    K = np.geomspace(1e3, 1e5, 8)
    B = np.concatenate([[0.0], np.geomspace(5.0, 5000.0, 7)])
    KK, BB = (a.ravel() for a in np.meshgrid(K, B, indexing="ij"))
    ep = plan.minimum_energy_posture(ARM, np.array([[0.45, -0.2]])).q
    N = KK.size
    batch = Batch.build(ARM, np.repeat(ep, N, axis=0), stiffness=np.repeat(KK[:, None], 3, 1),
                        damping=np.repeat(BB[:, None], 3, 1), ramp_steps=600)
    peaks = {}
    for integrator in ("eulerdamp", "euler"):
        traj = simulate(batch, duration=3.0, dt=1e-3, integrator=integrator, record_every=1,
                        outputs=("qd",))
        peak = np.nanmax(np.abs(traj.qd), axis=(1, 2))
        peaks[integrator] = np.where(traj.status == DIVERGED, np.inf, peak)
    assert np.isfinite(peaks["eulerdamp"]).all()
    assert peaks["eulerdamp"].max() < 30.0, peaks["eulerdamp"].max()
    explicit_bad = peaks["euler"] >= 30.0
    assert explicit_bad.sum() >= 1
    assert BB[explicit_bad].min() > 500.0  # only at large damping
    small = BB <= 500.0
    assert np.abs(peaks["euler"][small] - peaks["eulerdamp"][small]).max() < 0.2
