"""Sweep runner and store: determinism, kills, resume, Dask, export (warp_ep.sweep)."""

from __future__ import annotations

import os
import random
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import zarr

from warp_ep.errors import InputError
from warp_ep.sweep import SweepError, export_table, open_sweep, run_sweep
from warp_ep.sweep.store import read_attrs
from warp_ep.sweep.tasks import ParamSpec, Task, register_task

ROOT = Path(__file__).resolve().parents[1]
PY = sys.executable

SMALL = {"name": "small", "task": "spring1d", "seed": 5,
         "fixed": {"duration": 1.0, "dt": 0.01, "T": 0.2},
         "axes": {"K": {"log": [10, 1000, 5]}, "B": {"linear": [1, 30, 4]},
                  "x_ep": {"lhs": {"low": -0.5, "high": 0.5, "n": 3}}},
         "run": {"shard_size": 7}}  # 60 instances, 9 shards, the last one short

# ~20 shards of 8 instances, each ~0.1-0.3 s (dt sets the cost), for the kill tests
SLOW = """
name = "slow"
task = "spring1d"
seed = 11
[fixed]
duration = 2.0
dt = 2e-5
[axes.K]
log = [10, 1000, 16]
[axes.B]
linear = [1, 30, 10]
[run]
shard_size = 8
"""


def store_arrays(path) -> dict:
    g = zarr.open_group(str(path), mode="r")
    return {name: arr[...] for name, arr in g.arrays()}


def assert_same_store(a, b):
    """Every variable (params, indices, outputs, status, shard seeds and markers) bit-identical,
    and the attrs equal but for the creation time. The shard timings are wall times, so they
    only have to be present for the same shards."""
    xa, xb = store_arrays(a), store_arrays(b)
    assert sorted(xa) == sorted(xb)
    ta, tb = xa.pop("shard_seconds"), xb.pop("shard_seconds")
    assert np.array_equal(np.isfinite(ta), np.isfinite(tb))
    for name in xa:
        assert xa[name].dtype == xb[name].dtype, name
        assert xa[name].shape == xb[name].shape, name
        if xa[name].dtype.kind == "f":
            assert np.array_equal(xa[name].view(np.uint64), xb[name].view(np.uint64)), name
        else:
            assert np.array_equal(xa[name], xb[name]), name
    aa, ab = read_attrs(a), read_attrs(b)
    aa.pop("created"), ab.pop("created")
    assert aa == ab


def assert_complete(path, n):
    ds = open_sweep(path)
    assert ds.attrs["complete"]
    assert np.array_equal(ds["instance"].values, np.arange(n))
    assert set(np.unique(ds["status"].values)) <= {0, 1, 2, 3}
    assert not list(Path(path).rglob("*.partial"))


# ------------------------------------------------------------------------------------------ local


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    out = tmp_path_factory.mktemp("ref") / "small.zarr"
    run_sweep(SMALL, out, workers=1, progress=False)
    return out


def test_workers_1_and_2_identical(reference, tmp_path):
    out = run_sweep(SMALL, tmp_path / "w2.zarr", workers=2, progress=False)
    assert_same_store(reference, out)
    assert_complete(out, 60)
    assert read_attrs(out)["n_shards"] == 9


def test_store_contents(reference):
    ds = open_sweep(reference)
    assert ds.sizes["instance"] == 60
    for v in ("K", "B", "x_ep", "T", "duration", "dt", "repetition", "sample"):
        assert v in ds.coords
    assert ds.attrs["seed"] == 5 and "[axes.K]" in ds.attrs["spec"]
    assert set(ds.attrs["versions"]) >= {"warp-ep", "numpy", "xarray", "zarr"}
    g = open_sweep(reference, grid=True)
    assert g["final_error"].dims == ("K", "B", "sample") and g["final_error"].shape == (5, 4, 3)
    assert g["x_ep"].dims == ("sample",)
    flat = ds["settling_time"].values.reshape(5, 4, 3)
    assert np.array_equal(g["settling_time"].values, flat, equal_nan=True)
    k, b = float(g["K"][2]), float(g["B"][1])
    sel = ds.where((ds.K == k) & (ds.B == b), drop=True)
    assert np.array_equal(sel["peak_speed"].values, g["peak_speed"].sel(K=k, B=b).values)
    # readable with xarray alone
    import xarray as xr

    plain = xr.open_zarr(reference)
    assert np.array_equal(plain["status"].values, ds["status"].values)


