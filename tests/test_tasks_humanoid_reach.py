"""Sweep task humanoid-reach: 3-D reaches of the 33-DOF humanoid, one plan per distinct target."""

import numpy as np

from warp_ep import tasks_humanoid_reach as task
from warp_ep.sweep import get_task


def test_humanoid_reach_task_plans_each_target_once_and_reaches(monkeypatch):
    import warp_ep.plan as plan

    calls = []
    real = plan.plan_reach

    def counting(model, targets, *a, **kw):
        calls.append(len(targets))
        return real(model, targets, *a, **kw)

    monkeypatch.setattr(plan, "plan_reach", counting)
    monkeypatch.setattr(task, "_PLANS", {})
    t = get_task("humanoid-reach")
    targets = np.array([[0.45, -0.15, 1.1], [0.40, -0.30, 1.0]])
    params = {name: np.array([spec.default] * 4) for name, spec in t.params.items()}
    params["target"] = targets[[0, 1, 0, 1]]
    params["K_scale"] = np.array([1.0, 1.0, 2.0, 2.0])
    params["duration"] = np.full(4, 1.5)
    out = task.run_humanoid_reach_task(params)
    assert calls == [2]  # 4 instances, 2 distinct targets
    assert out["hand_path"].shape == (4, task.PATH_SAMPLES, 3)
    assert (out["status"] != 2).all() and (out["reachable"] == 1).all()
    assert (out["final_error"] < 0.03).all()
    np.testing.assert_allclose(out["hand_path"][:, -1], params["target"], atol=0.03)
    # stiffer springs (instances 2, 3) track the ramp more closely: a higher peak speed
    assert out["peak_speed"][2:].mean() > out["peak_speed"][:2].mean()
    # the next shard of the same grid (same targets, other stiffnesses) reuses the plans
    params["K_scale"] = np.array([0.5, 0.5, 3.0, 3.0])
    again = task.run_humanoid_reach_task(params)
    assert calls == [2] and (again["reachable"] == 1).all()
    np.testing.assert_array_equal(again["plan_residual"], out["plan_residual"])
    params["target"] = targets[[1, 1, 1, 1]]  # other targets: planned
    task.run_humanoid_reach_task(params)
    assert calls == [2, 1]
