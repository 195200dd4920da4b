"""The link-frame ABA of the one-lane time step (kernels/simd_link.py) is the same dynamics as
the world-frame lane ABA and the scalar reference: its spatial transform, accelerations,
trajectories, divergence handling, and which models take it (warp_ep/simd.py)."""

import numpy as np
import pytest
import warp as wp

import warp_ep.simd as simd_module
from warp_ep.batch import DIVERGED, Batch, Ground, forward_dynamics, simulate
from warp_ep.bench import bench_batch
from warp_ep.kernels import get_simd_kernels
from warp_ep.models import get_model
from warp_ep.simd import forward_dynamics_simd, uses_link_frame
from warp_ep.simulator import forced_layout

from test_simd import _arm_with_an_antagonist, random_states

HUMANOID = get_model("humanoid")
ARM = get_model("arm3")
WALKER = get_model("humanoid-walk")
K1 = get_simd_kernels(1)
L1 = K1.lanes


@wp.kernel(module="test_simd_link")
def _to_parent_kernel(rot: wp.array(dtype=L1.lane33), offset: wp.array(dtype=L1.lane3),
                      inertia: wp.array(dtype=L1.lane_inertia),
                      out: wp.array(dtype=L1.lane_inertia)):
    i = wp.tid()
    out[i] = K1.simd.link.inertia_to_parent(rot[i], offset[i], inertia[i])


def _full_inertia(entries):
    """The 6x6 matrix of a lane_inertia's 21 entries (kernels/lanes.py: A, B row-major, M)."""
    def sym(e):
        xx, yy, zz, xy, xz, yz = e
        return np.array([[xx, xy, xz], [xy, yy, yz], [xz, yz, zz]])

    return np.block([[sym(entries[0:6]), entries[6:15].reshape(3, 3)],
                     [entries[6:15].reshape(3, 3).T, sym(entries[15:21])]])


def _skew(r):
    return np.array([[0.0, -r[2], r[1]], [r[2], 0.0, -r[0]], [-r[1], r[0], 0.0]])


def test_inertia_to_parent_is_the_spatial_force_transform():
    """X^T I X with X = [[E, 0], [-E [r]x, E]], E = R^T (Featherstone's motion transform from
    the parent's frame to the child's), for random rotations, offsets and articulated
    inertias (symmetric, not of rigid-body form)."""
    rng = np.random.default_rng(0)
    n = 16
    rots, offsets, inertias, expected = [], [], [], []
    for _ in range(n):
        rot, _ = np.linalg.qr(rng.standard_normal((3, 3)))
        rot *= np.sign(np.linalg.det(rot))
        offset = rng.uniform(-0.5, 0.5, 3)
        root = rng.standard_normal((6, 6))
        full = root @ root.T + np.eye(6)
        entries = np.concatenate([full[[0, 1, 2, 0, 0, 1], [0, 1, 2, 1, 2, 2]],
                                  full[0:3, 3:6].ravel(),
                                  full[[3, 4, 5, 3, 3, 4], [3, 4, 5, 4, 5, 5]]])
        assert np.allclose(_full_inertia(entries), full)
        E = rot.T
        X = np.block([[E, np.zeros((3, 3))], [-E @ _skew(offset), E]])
        rots.append(rot.ravel())
        offsets.append(offset)
        inertias.append(entries)
        expected.append(X.T @ full @ X)
    args = [wp.array(np.array(a, np.float32)[..., None], dtype=t)
            for a, t in ((rots, L1.lane33), (offsets, L1.lane3), (inertias, L1.lane_inertia))]
    out = wp.zeros(n, dtype=L1.lane_inertia)
    wp.launch(_to_parent_kernel, n, [*args, out])
    for got, want in zip(out.numpy()[..., 0], expected):
        assert np.abs(_full_inertia(got) - want).max() < 2e-5 * np.abs(want).max()


@pytest.mark.parametrize("model, spring_mode", [(HUMANOID, "muscle"), (ARM, "muscle"),
                                                (ARM, "joint"), (WALKER, "muscle")])
