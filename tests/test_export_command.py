"""Tests of the ``export-usd`` and ``render`` commands (warp_ep.export_command) via CliRunner."""

from __future__ import annotations

import json
import os

import numpy as np
import pytest
from click.testing import CliRunner

pxr = pytest.importorskip("pxr")
from pxr import Usd  # noqa: E402

from warp_ep.errors import InputError  # noqa: E402
from warp_ep.export_command import (  # noqa: E402
    export_usd_cmd, instance_table, render_cmd, select_instances)

TARGETS = np.array([[0.50, 0.10], [0.40, -0.30], [0.60, 0.00], [0.30, 0.30]])


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    from warp_ep.reach import run_reach
    from warp_ep.runfolder import write_reach_run

    run = run_reach("arm3", TARGETS, duration=0.3, record_every=10)
    return write_reach_run(run, tmp_path_factory.mktemp("export_cmd") / "run", picture=False)


@pytest.fixture(scope="module")
def meta(run_dir):
    return json.loads((run_dir / "run.json").read_text())


def instance_ids(path) -> list[int]:
    stage = Usd.Stage.Open(str(path))
    assert stage is not None
    world = stage.GetPrimAtPath("/World")
    ids = []
    for prim in world.GetChildren():
        if prim.GetName().startswith("instance_"):
            ids.append(int(prim.GetAttribute("warp_ep:instance_id").Get()))
    return sorted(ids)


def invoke(cmd, args):
    return CliRunner().invoke(cmd, [str(a) for a in args])


def test_table_columns(meta):
    table = instance_table(meta)
    assert len(table) == len(TARGETS)
    for col in ("index", "K_0", "K_2", "B_0", "T", "target_x", "target_z", "status",
                "final_error", "peak_speed"):
        assert col in table.columns, col
    assert table["index"].tolist() == list(range(len(TARGETS)))
    np.testing.assert_allclose(table["target_x"], TARGETS[:, 0])
    np.testing.assert_allclose(table["target_z"], TARGETS[:, 1])


def test_select_exports_only_those(run_dir, tmp_path):
    out = tmp_path / "sel.usda"
    res = invoke(export_usd_cmd, [run_dir, "--out", out, "--select", "target_x >= 0.5"])
    assert res.exit_code == 0, res.output
    assert instance_ids(out) == [0, 2]
    assert "2 instance(s)" in res.output and "prims" in res.output and "total" in res.output
    stage = Usd.Stage.Open(str(out))
    inst = stage.GetPrimAtPath("/World/instance_0002")
    score = inst.GetAttribute("warp_ep:scores:final_error").Get()
    assert np.isfinite(score)
    assert not stage.GetPrimAtPath("/World/instance_0001").IsValid()


def test_top_by_picks_the_lowest(run_dir, meta, tmp_path):
    errors = np.array([i["scores"]["final_error"] for i in meta["instances"]], dtype=float)
    assert len(set(np.round(errors, 12))) == len(errors)  # a strict ranking exists
    out = tmp_path / "top.usdc"
    res = invoke(export_usd_cmd, [run_dir, "--out", out, "--top", 2, "--by", "final_error"])
    assert res.exit_code == 0, res.output
    assert instance_ids(out) == sorted(np.argsort(errors)[:2].tolist())
    out2 = tmp_path / "top_desc.usda"
    res = invoke(export_usd_cmd, [run_dir, "--out", out2, "--top", 1, "--by", "-final_error"])
    assert res.exit_code == 0, res.output
    assert instance_ids(out2) == [int(np.argmax(errors))]


def test_select_then_top(meta):
    table = instance_table(meta)
    chosen = select_instances(table, select="index != 0", top=2, by="-target_x")
    assert chosen["index"].tolist() == [2, 1]  # target_x 0.6, 0.4 (0.5 is index 0)


@pytest.mark.parametrize("args, words", [
    (["--top", 2, "--by", "nosuch"], ["nosuch", "final_error"]),
    (["--select", "index > 99"], ["selects no instance"]),
    (["--select", "nosuch > 1"], ["nosuch", "columns are"]),
    (["--select", "final_error"], ["condition"]),
    (["--top", 2], ["--by"]),
])
def test_bad_selection_fails_and_writes_nothing(run_dir, tmp_path, args, words):
    out = tmp_path / "x.usda"
    res = invoke(export_usd_cmd, [run_dir, "--out", out, *args])
    assert res.exit_code != 0
    for w in words:
        assert w in res.output, res.output
    assert res.output.startswith("error:")
    assert os.listdir(tmp_path) == []


@pytest.mark.parametrize("where", ["missing_dir", "file_parent", "bad_ext"])
def test_bad_out_path_fails_and_writes_nothing(run_dir, tmp_path, where):
    if where == "missing_dir":
        out = tmp_path / "nosuch" / "x.usda"
    elif where == "file_parent":
        (tmp_path / "afile").write_text("")
        out = tmp_path / "afile" / "x.usda"
    else:
        out = tmp_path / "x.usdz"
    before = sorted(os.listdir(tmp_path))
    res = invoke(export_usd_cmd, [run_dir, "--out", out, "--top", 1, "--by", "final_error"])
    assert res.exit_code != 0
    assert "out=" in res.output, res.output
    assert not out.exists()
    assert sorted(os.listdir(tmp_path)) == before


def test_not_a_run_folder(tmp_path):
    res = invoke(export_usd_cmd, [tmp_path, "--out", tmp_path / "x.usda"])
    assert res.exit_code != 0 and "run_dir=" in res.output
    assert os.listdir(tmp_path) == []


def test_select_instances_errors(meta):
    table = instance_table(meta)
    with pytest.raises(InputError) as err:
        select_instances(table, top=0, by="final_error")
    assert err.value.field == "top"
    with pytest.raises(InputError) as err:
        select_instances(table, select="  ")
    assert err.value.field == "select"


def test_render_command(run_dir, tmp_path):
    out = tmp_path / "pics"
    res = invoke(render_cmd, [run_dir, "--out", out, "--instance", 1, "--no-movie"])
    assert res.exit_code == 0, res.output
    assert os.listdir(out) == ["strobe_0001.png"]
    res = invoke(render_cmd, [run_dir, "--out", tmp_path / "pics2", "--instance", 9])
    assert res.exit_code != 0 and "instance=9" in res.output
    assert not (tmp_path / "pics2").exists()


def test_export_usd_of_a_sweep_store(tmp_path):
    from pxr import Usd

    from warp_ep.sweep import open_sweep, parse_spec, run_sweep

    spec = parse_spec({"task": "reach", "fixed": {"duration": 0.6},
                       "axes": {"K": {"values": [3000.0, 8000.0, 20000.0]}},
                       "run": {"shard_size": 3}})
    store = run_sweep(spec, tmp_path / "s.zarr", workers=1, progress=False)
    out = tmp_path / "sweep.usda"
    result = CliRunner().invoke(export_usd_cmd, [str(store), "--out", str(out), "--top", "2",
                                                 "--by", "final_error"])
    assert result.exit_code == 0, result.output
    best = np.argsort(open_sweep(store).final_error.values)[:2]
    stage = Usd.Stage.Open(str(out))
    names = sorted(p.GetName() for p in stage.GetPrimAtPath("/World").GetChildren()
                   if p.GetName().startswith("instance_"))
    assert names == sorted(f"instance_{i:04d}" for i in best)
