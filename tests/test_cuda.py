"""CUDA path: run on the GPU machine with `pytest -m cuda`; CI (CPU-only) skips these."""

import numpy as np
import pytest

pytestmark = pytest.mark.cuda


@pytest.fixture(scope="module", autouse=True)
def need_cuda():
    import warp as wp

    wp.init()
    if wp.get_cuda_device_count() == 0:
        pytest.skip("no CUDA device")


def test_cuda_matches_cpu_float32():
    from test_batch import random_batch
    from warp_ep.batch import simulate

    batch = random_batch(2048, seed=9)
    cpu = simulate(batch, duration=1.0, record_every=50, device="cpu")
    gpu = simulate(batch, duration=1.0, record_every=50, device="cuda")
    assert np.array_equal(cpu.status, gpu.status)
    ok = cpu.status != 2
    assert np.abs(cpu.q[ok] - gpu.q[ok]).max() < 1e-3


def test_cuda_float64_matches_cpu_float64():
    from test_batch import random_batch
    from warp_ep.batch import simulate

    batch = random_batch(256, seed=4)
    cpu = simulate(batch, duration=1.0, record_every=50, device="cpu", precision="float64",
                   integrator="rk4")
    gpu = simulate(batch, duration=1.0, record_every=50, device="cuda", precision="float64",
                   integrator="rk4")
    assert np.abs(cpu.q - gpu.q).max() < 1e-9


def test_cuda_planning_matches_cpu():
    from warp_ep import plan
    from warp_ep.models import get_model

    arm = get_model("arm3")
    targets = np.column_stack([np.linspace(0.3, 0.55, 64), np.linspace(-0.4, 0.1, 64)])
    cpu = plan.minimum_energy_posture(arm, targets, device="cpu")
    gpu = plan.minimum_energy_posture(arm, targets, device="cuda")
    assert np.abs(cpu.q - gpu.q).max() < 1e-6
    assert np.array_equal(cpu.reachable, gpu.reachable)


def test_cuda_divergence_is_isolated():
    from test_batch import random_batch
    from warp_ep.batch import simulate

    batch = random_batch(64, seed=2)
    bad = batch.select(slice(None))
    bad.stiffness = bad.stiffness.copy()
    bad.stiffness[5] = 1e9
    clean = simulate(batch, duration=0.5, record_every=10, device="cuda")
    mixed = simulate(bad, duration=0.5, record_every=10, device="cuda")
    assert mixed.status[5] == 2
    others = np.arange(64) != 5
    assert np.array_equal(mixed.q[others], clean.q[others])
