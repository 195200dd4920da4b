"""The command line from the installed entry point: documented files, clear errors."""

import json
import subprocess
import sys

import numpy as np
import pytest

WARP_EP = [sys.executable, "-m", "warp_ep.cli"]


def run_cli(*args, check=True):
    proc = subprocess.run([*WARP_EP, *args], capture_output=True, text=True, timeout=600)
    if check and proc.returncode != 0:
        raise AssertionError(proc.stdout + proc.stderr)
    return proc


def test_reach_writes_the_documented_run_folder(tmp_path):
    out = tmp_path / "run"
    proc = run_cli("reach", "--targets", "0.45,-0.2;0.5,0.0", "--K", "8000", "--B", "300",
                   "--T", "300", "--duration", "0.8", "--out", str(out), "--no-progress")
    assert "run folder" in proc.stdout
    meta = json.loads((out / "run.json").read_text())
    assert meta["model"]["name"] == "arm3" and len(meta["instances"]) == 2
    inst = meta["instances"][0]
    assert inst["K"] == [8000.0] * 3 and inst["T"] == [300]
    assert len(inst["eps"]) == 1 and len(inst["eps"][0]["rest_length"]) == 3
    assert meta["versions"]["warp-lang"]
    traj = np.load(out / "trajectory.npz")
    F = int(round(0.8 / 1e-3)) // 5 + 1
    assert traj["q"].shape == (2, F, 3) and traj["hand"].shape == (2, F, 3)
    assert traj["t"].shape == (F,) and traj["status"].shape == (2,)
    np.testing.assert_allclose(traj["hand"][:, -1, [0, 2]], [[0.45, -0.2], [0.5, 0.0]], atol=5e-3)
    assert (out / "reach.png").stat().st_size > 10_000
    # never overwrite an earlier run
    again = run_cli("reach", "--out", str(out), check=False)
    assert again.returncode == 2 and "not empty" in again.stderr


def test_reach_with_eulerdamp_holds_large_damping(tmp_path):
    """K = 1e4, B = 2000 at 1 ms spins the arm's hand at ~720 rad/s under the explicit "euler"
    (measured); "eulerdamp" settles on the targets, and the run folder says which ran."""
    out = tmp_path / "run"
    run_cli("reach", "--targets", "0.45,-0.2;0.5,0.0", "--K", "10000", "--B", "2000",
            "--duration", "3", "--integrator", "eulerdamp", "--out", str(out), "--no-progress")
    assert json.loads((out / "run.json").read_text())["options"]["integrator"] == "eulerdamp"
    traj = np.load(out / "trajectory.npz")
    assert (traj["status"] == 1).all()  # settled
    assert np.abs(traj["qd"]).max() < 30.0
    np.testing.assert_allclose(traj["hand"][:, -1, [0, 2]], [[0.45, -0.2], [0.5, 0.0]], atol=1e-3)


def test_the_cli_offers_every_integrator():
    from warp_ep import batch, bench, cli
    from warp_ep.kernels import simd_step

    assert cli.INTEGRATOR_CHOICES == list(batch.INTEGRATORS) == list(simd_step.INTEGRATORS)
    assert set(bench.MUJOCO_INTEGRATORS) == set(batch.INTEGRATORS)


@pytest.mark.parametrize("args, needle", [
    (["--K", "-5"], "stiffness"),
    (["--T", "0"], "ramp_steps"),
    (["--targets", "nan,0.1"], "targets[0, 0]"),
    (["--targets", "2.0,0.0"], "unreachable"),
    (["--model", "octopus"], "model='octopus'"),
    (["--config", "/no/such/file.toml"], "does not exist"),
    (["--device", "tpu"], "device='tpu'"),
])
def test_bad_reach_input_names_the_field(tmp_path, args, needle):
    proc = run_cli("reach", *args, "--out", str(tmp_path / "x"), "--no-progress", check=False)
    assert proc.returncode == 2
    assert needle in proc.stderr + proc.stdout
    assert not (tmp_path / "x").exists()


def test_reach_config_file_and_unknown_key(tmp_path):
    cfg = tmp_path / "reach.toml"
    cfg.write_text('targets = [[0.45, -0.2]]\nK = 9000.0\nduration = 0.5\n')
    run_cli("reach", "--config", str(cfg), "--out", str(tmp_path / "a"), "--no-progress")
    assert json.loads((tmp_path / "a" / "run.json").read_text())["instances"][0]["K"][0] == 9000
    cfg.write_text('targest = [[0.45, -0.2]]\n')
    proc = run_cli("reach", "--config", str(cfg), "--out", str(tmp_path / "b"), check=False)
    assert proc.returncode == 2 and "targest" in proc.stderr


def test_verbose_shows_warps_start_up_and_module_loads(tmp_path):
    """Warp's banner and its line per module loaded are off by default (a run loads several
    modules); the global --verbose, before the command, turns them on."""
    args = ("reach", "--targets", "0.45,-0.2", "--duration", "0.05", "--no-progress")
    quiet = run_cli(*args, "--out", str(tmp_path / "quiet"))
    verbose = run_cli("--verbose", *args, "--out", str(tmp_path / "verbose"))
    for line in ("initialized:", "load on device"):
        assert line in verbose.stdout and line not in quiet.stdout, line
    assert "run folder" in verbose.stdout


