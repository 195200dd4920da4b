"""Grasping (paper §III-C) with the hand on a moving wrist base: reach, close with the finger
EPs inside the cylinder, lift >= 10 cm, hold >= 1 s without slipping, release and drop; the
grip force rises with the finger stiffness K."""

import numpy as np
import pytest

from warp_ep.errors import InputError
from warp_ep.grasp import (capsule_cylinder_distance, finger_closure, grasp_pose, plan_grasp,
                           run_grasp)
from warp_ep.models import get_model, kinematics


@pytest.fixture(scope="module")
def model():
    return get_model("hand-grasp")


def test_grasp_lifts_holds_and_releases_a_cylinder(model):
    run = run_grasp({"mass": [0.3, 0.5]}, model=model)
    s = run.scores
    assert (run.trajectory.status != 2).all()
    assert (s["lift_height"] >= 0.10).all(), s["lift_height"]
    assert (s["held_time"] >= 1.0).all(), s["held_time"]
    assert (s["slip"] < 0.005).all(), s["slip"]  # no creep while held
    assert (s["hand_shift"] < 0.02).all(), s["hand_shift"]  # gives a little under the load
    assert (s["dropped"] == 1).all()
    assert (s["success"] == 1).all()
    # held in the air by friction alone: no table force while lifted, grip well above m g / mu
    t, ps = run.trajectory.t, run.plan.phase_start
    hold = (t >= ps["hold"]) & (t < ps["release"])
    assert np.nanmax(run.trajectory.table_force[:, hold]) == 0.0
    assert (s["hold_grip"] > np.array([0.3, 0.5]) * 9.81).all()
    # while it hangs still in the hand, the hand's contact forces carry exactly its weight
    # (friction, the tangential part, does it: the normal forces point sideways)
    still = hold & (t >= ps["hold"] + 0.5)
    hand = run.trajectory.hand_force[:, still].mean(axis=1)
    np.testing.assert_allclose(hand[:, 2], np.array([0.3, 0.5]) * 9.81, rtol=0.01)
    assert np.abs(hand[:, :2]).max() < 0.05
    # after the release it is back on the table (tipped over, maybe still rocking), which on
    # average carries its weight
    last = t >= t[-1] - 0.3
    np.testing.assert_allclose(run.trajectory.table_force[:, last].mean(axis=1),
                               [0.3 * 9.81, 0.5 * 9.81], rtol=0.15)


def test_peak_grip_force_rises_with_finger_stiffness(model):
    K = [2.0, 4.0, 8.0, 16.0]
    run = run_grasp({"finger_k_scale": K}, model=model, duration=1.3)  # reach and close
    peak = run.scores["peak_grip"]
    assert np.all(np.diff(peak) > 0), dict(zip(K, peak.round(2)))
    assert peak[-1] > 2 * peak[0]


def test_finger_eps_lie_inside_the_object_by_the_depth(model):
    """With depth 0 the closing EP puts each touching phalanx on the surface; with depth d
    it is pressed about d into it."""
    R, H = 0.02, 0.12
    wrist = grasp_pose(model, R, H, 0.005, 0.02)
    q = model.q_initial.copy()
    q[:3] = wrist
    centre = np.array([0.0, 0.0, 0.06])
    names = [n for n in model.body_names if n.split("_")[0] in ("index", "middle", "ring")]
    for depth in (0.0, 0.004):
        closed = finger_closure(model, q, centre, R, H / 2, depth)
        rot, pos = kinematics.body_transforms(model, closed)
        gaps = []
        for name in names:
            j = model.dof_index(name)
            a = pos[j] + rot[j] @ model.capsule_from[j] - centre
            b = pos[j] + rot[j] @ model.capsule_to[j] - centre
            gaps.append(float(capsule_cylinder_distance(a, b, model.capsule_radius[j], R, H / 2)))
        touching = [g for g, n in zip(gaps, names)
                    if closed[model.dof_index(n)] < model.joint_upper[model.dof_index(n)] - 1e-9]
        assert touching, gaps
        # the grid step of the joint search (0.5 deg) over a ~5 cm lever: < 0.5 mm
        np.testing.assert_allclose(touching, -depth, atol=5e-4)


