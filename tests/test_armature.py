"""Joint armature (Model.joint_armature, kg m^2 or kg for a slide): the model field, and the
ABA's accelerations with it against the NumPy mass-matrix solve on every kernel route. MuJoCo
parity: tests/test_mujoco_parity.py."""

from dataclasses import replace
from functools import lru_cache

import numpy as np
import pytest

from warp_ep.errors import InputError, ModelError
from warp_ep.models import ModelBuilder, get_model
from warp_ep.models.mjcf import to_mjcf
from warp_ep.simd import forward_dynamics_simd

from reference import coriolis, damping_diagonal, generalized_forces, mass_matrix
from reference import random_tree_model
from test_simd import _arm_with_an_antagonist, random_states

ARM = get_model("arm3")
HUMANOID = get_model("humanoid")


def with_armature(model, seed=0):
    rng = np.random.default_rng(seed)
    return replace(model, joint_armature=rng.uniform(0.01, 0.05, model.n_dof))


# ---- the model field ----------------------------------------------------------------------------
def test_armature_defaults_to_zero_and_is_carried_everywhere():
    assert np.array_equal(ARM.joint_armature, np.zeros(3))
    assert not ARM.joint_armature.flags.writeable
    arm = replace(ARM, joint_armature=[0.01, 0.02, 0.03])
    assert arm.joint_armature.dtype == float and not arm.joint_armature.flags.writeable
    assert [j["armature"] for j in arm.summary()["joints"]] == [0.01, 0.02, 0.03]
    assert 'armature="0.02"' in to_mjcf(arm)
    b = ModelBuilder("one")
    b.add_body("link", -1, mass=1.0, inertia=(0.1, 0.1, 0.1), armature=0.25)
    assert b.build(end_effector=("link", (0, 0, 0))).joint_armature.tolist() == [0.25]


@pytest.mark.parametrize("armature", [[0.1, 0.2], [0.1, -0.1, 0.0], [0.1, np.nan, 0.0]])
def test_bad_armature_is_refused_naming_the_field(armature):
    with pytest.raises(InputError, match="joint_armature"):
        replace(ARM, joint_armature=armature)


def test_builder_refuses_a_negative_armature():
    b = ModelBuilder("one")
    with pytest.raises(ModelError, match="armature"):
        b.add_body("link", -1, mass=1.0, inertia=(0.1, 0.1, 0.1), armature=-1.0)


# ---- accelerations ------------------------------------------------------------------------------
#: the routes of the ABA: 8 lanes (CPU, world frame), one lane in the world frame (CUDA models
#: with ground), one lane in the link frame (CUDA models without)
ROUTES = {"lanes8": dict(width=8), "lane1-world": dict(width=1, link_frame=False),
          "lane1-link": dict(width=1, link_frame=True)}
MODELS = [with_armature(ARM), with_armature(HUMANOID), with_armature(random_tree_model(0)),
          with_armature(_arm_with_an_antagonist())]


H = 0.01  # s: a step long enough that h D is not small against M


@lru_cache(maxsize=None)
def reference_cases(index):
    """(model, states, qdd of "euler", qdd of "eulerdamp" at H) for MODELS[index] by the
    NumPy solve of (M + diag(armature) + h diag(D)) qdd = tau - C qd (tests/reference.py;
    each state's M and C formed once for both)."""
    model = MODELS[index]
    states = random_states(model, 5, seed=7)
    explicit, implicit = [], []
    for q, qd, rest, K, B in zip(*states):
        f = generalized_forces(model, q, qd, rest, K, B) - coriolis(model, q, qd)
        M = mass_matrix(model, q) + np.diag(model.joint_armature)
        explicit.append(np.linalg.solve(M, f))
        implicit.append(np.linalg.solve(M + H * np.diag(damping_diagonal(model, q, B)), f))
    return model, states, np.array(explicit), np.array(implicit)


@pytest.mark.parametrize("route", list(ROUTES))
@pytest.mark.parametrize("index", range(len(MODELS)), ids=[m.name for m in MODELS])
def test_accelerations_solve_the_mass_matrix_with_armature(index, route):
    """float64, every route: (M + diag(armature)) qdd = f (tests/reference.py) to 1e-8 of the
    largest qdd; without the armature far off."""
    model, (q, qd, rest, K, B), explicit, _implicit = reference_cases(index)
    if route == "lane1-link" and model.name == "arm3_biarticular":
        pytest.skip("two springs on one body: not a link-frame model (simd.uses_link_frame)")
    scale = np.abs(explicit).max()
    qdd = forward_dynamics_simd(model, q, qd, rest, K, B, precision="float64", **ROUTES[route])
    assert np.abs(qdd - explicit).max() < 1e-8 * scale, route
    bare = replace(model, joint_armature=np.zeros(model.n_dof))
    assert np.abs(forward_dynamics_simd(bare, q, qd, rest, K, B, precision="float64",
                                        **ROUTES[route]) - explicit).max() > 1e-3 * scale


def test_recorded_energy_counts_the_armature():
    """The recorded energy (kernels/simd_frames.py) of arm3 with armature, thrown without
    springs or gravity: 1/2 qd^T (M + diag(armature)) qd at the start (tests/reference.py's M;
    the armature's share is more than 0.1 % of it), conserved by RK4 to 1e-6 over 2 s."""
    from warp_ep.batch import Batch, simulate

    model = replace(with_armature(ARM, seed=5), gravity=np.zeros(3))
    rng = np.random.default_rng(1)
    q0 = model.q_initial + rng.uniform(-0.3, 0.3, size=(3, 3))
    qd0 = rng.normal(scale=3.0, size=(3, 3))
    batch = Batch.build(model, q0, q_initial=q0, qd_initial=qd0, stiffness=0.0, damping=0.0,
                        rest_mode="kinematic")
    traj = simulate(batch, duration=2.0, integrator="rk4", precision="float64",
                    record_every=100)
    for i in range(3):
        M = mass_matrix(model, q0[i]) + np.diag(model.joint_armature)
        assert traj.energy[i, 0] == pytest.approx(0.5 * qd0[i] @ M @ qd0[i], rel=1e-12)
        share = 0.5 * model.joint_armature @ qd0[i] ** 2
        assert share > 1e-3 * traj.energy[i, 0]
    drift = np.abs(traj.energy - traj.energy[:, :1]).max(axis=1) / traj.energy[:, 0]
    assert drift.max() < 1e-6, drift
