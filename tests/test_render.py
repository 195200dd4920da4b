"""Tests of warp_ep.render: off-screen strobe pictures and movies of runs (pyvista, VTK EGL)."""

from __future__ import annotations

import os

import numpy as np
import pytest

from warp_ep import render
from warp_ep.errors import InputError
from warp_ep.models import get_model
from warp_ep.models.builder import ModelBuilder

SMALL = (320, 240)  # pixels: keeps the tests quick on a shared CPU


def _read(path):
    import imageio.v3 as iio

    return np.asarray(iio.imread(path))[..., :3]


@pytest.fixture(scope="module")
def arm():
    return get_model("arm3")


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    """Two run folders of one reach each, to different targets."""
    from warp_ep.reach import run_reach
    from warp_ep.runfolder import write_reach_run

    root = tmp_path_factory.mktemp("render_runs")
    out = []
    for name, target in (("high", (0.45, 0.15)), ("low", (0.35, -0.35))):
        run = run_reach("arm3", np.array([target]), duration=0.3, record_every=10)
        out.append(write_reach_run(run, root / name, picture=False))
    return out


def _frames(run_dir, k=4):
    from warp_ep.runfolder import load_run

    _, traj = load_run(run_dir)
    q = traj.q[0].astype(float)
    idx = np.rint(np.linspace(0, len(q) - 1, k)).astype(int)
    return q[idx]


def test_backend_renders_off_screen():
    backend = render.rendering_backend()
    assert "RenderWindow" in backend


def test_strobe_is_not_blank(arm, runs, tmp_path):
    path = render.strobe(arm, _frames(runs[0]), tmp_path / "s.png", window_size=SMALL,
                         title="reach", times=[0.0, 0.1, 0.2, 0.3])
    img = _read(path)
    assert img.ndim == 3 and min(img.shape[:2]) > 50
    assert img.std() > 20  # a white picture with a few shapes, not a flat one
    ink = np.any(img < 200, axis=-1).mean()
    assert 0.02 < ink < 0.8, ink  # the arm covers part, not all, of the picture
    # the snapshots are coloured light to dark: both a light and a dark blue are there
    blue = (img[..., 2].astype(int) - img[..., 0].astype(int)) > 40
    assert blue.mean() > 0.01
    assert sorted(os.listdir(tmp_path)) == ["s.png"]  # no temporary file left behind


def test_different_runs_give_different_pictures(arm, runs, tmp_path):
    kw = dict(window_size=SMALL, crop=False)
    a = _read(render.strobe(arm, _frames(runs[0]), tmp_path / "a.png", **kw))
    a2 = _read(render.strobe(arm, _frames(runs[0]), tmp_path / "a2.png", **kw))
    b = _read(render.strobe(arm, _frames(runs[1]), tmp_path / "b.png", **kw))
    assert a.shape == b.shape
    same = np.abs(a.astype(int) - a2.astype(int)).mean()
    differ = np.any(np.abs(a.astype(int) - b.astype(int)) > 40, axis=-1).mean()
    assert same < 0.5  # rendering is repeatable ...
    assert differ > 0.01, differ  # ... so this difference comes from the runs


def test_gif_has_one_frame_per_tick(arm, runs, tmp_path):
    from PIL import Image

    from warp_ep.runfolder import load_run

    _, traj = load_run(runs[0])
    t, q = traj.t.astype(float), traj.q[0].astype(float)
    fps = 20
    info = render.movie(arm, t, q, tmp_path / "m.gif", fps=fps, window_size=SMALL,
                        trail=traj.hand[0])
    expected = int(np.floor((t[-1] - t[0]) * fps + 1e-9)) + 1
    assert info["n_frames"] == expected
    with Image.open(info["path"]) as im:
        assert im.n_frames == expected
        assert im.size == SMALL
    assert sorted(os.listdir(tmp_path)) == ["m.gif"]


def test_mp4(arm, tmp_path):
    pytest.importorskip("imageio_ffmpeg", reason="MP4 needs imageio-ffmpeg")
    import imageio.v2 as iio2

    t = np.linspace(0.0, 0.5, 11)
    q = arm.q_initial + np.outer(t, [1.0, 0.5, 0.2])
    info = render.movie(arm, t, q, tmp_path / "m.mp4", fps=10, window_size=SMALL)
    reader = iio2.get_reader(info["path"])
    try:
        assert reader.count_frames() == 6
    finally:
        reader.close()


def test_render_run_writes_strobe_and_movie(runs, tmp_path):
    out = tmp_path / "pictures"
    files = render.render_run(runs[1], out, n_snapshots=4, fps=10)
    assert [p.name for p in files] == ["strobe_0000.png", "movie_0000.gif"]
    assert all(p.is_file() and p.stat().st_size > 1000 for p in files)
    assert sorted(os.listdir(out)) == ["movie_0000.gif", "strobe_0000.png"]


