"""Outputs of a grasp run: the run folder (warp-ep grasp), the cylinder animated in the USD
export (its transform at a sampled time is the simulated pose), and the Fig. 10 strobe."""

import json

import numpy as np
import pytest
from click.testing import CliRunner

from warp_ep.cli import main
from warp_ep.runfolder import load_run


@pytest.fixture(scope="module")
def grasp_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("grasp") / "run"
    result = CliRunner().invoke(main, ["grasp", "--finger-k-scale", "6,10", "--out", str(out)])
    assert result.exit_code == 0, result.output
    return out, result.output


def test_grasp_command_writes_a_run_folder(grasp_run):
    out, output = grasp_run
    assert "2 grasp(s): 2 lifted" in output
    for name in ("run.json", "trajectory.npz", "grasp.png", "grasp_forces.png"):
        assert (out / name).exists(), name
    meta, traj = load_run(out)
    assert meta["task"] == "grasp" and meta["model"]["name"] == "hand-grasp"
    assert len(meta["instances"]) == 2
    inst = meta["instances"][1]
    assert inst["grasp"]["finger_k_scale"] == 10.0
    assert [e["phase"] for e in inst["eps"]] == ["reach", "close", "lift", "release"]
    ev = inst["events"]
    assert ev["first_touch"] < ev["lift_off"] < ev["touch_down"]
    assert traj.object_pose.shape == (2, len(traj.t), 7)
    assert traj.object_force.shape[2] == len(meta["object_contact_names"])
    assert np.isfinite(traj.object_pose).all()
    assert inst["scores"]["success"] == 1.0


def test_grasp_command_rejects_bad_input(tmp_path):
    out = tmp_path / "bad"
    result = CliRunner().invoke(main, ["grasp", "--mass", "-0.4", "--out", str(out)])
    assert result.exit_code == 2
    assert "grasp.mass" in result.output and "-0.4" in result.output
    assert not out.exists()


def test_usd_export_animates_the_cylinder(grasp_run, tmp_path):
    from pxr import Usd, UsdGeom

    from warp_ep.export_command import export_run_usd
    from test_export_usd import stage_errors

    out, _ = grasp_run
    path = tmp_path / "grasp.usda"
    info, _ = export_run_usd(out, str(path))
    assert stage_errors(str(path)) == []
    meta, traj = load_run(out)
    stage = Usd.Stage.Open(str(path))
    rate = stage.GetTimeCodesPerSecond()
    for i in range(2):
        prim = stage.GetPrimAtPath(f"/World/instance_{i:04d}/obstacles/cylinder")
        assert prim.IsValid() and prim.GetTypeName() == "Xform"
        geom = stage.GetPrimAtPath(f"/World/instance_{i:04d}/obstacles/cylinder/geom")
        assert geom.GetTypeName() == "Cylinder"
        assert geom.GetAttribute("radius").Get() == pytest.approx(
            meta["instances"][i]["cylinder"]["radius"])
        attr = prim.GetAttribute("xformOp:transform")
        assert attr.GetNumTimeSamples() == len(traj.t)
        offset = np.asarray(info["spacing"]) * i
        for f in (0, len(traj.t) // 2, len(traj.t) - 1):  # on the table, held up, dropped
            m = UsdGeom.Xformable(prim).ComputeLocalToWorldTransform(
                Usd.TimeCode(traj.t[f] * rate))
            T = np.array(m, dtype=float).T
            np.testing.assert_allclose(T[:3, 3], traj.object_pose[i, f, :3] + offset, atol=1e-5)
            x, y, z, w = traj.object_pose[i, f, 3:]
            axis = [2 * (x * z + y * w), 2 * (y * z - x * w), 1 - 2 * (x * x + y * y)]
            np.testing.assert_allclose(T[:3, 2], axis, atol=1e-5)  # its axis, too
    held = np.searchsorted(traj.t, meta["phase_start"]["hold"] + 0.5)
    assert traj.object_pose[0, held, 2] > traj.object_pose[0, 0, 2] + 0.1  # it was lifted


def test_fig10_strobe_is_real(grasp_run):
    import matplotlib.image as mpimg

    out, _ = grasp_run
    img = mpimg.imread(out / "grasp.png")
    assert img.shape[0] > 150 and img.shape[1] > 400
    assert img[..., :3].std() > 0.05
    orange = (img[..., 0] > 0.6) & (img[..., 1] > 0.2) & (img[..., 1] < 0.55) & (img[..., 2] < 0.35)
    assert orange.sum() > 500  # the cylinders are drawn


def test_render_draws_the_moving_cylinder(grasp_run, tmp_path):
    """warp-ep render of a grasp run: the strobe has the cylinder at every snapshot, and the
    movie moves it (frames at the start and while held differ where it is)."""
    from PIL import Image

    from warp_ep.render import render_run

    out, _ = grasp_run
    strobe_path, movie_path = render_run(out, tmp_path / "pics", fps=5, n_snapshots=4,
                                         view="iso")
    img = np.asarray(Image.open(strobe_path).convert("RGB"), dtype=float) / 255
    brown = (img[..., 0] > 0.55) & (img[..., 2] < 0.45) & (img[..., 0] - img[..., 2] > 0.25)
    assert brown.sum() > 500
    gif = Image.open(movie_path)
    frames = []
    for k in (0, gif.n_frames // 2):
        gif.seek(k)
        frames.append(np.asarray(gif.convert("RGB"), dtype=float) / 255)
    masks = [(f[..., 0] - f[..., 2] > 0.25) & (f[..., 2] < 0.45) for f in frames]
    rows = [np.flatnonzero(m.any(axis=1)) for m in masks]
    assert rows[0].size and rows[1].size
    assert rows[1].mean() < rows[0].mean() - 10  # lifted: drawn higher up in the picture
