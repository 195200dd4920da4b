"""The floating origin of the planar base (recentre in kernels/simd_step.py): the time step keeps the forward
slide within a span of the origin, so a float32 walker does not lose its precision far out."""

import numpy as np
import pytest

import warp_ep.batch as batch_module
from warp_ep.batch import Batch, floating_origin_slide, simulate
from warp_ep.models import get_model
from warp_ep.walk import run_walk


def test_only_a_springless_horizontal_world_slide_floats():
    walker = get_model("humanoid-walk")
    assert floating_origin_slide(walker) == walker.dof_index("base_x")
    assert floating_origin_slide(get_model("humanoid")) == -1  # fixed base: none
    assert floating_origin_slide(get_model("arm3")) == -1
    assert floating_origin_slide(get_model("hand-grasp")) == -1  # its slides have springs


def _flying_humanoid(precision):
    """The planar humanoid thrown forward at 3 m/s, no ground: 3 m in 1 s, three shifts."""
    model = get_model("humanoid-walk")
    q0 = np.tile(model.q_initial, (2, 1))
    q0[:, model.dof_index("base_z")] = 1.0
    qd0 = np.zeros_like(q0)
    qd0[:, model.dof_index("base_x")] = [3.0, -2.5]  # one forward, one backward
    qd0[:, model.dof_index("pelvis")] = 0.5
    ep = np.tile(model.q_initial, (2, 1))
    ep[:, model.dof_index("r_hip")] = 0.4
    b = Batch.build(model, ep, q_initial=q0, qd_initial=qd0, ramp_steps=300)
    return simulate(b, duration=1.0, dt=5e-4, record_every=20, precision=precision)


def test_the_floating_origin_does_not_change_the_motion(monkeypatch):
    moved = _flying_humanoid("float64")
    x = moved.q[:, :, 0]
    assert x[0, -1] > 2.9 and x[1, -1] < -2.4  # the slide is recorded with the origin added
    monkeypatch.setattr(batch_module, "RECENTRE_SPAN", 1e9)  # never moves
    fixed = _flying_humanoid("float64")
    np.testing.assert_allclose(moved.q, fixed.q, atol=1e-9)
    np.testing.assert_allclose(moved.hand, fixed.hand, atol=1e-9)
    np.testing.assert_allclose(moved.energy, fixed.energy, rtol=1e-9)


def test_a_float32_walker_keeps_walking_far_from_the_origin():
    """Before the floating origin, every float32 walker diverged about 27-30 m out."""
    run = run_walk({}, duration=45.0, dt=5e-4, record_every=20)
    s = {k: float(np.asarray(v, dtype=float)[0]) for k, v in run.scores.items()}
    assert run.trajectory.status[0] == 0  # still walking
    assert np.nanmax(run.trajectory.q[0, :, 0]) > 35.0
    assert s["steps"] >= 85
    assert 0.8 <= s["speed"] <= 1.6
    assert s["joint_rmse"] < 10.0