def test_the_specs_run_workers_size_the_local_pool(reference, tmp_path, monkeypatch):
    """Without workers=, the spec's [run] workers sets the pool (the same store as one
    process); an explicit workers= wins."""
    from warp_ep.sweep import runner

    sizes = []
    pool = runner._run_pool

    def spy(task, jobs, device, n_workers, retries, finish):
        sizes.append(n_workers)
        return pool(task, jobs, device, n_workers, retries, finish)

    monkeypatch.setattr(runner, "_run_pool", spy)
    spec = SMALL | {"run": {"shard_size": 7, "workers": 2}}
    out = run_sweep(spec, tmp_path / "spec_workers.zarr", progress=False)
    assert sizes == [2]
    ref, got = open_sweep(reference), open_sweep(out)
    for name in ref.data_vars:
        assert np.array_equal(got[name].values, ref[name].values, equal_nan=True), name
    run_sweep(spec, tmp_path / "explicit.zarr", workers=1, progress=False)
    assert sizes == [2]  # one worker: no pool


def test_shard_timings_are_kept_per_shard_and_summarised(reference, tmp_path):
    from click.testing import CliRunner

    from warp_ep.sweep.cli import main, timing_line
    from warp_ep.sweep.store import shard_seconds

    seconds = shard_seconds(reference)
    assert seconds.shape == (9,) and np.isfinite(seconds).all() and (seconds > 0).all()
    assert "shard_seconds" not in open_sweep(reference).variables  # per shard, not per instance
    line = timing_line(reference, 12.5)
    assert line.startswith("wall time 12.5 s; 9 shards timed") and f"{seconds.sum():.1f}" in line
    # a store from before shard timings (no shard_seconds array) still resumes and reads NaN
    FAIL_ON.clear()
    FAIL_ON.add(2.0)
    spec = FLAKY | {"axes": {"x": {"values": [1.0, 2.0]}, "n": {"values": [1, 2, 3, 4, 5]}},
                    "run": {"shard_size": 5}}
    old = tmp_path / "old.zarr"
    with pytest.raises(SweepError):
        run_sweep(spec, old, workers=1, progress=False)
    FAIL_ON.clear()
    from warp_ep.sweep.store import _quiet

    with _quiet():
        g = zarr.open_group(str(old), mode="r+")
        del g["shard_seconds"]
        zarr.consolidate_metadata(str(old))
    run_sweep(spec, old, workers=1, resume=True, progress=False)
    assert open_sweep(old).attrs["complete"]
    assert np.isnan(shard_seconds(old)).all()
    assert "no shard timings" in timing_line(old, 1.0)
    # the CLI prints the line after a run
    spec_file = tmp_path / "small.toml"
    spec_file.write_text(SLOW.replace("dt = 2e-5", "dt = 1e-3"))
    res = CliRunner().invoke(main, [str(spec_file), "--out", str(tmp_path / "cli.zarr"),
                                    "--workers", "1", "--quiet"])
    assert res.exit_code == 0, res.output
    assert "20 shards timed" in res.output


def test_refuses_existing_and_resume_rules(reference, tmp_path, capsys):
    with pytest.raises(InputError, match="already exists.*resume"):
        run_sweep(SMALL, reference, progress=False)
    changed = SMALL | {"seed": 6}
    with pytest.raises(InputError, match="differs from the spec"):
        run_sweep(changed, reference, resume=True, progress=False)
    with pytest.raises(InputError, match="shard_size"):
        run_sweep(SMALL | {"run": {"shard_size": 8}}, reference, resume=True, progress=False)
    before = {p: p.stat().st_mtime_ns for p in Path(reference).rglob("*")}
    run_sweep(SMALL, reference, resume=True, progress=False)  # complete: does nothing
    assert "is complete" in capsys.readouterr().err
    assert before == {p: p.stat().st_mtime_ns for p in Path(reference).rglob("*")}
    with pytest.raises(InputError, match="device"):
        run_sweep(SMALL, reference, resume=True, device="cuda", progress=False)
    with pytest.raises(InputError, match="device"):
        run_sweep(SMALL, tmp_path / "x.zarr", device="gpu", progress=False)
    from warp_ep.sweep.store import lock

    held = lock(reference)  # another writer
    try:
        with pytest.raises(InputError, match="another run is writing"):
            run_sweep(SMALL, reference, resume=True, progress=False)
    finally:
        held.close()
    assert not (tmp_path / "x.zarr").exists()
    other = tmp_path / "other"
    other.mkdir()
    (other / "notes.txt").write_text("mine")
    with pytest.raises(InputError, match="not a warp_ep sweep store"):
        run_sweep(SMALL, other, resume=True, progress=False)
    assert (other / "notes.txt").read_text() == "mine"


def test_repetitions_grid_view(tmp_path):
    spec = {"task": "spring1d", "repetitions": 2, "fixed": {"dt": 0.01},
            "axes": {"K": {"values": [10.0, 100.0, 1000.0]}}, "run": {"shard_size": 2}}
    out = run_sweep(spec, tmp_path / "r.zarr", workers=1, progress=False)
    g = open_sweep(out, grid=True)
    assert g["final_error"].dims == ("repetition", "K") and list(g["repetition"].values) == [0, 1]
    assert np.array_equal(g["final_error"][0].values, g["final_error"][1].values)  # deterministic
    seeds = zarr.open_group(str(out), mode="r")["shard_seed"][...]
    assert len(seeds) == 3 and len(set(seeds.tolist())) == 3