@pytest.mark.parametrize("field, value", [("finger_k_scale", -1.0), ("radius", -0.02),
                                          ("mass", 0.0), ("depth", np.nan)])
def test_bad_grasp_parameters_name_the_field(model, field, value):
    with pytest.raises(InputError, match=f"grasp.{field}"):
        plan_grasp(model, {field: value})


def test_unknown_grasp_parameter(model):
    with pytest.raises(InputError, match="grasp.stiffness"):
        plan_grasp(model, {"stiffness": 3.0})


def test_grasp_sweep_task_groups_runs_by_shared_parameters():
    """The sweep task runs instances that differ in a shared parameter (lift_time) as separate
    batches and puts every score back in its instance's row."""
    from warp_ep.sweep.tasks import get_task

    task = get_task("grasp")
    n = 3
    params = {name: np.full(n, spec.default, dtype=float) for name, spec in task.params.items()}
    params["lift_time"] = np.array([1.5, 0.6, 1.5])
    params["finger_k_scale"] = np.array([8.0, 8.0, 0.5])  # the last one too weak to lift
    out = task.run(params, device="cpu", seed=0)
    assert set(out) == set(task.output_names())
    assert out["success"].tolist() == [1.0, 1.0, 0.0]
    # both hold 1.5 s at the top; the slower ramp also spends longer above 10 cm on the way
    assert out["held_time"][0] > out["held_time"][1] > 1.0
    assert out["status"].dtype == np.int8


def test_grasp_search_spec_is_valid():
    """sweeps/grasp_search.toml (the search of docs/grasping.md) parses against the task."""
    from pathlib import Path

    from warp_ep.sweep.spec import load_spec

    spec = load_spec(Path(__file__).parents[1] / "sweeps" / "grasp_search.toml")
    assert spec.task == "grasp" and spec.n_instances == 192


def test_grasps_split_over_worker_processes_match_one_process(model):
    """workers=2 splits the batch (and its per-instance cylinders) over two processes; the
    instances never interact, so the results are those of one process."""
    params = {"mass": [0.3, 0.5, 0.4], "finger_k_scale": [4.0, 8.0, 6.0]}
    one = run_grasp(params, model=model, duration=1.5)
    two = run_grasp(params, model=model, duration=1.5, workers=2)
    np.testing.assert_array_equal(one.trajectory.object_pose, two.trajectory.object_pose)
    np.testing.assert_array_equal(one.trajectory.q, two.trajectory.q)


def test_hand_grasp_matches_mujoco_rk4_without_contact(model):
    """The grasping hand (wrist slides + hand) is an ordinary tree: with random EPs and no
    contact it follows its exported MJCF in MuJoCo (RK4, 1 s) to 1e-5."""
    pytest.importorskip("mujoco")
    from test_humanoid_model import _random_eps, without_contacts

    from warp_ep import mujoco_ref
    from warp_ep.batch import Batch, rest_lengths, simulate

    bare = without_contacts(model)
    ep, K, B, T = _random_eps(bare, 3, seed=4)
    batch = Batch.build(bare, ep, stiffness=K, damping=B, ramp_steps=T)
    ours = simulate(batch, duration=1.0, dt=1e-3, integrator="rk4", precision="float64",
                    record_every=10)
    ref = mujoco_ref.simulate(bare, batch.q_initial, batch.qd_initial, K, B,
                              rest_lengths(bare, batch.q_initial, K), rest_lengths(bare, ep, K),
                              T, steps=1000, dt=1e-3, integrator="RK4", record_every=10)
    assert np.abs(ref["q"][:, -1] - ref["q"][:, 0]).max() > 0.3  # it really moved
    err = np.abs(ours.q - ref["q"]).max()
    assert err < 1e-5, err