def test_export_mjcf_command(tmp_path):
    out = tmp_path / "arm3.xml"
    run_cli("export-mjcf", "arm3", str(out))
    text = out.read_text()
    assert "<mujoco" in text and "tendon" in text


def test_reach_with_the_humanoid_in_3d(tmp_path):
    out = tmp_path / "h"
    run_cli("reach", "--model", "humanoid", "--targets", "0.45,-0.15,1.1", "--duration", "2.5",
            "--out", str(out), "--no-progress")
    traj = np.load(out / "trajectory.npz")
    assert traj["q"].shape[2] == 33
    np.testing.assert_allclose(traj["hand"][0, -1], [0.45, -0.15, 1.1], atol=0.03)


def test_walk_writes_a_run_folder_with_contact_forces(tmp_path):
    out = tmp_path / "walk"
    proc = run_cli("walk", "--duration", "2.0", "--out", str(out), "--no-picture")
    assert "run folder" in proc.stdout
    for measure in ("steps", "speed", "cadence", "stance", "RMSE vs normative hip"):
        assert measure in proc.stdout  # the gait measures are printed
    meta = json.loads((out / "run.json").read_text())
    assert meta["task"] == "walk" and meta["model"]["name"] == "humanoid-walk"
    assert set(meta["instances"][0]["walk"]) >= {"push", "lift_time", "c_d", "c_v"}
    traj = np.load(out / "trajectory.npz")
    assert traj["q"].shape[2] == 36
    feet = [meta["contact_names"].index(n) for n in ("r_heel", "l_heel")]
    assert np.nanmax(traj["contact_force"][0][:, feet]) > 100.0  # the feet carry the body
    bad = run_cli("walk", "--push", "-1", "--out", str(tmp_path / "bad"), check=False)
    assert bad.returncode == 2 and "walk.push[0]=-1.0" in bad.stderr


def test_humanoid_reaches_over_a_table_with_a_via_point(tmp_path):
    """The 3-D reach around an obstacle. The hand starts below a table top and
    the target is above it: the direct reach cuts through the table's near edge, the via-point
    reach (EP 1 at the corner of the table grown by the clearance, then the target) passes it.
    Springs at twice their default stiffness (with the defaults the arm sags ~1 cm less clear)."""
    from warp_ep import plan as planning
    from warp_ep.models import get_model
    from warp_ep.reach import run_reach

    model = get_model("humanoid")
    table = planning.Box(center=(0.42, -0.2, 0.85), size=(0.3, 0.5, 0.04))
    target = np.array([[0.42, -0.2, 0.95]])
    kw = dict(stiffness=2 * model.spring_stiffness[None], duration=4.0, switch_tol=0.02,
              ramp_steps=800)
    lo = np.array(table.center) - np.array(table.size) / 2
    hi = np.array(table.center) + np.array(table.size) / 2

    def depth_inside(hand):  # > 0 where the hand point is inside the table
        return np.min(np.minimum(hand - lo, hi - hand), axis=-1)

    direct = run_reach(model, target, **kw)
    assert depth_inside(direct.trajectory.hand[0]).max() > 0.01
    via = run_reach(model, target, obstacle=table, clearance=0.05, **kw)
    assert via.plan.needs_via[0] and via.plan.n_eps[0] == 2
    assert depth_inside(via.trajectory.hand[0]).max() < 0.0
    np.testing.assert_allclose(via.trajectory.hand[0, -1], target[0], atol=0.01)
    # the same reach from the command line, with a 3-D obstacle
    out = tmp_path / "via"
    run_cli("reach", "--model", "humanoid", "--targets", "0.42,-0.2,0.95",
            "--obstacle", "0.42,-0.2,0.85,0.3,0.5,0.04", "--duration", "1.0", "--out", str(out),
            "--no-progress")
    meta = json.loads((out / "run.json").read_text())
    assert meta["options"]["obstacle"]["size"] == [0.3, 0.5, 0.04]
    bad = run_cli("reach", "--model", "humanoid", "--obstacle", "1,2,3", "--out",
                  str(tmp_path / "bad"), check=False)
    assert bad.returncode == 2 and "cx,cy,cz,sx,sy,sz" in bad.stderr


def test_walk_takes_parameters_from_a_search_result_file(tmp_path):
    params = tmp_path / "best.json"
    params.write_text(json.dumps({"params": {"c_d": 0.4, "push": 0.007}, "cost": 1.0}))
    out = tmp_path / "walk"
    run_cli("walk", "--params", str(params), "--c-v", "-0.2", "--duration", "0.5",
            "--out", str(out), "--no-picture")
    walk = json.loads((out / "run.json").read_text())["instances"][0]["walk"]
    assert walk["c_d"] == 0.4 and walk["push"] == 0.007 and walk["c_v"] == -0.2
    bad = run_cli("walk", "--params", str(tmp_path / "none.json"), "--out",
                  str(tmp_path / "bad"), check=False)
    assert bad.returncode == 2 and "no such file" in bad.stderr