FAIL_ON = set()


def _flaky_run(params, *, device="cpu", seed=0):
    if set(params["x"].tolist()) & FAIL_ON:
        raise RuntimeError("boom")
    y = params["x"] * params["n"] + params["target"].sum(axis=1) + np.char.str_len(params["mode"])
    return {"y": y, "status": np.zeros(len(y), np.int8)}


register_task(Task(
    name="flaky",
    params={"n": ParamSpec("n", "int", 1, 0, 100), "mode": ParamSpec("mode", "str", "a"),
            "target": ParamSpec("target", "float", (0.0, 0.0), -1.0, 1.0, shape=(2,)),
            "x": ParamSpec("x", "float", 1.0, 0.0, 10.0)},
    outputs={"y": "x * n + sum(target) + len(mode), 1"}, run=_flaky_run, bytes_per_instance=8))

FLAKY = {"task": "flaky", "axes": {"mode": {"values": ["a", "bcd"]},
                                   "target": {"values": [[0.1, 0.2], [-0.5, 0.5]]},
                                   "x": {"values": [1.0, 2.0, 3.0]}, "n": {"linear": [1, 5, 3]}},
         "run": {"shard_size": 5}}  # 36 instances, 8 shards


def test_failed_shard_keeps_others_then_resumes(tmp_path):
    FAIL_ON.clear()
    clean = run_sweep(FLAKY, tmp_path / "clean.zarr", workers=1, progress=False)
    FAIL_ON.add(3.0)
    out = tmp_path / "flaky.zarr"
    with pytest.raises(SweepError, match=r"shard 1 \(instances 5..9\).*boom"):
        run_sweep(FLAKY, out, workers=1, progress=False)  # instances 6-8 have x = 3
    ds = open_sweep(out)
    assert not ds.attrs["complete"] and ds.attrs["shards_done"] == 1
    assert (ds["status"].values[:5] == 0).all() and (ds["status"].values[5:] == -1).all()
    assert np.isnan(ds["y"].values[5:]).all()
    FAIL_ON.clear()
    FAIL_ON.add(99.0)  # nothing fails
    run_sweep(FLAKY, out, workers=1, resume=True, progress=False)
    assert_same_store(clean, out)
    ds = open_sweep(out)
    want = ds["x"] * ds["n"] + ds["target"].sum("target_dim0") + np.char.str_len(
        ds["mode"].values.astype(str))
    assert np.array_equal(ds["y"].values, want.values)
    g = open_sweep(out, grid=True)
    assert g["y"].dims == ("mode", "target", "x", "n") and g["target_value"].shape == (2, 2)
    assert list(g["mode"].values) == ["a", "bcd"] and list(g["n"].values) == [1, 3, 5]


def test_partial_store_masks_unfinished_shards(tmp_path):
    FAIL_ON.clear()
    FAIL_ON.add(2.0)
    spec = FLAKY | {"axes": {"x": {"values": [1.0, 2.0]}, "n": {"values": [1, 2, 3, 4, 5]}},
                    "run": {"shard_size": 5}}  # shard 0: x = 1, shard 1: x = 2 (fails)
    out = tmp_path / "p.zarr"
    with pytest.raises(SweepError):
        run_sweep(spec, out, workers=1, progress=False)
    FAIL_ON.clear()
    ds = open_sweep(out)
    assert ds.attrs["shards_done"] == 1 and not ds.attrs["complete"]
    assert (ds["status"].values[:5] == 0).all() and (ds["status"].values[5:] == -1).all()
    g = open_sweep(out, grid=True)
    assert np.isnan(g["y"].sel(x=2.0).values).all() and not np.isnan(g["y"].sel(x=1.0).values).any()


@pytest.mark.parametrize("ext", [".csv", ".parquet"])
def test_export_round_trip(tmp_path, ext):
    FAIL_ON.clear()
    out = run_sweep(FLAKY, tmp_path / "e.zarr", workers=1, progress=False)
    path = export_table(out, tmp_path / f"table{ext}")
    df = (pd.read_csv(path) if ext == ".csv"
          else pd.read_parquet(path))
    ds = open_sweep(out)
    assert len(df) == 36
    assert list(df.columns) == ["instance", "repetition", "n", "mode", "target[0]", "target[1]",
                                "x", "y", "status"]
    for col, want in [("instance", ds["instance"]), ("n", ds["n"]), ("x", ds["x"]),
                      ("y", ds["y"]), ("status", ds["status"]),
                      ("target[1]", ds["target"][:, 1])]:
        assert np.array_equal(df[col].to_numpy(), want.values), col
    assert list(df["mode"].astype(str)) == list(ds["mode"].values.astype(str))
    with pytest.raises(InputError, match="extension"):
        export_table(out, tmp_path / "table.xlsx")


