"""Grasping with the humanoid's arm and hand (warp_ep/grasp_humanoid.py; paper Fig. 10)."""

import numpy as np
import pytest

from warp_ep.errors import InputError
from warp_ep.grasp import run_grasp
from warp_ep.grasp_humanoid import plan_humanoid_grasp
from warp_ep.models import get_model, kinematics


@pytest.fixture(scope="module")
def humanoid():
    return get_model("humanoid")


@pytest.fixture(scope="module")
def grasps():
    """One batch: masses 0.3 and 0.5 kg at the default finger K, and finger K x2/4/8/16 with
    the default 0.4 kg."""
    return run_grasp({"mass": [0.3, 0.5, 0.4, 0.4, 0.4, 0.4],
                      "finger_k_scale": [8, 8, 2, 4, 8, 16]}, model="humanoid")


def palm_axes(model, q):
    palm = model.dof_index(model.meta["palm_centre"]["body"])
    rot, _ = kinematics.body_transforms(model, q)
    return rot[:, palm]


def test_planned_grasp_pose_is_a_side_grasp_and_the_lift_keeps_it(humanoid):
    plan, table = plan_humanoid_grasp(humanoid, {"lift": [0.1, 0.15]})
    open_rot = palm_axes(humanoid, plan.eps[:, 0])
    fingers, normal = -open_rot[:, :, 2], open_rot[:, :, 1]
    assert np.all(fingers[:, 0] > 0.95)  # fingers forward and level
    assert np.all(np.abs(fingers[:, 2]) < 0.1)
    assert np.all(normal[:, 1] > 0.95)  # the palm faces the body's midline, +y
    lift_rot = palm_axes(humanoid, plan.eps[:, 2])
    angle = np.degrees(np.arccos(np.clip((np.einsum("nij,nij->n", open_rot, lift_rot) - 1) / 2,
                                         -1, 1)))
    assert np.all(angle < 6.0), angle  # the wrist fit keeps the grasp orientation
    # the cylinder stands on the table, off the palm along its normal
    c = plan.cylinder.position
    assert np.allclose(c[:, 2], table + 0.5 * plan.values["height"])
    assert 0.8 < table < 1.2
    # lifting raises the wrist by about the lift
    wrist = humanoid.dof_index("r_wrist_flex")
    z = kinematics.body_transforms(humanoid, plan.eps[:, 1:3].reshape(-1, humanoid.n_dof))[1]
    rise = z[:, wrist, 2].reshape(2, 2)
    assert np.allclose(rise[:, 1] - rise[:, 0], [0.1, 0.15], atol=2e-3)


def test_humanoid_lifts_holds_and_releases_the_cylinder(grasps):
    s = grasps.scores
    for i in (0, 1):  # 0.3 and 0.5 kg
        assert s["lift_height"][i] >= 0.10, s["lift_height"]
        assert s["held_time"][i] >= 1.0, s["held_time"]
        assert s["slip"][i] < 0.005, s["slip"]
        assert s["dropped"][i] == 1.0
        assert s["success"][i] == 1.0
    assert np.all(grasps.trajectory.status != 2)  # none diverged


def test_humanoid_peak_grip_rises_with_finger_stiffness(grasps):
    peak = grasps.scores["peak_grip"][2:]
    assert np.all(np.diff(peak) > 0), peak
    assert grasps.scores["success"][3:].all()  # K x4 and stiffer hold the 0.4 kg cylinder


def test_humanoid_grasp_rejects_bad_models_and_unreachable_tables(humanoid):
    with pytest.raises(InputError, match="model"):
        plan_humanoid_grasp(get_model("humanoid-walk"), {})
    with pytest.raises(InputError, match="grasp_pose"):
        plan_humanoid_grasp(humanoid, {}, table_height=2.5)
    with pytest.raises(InputError, match="grasp.mass"):
        run_grasp({"mass": [-1.0]}, model="humanoid")


def test_grasp_command_with_the_humanoid_writes_a_run_folder_and_usd(tmp_path):
    from click.testing import CliRunner
    from pxr import Usd

    from test_export_usd import stage_errors
    from warp_ep.cli import main
    from warp_ep.export_command import export_run_usd
    from warp_ep.runfolder import load_run

    out = tmp_path / "run"
    result = CliRunner().invoke(main, ["grasp", "--model", "humanoid", "--no-picture",
                                       "--out", str(out)])
    assert result.exit_code == 0, result.output
    assert "1 grasp(s): 1 lifted" in result.output
    meta, traj = load_run(out)
    assert meta["model"]["name"] == "humanoid"
    # only the right forearm, palm and fingers touch the cylinder
    names = meta["object_contact_names"]
    assert "r_wrist_dev" in names and "r_index_dip" in names and "l_elbow" not in names
    assert traj.object_force.shape[2] == len(names)
    path = tmp_path / "grasp.usda"
    export_run_usd(out, str(path))
    assert stage_errors(str(path)) == []
    stage = Usd.Stage.Open(str(path))
    tables = [p for p in stage.Traverse() if p.GetName() == "table"]
    assert len(tables) == 1


def test_the_humanoid_grasp_sweep_task_scores_its_instances():
    from warp_ep.sweep.tasks import get_task

    task = get_task("humanoid-grasp")
    params = {name: np.full(2, spec.default) for name, spec in task.params.items()}
    params["finger_k_scale"] = np.array([1.0, 8.0])
    out = task.run(params)
    assert out["success"].tolist() == [0.0, 1.0]  # K x1 lets it slip, x8 holds it
    assert out["peak_grip"][1] > out["peak_grip"][0] > 0
