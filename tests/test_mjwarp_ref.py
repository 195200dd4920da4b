"""MuJoCo Warp (the GPU peer of `warp-ep bench --vs-mujoco`) runs the same exported model as
mujoco.rollout: on the CPU device its states match rollout's to float32 tolerance. Slow: MuJoCo
Warp compiles ~100 Warp kernels on first use."""

import numpy as np
import pytest

from warp_ep import mujoco_ref
from warp_ep.errors import InputError
from warp_ep.models import get_model

mjw = pytest.importorskip("mujoco_warp")
pytestmark = pytest.mark.slow


@pytest.mark.parametrize("name, ground", [("arm3", False), ("humanoid-walk", True)])
def test_mujoco_warp_matches_rollout_on_the_exported_model(name, ground):
    from warp_ep import mjwarp_ref

    model = get_model(name)
    steps = 50
    m, d, mj_model = mjwarp_ref.make_worlds(model, 3, ground=ground, device="cpu")
    for _ in range(steps):
        mjw.step(m, d)
    q_warp = mjwarp_ref.joint_positions(model, mj_model, d)
    q0, qd0 = mujoco_ref.initial_states(model, 3, seed=0)
    q_rollout, _ = mujoco_ref.rollout_states(model, q0, qd0, steps, integrator="Euler",
                                             ground=ground)
    moved = np.abs(q_rollout[:, -1] - q0).max()
    assert moved > 1e-3  # the comparison is not of two resting states
    np.testing.assert_allclose(q_warp, q_rollout[:, -1], atol=5e-5)


def test_mujoco_warp_benchmark_counts_instance_steps_and_checks_input():
    from warp_ep import mjwarp_ref

    model = get_model("arm3")
    rate = mjwarp_ref.mjwarp_benchmark(model, 2, 5, repeats=1, device="cpu")
    assert np.isfinite(rate) and rate > 0
    with pytest.raises(InputError, match="batch"):
        mjwarp_ref.make_worlds(model, 0, device="cpu")
    with pytest.raises(InputError, match="steps"):
        mjwarp_ref.mjwarp_benchmark(model, 2, 0, device="cpu")