def test_cli_bad_spec_starts_nothing(tmp_path):
    spec = tmp_path / "bad.toml"
    spec.write_text('task = "spring1d"\n[axes.K]\nlog = [10, 0, 3]\n')
    r = subprocess.run([PY, "-m", "warp_ep.sweep", str(spec), "--out", str(tmp_path / "o")],
                       capture_output=True, text=True, cwd=ROOT)
    assert r.returncode == 2 and "axes.K.log[1]=0" in r.stderr
    assert not (tmp_path / "o").exists()


# ------------------------------------------------------------------------------------------ kills


def _done_count(out: Path) -> int:
    d = out / "shard_done" / "c"
    return len([p for p in d.iterdir() if not p.name.endswith(".partial")]) if d.exists() else 0


@pytest.fixture(scope="module")
def slow_reference(tmp_path_factory):
    d = tmp_path_factory.mktemp("slow")
    (d / "slow.toml").write_text(SLOW)
    return run_sweep(d / "slow.toml", d / "ref.zarr", workers=1, progress=False), d / "slow.toml"


def test_sigkill_and_resume_equals_uninterrupted(tmp_path, slow_reference):
    ref, spec = slow_reference
    n_shards = read_attrs(ref)["n_shards"]
    out = tmp_path / "killed.zarr"
    rng = random.Random(1234)
    kills, killed_at = 0, []
    cmd = [PY, "-m", "warp_ep.sweep", str(spec), "--out", str(out), "--workers", "2", "--quiet"]
    for attempt in range(12):
        proc = subprocess.Popen(cmd + (["--resume"] if attempt else []), cwd=ROOT,
                                start_new_session=True, stdout=subprocess.PIPE,
                                stderr=subprocess.PIPE)
        if kills < 3:
            start = _done_count(out) if out.exists() else 0
            deadline = time.monotonic() + 60
            while proc.poll() is None and time.monotonic() < deadline:
                if out.exists() and _done_count(out) > start:
                    break
                time.sleep(0.01)
            time.sleep(rng.uniform(0.0, 0.3))
            if proc.poll() is None:
                os.killpg(proc.pid, signal.SIGKILL)
                proc.wait()
                kills += 1
                flags = zarr.open_group(str(out), mode="r")["shard_done"][...] != 0
                ds = open_sweep(out)  # an interrupted store is consistent: done <=> written
                finished = np.repeat(flags, 8)[:160]
                assert ds.attrs["shards_done"] == flags.sum() == _done_count(out)
                killed_at.append(int(flags.sum()))
                assert (ds["status"].values[finished] != -1).all()
                assert (ds["status"].values[~finished] == -1).all()
                continue
        _, err = proc.communicate(timeout=120)
        assert proc.returncode == 0, err.decode()
        break
    assert kills == 3 and _done_count(out) == n_shards
    assert any(0 < d < n_shards for d in killed_at), killed_at  # killed mid-run
    assert_same_store(ref, out)
    assert_complete(out, 160)


# ------------------------------------------------------------------------------------------ dask


@pytest.fixture(scope="module")
def cluster():
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(n_workers=2, processes=True, threads_per_worker=1,
                                  dashboard_address=None, silence_logs=40) as c:
        yield c


@pytest.mark.parametrize("how", ["address", "cluster"])
def test_dask_identical_store(cluster, reference, tmp_path, how):
    scheduler = cluster.scheduler_address if how == "address" else cluster
    out = run_sweep(SMALL, tmp_path / "dask.zarr", scheduler=scheduler, progress=False)
    assert_same_store(reference, out)


def test_dask_killed_worker_loses_nothing(cluster, slow_reference, tmp_path):
    import distributed

    ref, spec = slow_reference
    out = tmp_path / "dask.zarr"
    with distributed.Client(cluster) as client:
        pids = sorted(client.run(os.getpid).values())
        errors = []

        def go():
            try:
                run_sweep(spec, out, scheduler=client, progress=False)
            except BaseException as exc:  # noqa: BLE001
                errors.append(exc)

        t = threading.Thread(target=go)
        t.start()
        deadline = time.monotonic() + 60
        while not (out.exists() and _done_count(out) >= 2) and time.monotonic() < deadline:
            time.sleep(0.01)
        assert _done_count(out) < read_attrs(ref)["n_shards"] - 4  # killed well before the end
        os.kill(pids[0], signal.SIGKILL)
        t.join(180)
        assert not t.is_alive() and not errors, errors
    assert_same_store(ref, out)
    assert_complete(out, 160)