def test_generic_model_obstacles_and_views(tmp_path):
    """Not only the planar arm: a small 3-D chain, a cylinder, two views stacked."""
    b = ModelBuilder("finger")
    parent, pos = -1, (0.0, 0.0, 0.0)
    for k in range(3):
        parent = b.add_body(f"p{k}", parent, axis=(0, 1, 0), pos=pos, mass=0.01,
                            inertia=(1e-6, 1e-6, 1e-6), capsule=((0, 0, 0), (0.04, 0, 0), 0.008),
                            limits=(-3, 3))
        pos = (0.04, 0.0, 0.0)
    model = b.build(end_effector=("p2", (0.04, 0, 0)), check_springs=False)
    s = np.linspace(0, 1, 3)[:, None]
    q = s * np.array([0.6, 0.8, 0.8])
    cyl = {"kind": "cylinder", "center": (0.07, 0.0, -0.04), "radius": 0.02, "height": 0.06,
           "axis": "Y"}
    single = _read(render.strobe(model, q, tmp_path / "one.png", view="iso",
                                 obstacles=[cyl], window_size=SMALL))
    both = _read(render.strobe(model, q, tmp_path / "two.png", view=["iso", "side"],
                               obstacles=[cyl], window_size=SMALL, spacing=(0.0, 0.05, 0.0)))
    assert single.std() > 20 and both.std() > 20
    assert both.shape[0] > 1.5 * single.shape[0]  # two rows
    yellowish = single[..., 0].astype(int) - single[..., 2].astype(int) > 40
    assert yellowish.mean() > 0.005  # the obstacle is drawn


@pytest.mark.parametrize("name", ["x.bmp", "x.gif", "noext"])
def test_strobe_bad_extension(arm, tmp_path, name):
    with pytest.raises(InputError) as err:
        render.strobe(arm, arm.q_initial[None], tmp_path / name)
    assert err.value.field == "path"
    assert os.listdir(tmp_path) == []


@pytest.mark.parametrize("name", ["x.png", "x.avi"])
def test_movie_bad_extension(arm, tmp_path, name):
    with pytest.raises(InputError) as err:
        render.movie(arm, [0.0, 0.1], np.stack([arm.q_initial] * 2), tmp_path / name)
    assert err.value.field == "path"
    assert os.listdir(tmp_path) == []


def test_bad_inputs_name_the_field(arm, tmp_path):
    q = arm.q_initial[None]
    cases = [
        (dict(path=tmp_path / "nosuch" / "x.png"), "path"),
        (dict(q_frames=np.full((2, 3), np.nan)), "q_frames"),
        (dict(q_frames=np.zeros((2, 5))), "q_frames"),
        (dict(view="top"), "view"),
        (dict(spacing=np.zeros((4, 3))), "spacing"),
        (dict(obstacles=[{"kind": "cone"}]), "obstacles[0].kind"),
        (dict(obstacles=[{"kind": "box", "center": (0, 0, 0), "size": (1, -1, 1)}]),
         "obstacles[0].size"),
    ]
    for change, field in cases:
        kw = dict(model=arm, q_frames=q, path=tmp_path / "x.png")
        kw.update(change)
        with pytest.raises(InputError) as err:
            render.strobe(kw.pop("model"), kw.pop("q_frames"), kw.pop("path"), **kw)
        assert err.value.field == field, (change, err.value)
    with pytest.raises(InputError) as err:
        render.render_run(tmp_path, tmp_path / "out")
    assert err.value.field == "run_dir"
    assert os.listdir(tmp_path) == []


def test_pick_frames_spreads_along_the_motion(arm):
    t = np.linspace(0, 1, 101)
    # all the motion in the first 30 frames, then still
    s = np.clip(t / 0.3, 0, 1)
    q = arm.q_initial + np.outer(s, [1.0, 0.5, 0.2])
    idx = render.pick_frames(arm, q, 4)
    assert idx[0] == 0 and len(idx) == 4
    assert idx[-1] <= 31  # not the long still tail
    assert np.all(np.diff(idx) > 5)


def test_failed_write_leaves_the_old_file(arm, tmp_path, monkeypatch):
    target = tmp_path / "m.gif"
    target.write_bytes(b"old movie")

    def broken(tmp, frames, fps):
        with open(tmp, "wb") as fh:
            fh.write(b"half a gif")
        raise OSError("disk full")

    monkeypatch.setattr(render, "_write_movie", broken)
    with pytest.raises(InputError) as err:
        render.movie(arm, [0.0, 0.1], np.stack([arm.q_initial] * 2), target, fps=10,
                     window_size=SMALL)
    assert err.value.field == "path" and "disk full" in str(err.value)
    assert target.read_bytes() == b"old movie"
    assert os.listdir(tmp_path) == ["m.gif"]