def test_link_frame_accelerations_match_the_float64_aba(model, spring_mode):
    """qdd of random states: the link-frame kernel within the float32 scalar ABA's error of the
    float64 ABA (for the humanoid it is more accurate than the world-frame kernels, whose
    inertias about the world origin lose digits). The walker off the ground (its planar base:
    two prismatic slides and a hinge) holds the prismatic joints to it."""
    if model is WALKER:
        assert (np.asarray(model.joint_type) == 1).sum() == 2
    q, qd, rest, K, B = random_states(model, 13, seed=2)
    if spring_mode == "joint":
        rest = q[:, model.spring_dof] + 0.1
    ref = forward_dynamics(model, q, qd, rest, K, B, spring_mode=spring_mode,
                           precision="float64")
    scalar32 = forward_dynamics(model, q, qd, rest, K, B, spring_mode=spring_mode,
                                precision="float32")
    link = forward_dynamics_simd(model, q, qd, rest, K, B, spring_mode=spring_mode, width=1,
                                 link_frame=True)
    world = forward_dynamics_simd(model, q, qd, rest, K, B, spring_mode=spring_mode, width=1,
                                  link_frame=False)
    scale = np.abs(ref).max()
    assert scale > 10.0
    assert np.abs(link - ref).max() <= 4 * np.abs(scalar32 - ref).max() + 1e-5 * scale
    assert np.abs(link - ref).max() < 2e-5 * scale
    assert not np.array_equal(link, world)  # really the other kernel
    if model is HUMANOID:
        assert np.abs(link - ref).max() < np.abs(world - ref).max()


def test_which_models_take_the_link_frame():
    """Only where nothing reads a world pose during the step: no ground, fall test or walking
    rule, every muscle spring joining a body to its parent (joint springs always)."""
    arm2 = _arm_with_an_antagonist()  # a second muscle on one joint: applied outside the pass
    assert uses_link_frame(HUMANOID, "muscle") and uses_link_frame(ARM, "muscle")
    assert not uses_link_frame(HUMANOID, "muscle", ground=Ground())
    assert not uses_link_frame(HUMANOID, "muscle", fall_body="pelvis_tilt")
    assert not uses_link_frame(arm2, "muscle")
    assert uses_link_frame(arm2, "joint")
    q, qd, rest, K, B = random_states(arm2, 5, seed=1)
    assert np.array_equal(forward_dynamics_simd(arm2, q, qd, rest, K, B, width=1),
                          forward_dynamics_simd(arm2, q, qd, rest, K, B, width=1,
                                                link_frame=False))


def test_link_frame_trajectory_matches_the_world_frame_paths(monkeypatch):
    """The bench start (random EPs, ramping springs), 13 humanoids over 1 s in the GPU's width
    and layout (one lane, group axis innermost) on the link-frame kernel: q and qd against the
    float64 lane, hand, energy and statuses against the CPU's 8 float32 lanes in the world
    frame (the bounds of the width-8 kernel's test, tests/test_simd.py)."""
    batch = bench_batch(HUMANOID, 13, seed=3)
    ref64 = simulate(batch, duration=1.0, record_every=50, precision="float64")
    ref32 = simulate(batch, duration=1.0, record_every=50)
    monkeypatch.setattr(simd_module, "DEFAULT_WIDTH", 1)
    monkeypatch.setattr(K1, "step_world", None)  # must not be reached
    with forced_layout("body-major"):
        fast = simulate(batch, duration=1.0, record_every=50)
    assert np.abs(ref64.q[:, -1] - ref64.q[:, 0]).max() > 0.5
    assert np.isfinite(fast.q).all()
    assert np.abs(fast.q - ref64.q).max() < 2e-4
    assert np.abs(fast.qd - ref64.qd).max() < 2e-2
    assert np.abs(fast.hand - ref32.hand).max() < 1e-4
    assert np.abs(fast.energy - ref32.energy).max() < 1e-5 * np.abs(ref32.energy).max()
    assert np.array_equal(fast.status, ref32.status)
    assert np.array_equal(fast.ep_start_step, ref32.ep_start_step)


def test_a_diverging_instance_stops_alone_on_the_link_frame(monkeypatch):
    """Instance 3 (stiffness 1e9 N/m) diverges on the link-frame kernel: flagged, its later
    frames NaN, the others bitwise those of the batch without it."""
    N = 9
    batch = bench_batch(ARM, N, seed=1)
    K = batch.stiffness.copy()
    K[3] = 1e9
    bad = Batch.build(ARM, batch.ep_q, stiffness=K, ramp_steps=batch.ramp_steps)
    others = np.r_[0:3, 4:N]
    monkeypatch.setattr(simd_module, "DEFAULT_WIDTH", 1)
    monkeypatch.setattr(K1, "step_world", None)
    with forced_layout("body-major"):
        run_bad = simulate(bad, duration=0.3, record_every=5)
        run_good = simulate(bad.select(others), duration=0.3, record_every=5)
    assert run_bad.status[3] == DIVERGED
    assert (run_bad.status[others] != DIVERGED).all()
    assert np.isnan(run_bad.q[3, -1]).all() and np.isfinite(run_bad.q[3, 0]).all()
    for name in ("q", "qd", "hand", "energy"):
        assert np.array_equal(getattr(run_bad, name)[others], getattr(run_good, name)), name
