"""The block-per-instance kernels (kernels/block_step.py: a lane per body; kernels/warp_step.py:
a warp per instance, state in shared memory) against the thread-per-instance one.

On the CPU Warp runs a block's lanes as cooperative fibers, so these run the same kernel source
as CUDA, barriers included; the `-m cuda` test repeats the parity check on the GPU.
"""

import numpy as np
import pytest

from warp_ep.batch import Batch, Ground, simulate
from warp_ep.bench import bench_batch
from warp_ep.errors import InputError
from warp_ep.gpu_block import simulate_block, tree_levels
from warp_ep.models import get_model

HUMANOID = get_model("humanoid")


def final_q(traj):
    return traj.q[:, -1]


def two_ep_batch(model, n, seed=3):
    rng = np.random.default_rng(seed)
    ep = rng.uniform(model.joint_lower, model.joint_upper, size=(n, 2, model.n_dof))
    ep = model.q_initial + 0.3 * (ep - model.q_initial)
    return Batch.build(model, ep, ramp_steps=150, switch_tol=0.3)


def test_tree_levels_of_the_humanoid():
    depth, child_start, child_list = tree_levels(HUMANOID.parent)
    parent = np.asarray(HUMANOID.parent)
    for b in range(HUMANOID.n_dof):
        assert depth[b] == (0 if parent[b] < 0 else depth[parent[b]] + 1)
        children = child_list[child_start[b]:child_start[b + 1]]
        assert list(children) == sorted(np.flatnonzero(parent == b), reverse=True)
    assert depth.max() == 9  # root, then up to the fingertips
    assert child_start[-1] == np.sum(parent >= 0)


KERNELS = ["block", "warp"]


@pytest.mark.parametrize("kernel", KERNELS)
def test_block_matches_thread_kernel_humanoid_float32(kernel):
    """Same physics in float32: the two kernels differ only in the order f_ext is summed, so
    after 1 s they agree far inside float32's own distance from float64."""
    batch = bench_batch(HUMANOID, 8)
    block = simulate_block(batch, duration=1.0, device="cpu", kernel=kernel)
    thread = simulate(batch, duration=1.0, record_every=1000, device="cpu")
    exact = simulate(batch, duration=1.0, record_every=1000, device="cpu", precision="float64")
    assert np.all(block.status == thread.status)
    moved = np.abs(final_q(thread) - batch.q_initial).max()
    assert moved > 0.5  # the springs really moved the body
    float32_error = np.abs(final_q(thread) - final_q(exact)).max()
    gap = np.abs(block.q - final_q(thread)).max()
    assert gap < 2e-5 and gap < 3 * float32_error, (gap, float32_error)
    # the light finger joints are stiff: float32 qd itself is ~1e-3 rad/s from float64 there
    qd_float32_error = np.abs(thread.qd[:, -1] - exact.qd[:, -1]).max()
    assert np.abs(block.qd - thread.qd[:, -1]).max() < 3 * qd_float32_error


@pytest.mark.parametrize("kernel", KERNELS)
def test_block_switches_eps_at_the_same_steps(kernel):
    batch = two_ep_batch(HUMANOID, 6)
    block = simulate_block(batch, duration=1.0, device="cpu", kernel=kernel)
    thread = simulate(batch, duration=1.0, record_every=1000, device="cpu")
    assert np.all(thread.ep_start_step[:, 1] > 0)  # every instance reached its second EP
    assert np.array_equal(block.ep_start_step, thread.ep_start_step)
    assert np.array_equal(block.ep_index, np.ones(6))
    assert np.abs(block.q - final_q(thread)).max() < 2e-5


@pytest.mark.parametrize("kernel", KERNELS)
def test_block_matches_thread_kernel_arm3(kernel):
    arm = get_model("arm3")
    batch = two_ep_batch(arm, 5, seed=1)
    block = simulate_block(batch, duration=0.5, device="cpu", kernel=kernel)
    thread = simulate(batch, duration=0.5, record_every=500, device="cpu")
    assert np.array_equal(block.ep_start_step, thread.ep_start_step)
    assert np.abs(block.q - final_q(thread)).max() < 2e-5


@pytest.mark.parametrize("kernel", KERNELS)
def test_one_diverging_instance_leaves_the_others_alone(kernel):
    batch = bench_batch(HUMANOID, 4)
    clean = simulate_block(batch, duration=0.3, device="cpu", kernel=kernel)
    bad = batch.select(slice(None))
    bad.stiffness = bad.stiffness.copy()
    bad.stiffness[2] = 1e9
    mixed = simulate_block(bad, duration=0.3, device="cpu", kernel=kernel)
    thread = simulate(bad, duration=0.3, record_every=300, device="cpu")
    assert mixed.status[2] == 2 and thread.status[2] == 2
    others = np.arange(4) != 2
    assert np.array_equal(mixed.q[others], clean.q[others])
    assert np.all(mixed.status[others] == clean.status[others])


@pytest.mark.parametrize("kwargs, field", [
    ({"ground": Ground()}, "ground"),
    ({"integrator": "rk4"}, "integrator"),
    ({"block_dim": 16}, "block_dim"),
    ({"block_dim": 48}, "block_dim"),
    ({"kernel": "tile"}, "kernel"),
    ({"min_blocks": -1}, "min_blocks"),
])
def test_refuses_what_it_does_not_cover(kwargs, field):
    batch = bench_batch(HUMANOID, 2)
    with pytest.raises(InputError) as err:
        simulate_block(batch, duration=0.01, device="cpu", **kwargs)
    assert err.value.field == field


def test_refuses_floating_base_and_joint_springs():
    walk = get_model("humanoid-walk")
    with pytest.raises(InputError, match="fixed-base"):
        simulate_block(bench_batch(walk, 2), duration=0.01, device="cpu")
    batch = bench_batch(HUMANOID, 2)
    batch.spring_mode = "joint"
    with pytest.raises(InputError) as err:
        simulate_block(batch, duration=0.01, device="cpu")
    assert err.value.field == "spring_mode"


@pytest.mark.cuda
@pytest.mark.parametrize("kernel", KERNELS)
def test_cuda_block_matches_cuda_thread_kernel(kernel):
    import warp as wp

    wp.init()
    if wp.get_cuda_device_count() == 0:
        pytest.skip("no CUDA device")
    batch = bench_batch(HUMANOID, 2048)
    block = simulate_block(batch, duration=1.0, device="cuda", kernel=kernel)
    thread = simulate(batch, duration=1.0, record_every=1000, device="cuda")
    cpu = simulate(batch, duration=1.0, record_every=1000, device="cpu")
    assert np.array_equal(block.status, thread.status)
    gap = np.abs(block.q - final_q(thread)).max()
    cpu_gap = np.abs(final_q(cpu) - final_q(thread)).max()
    assert gap < 1e-4, (gap, cpu_gap)
