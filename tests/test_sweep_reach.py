"""The reach tasks through the sweep machinery: identical stores whatever the worker count,
scores that match a direct run, and the report."""

import numpy as np

from warp_ep.reach import run_reach
from warp_ep.sweep import open_sweep, parse_spec, run_sweep
from warp_ep.sweep.report import make_report

SPEC = {
    "name": "tiny-reach", "task": "reach", "seed": 3,
    "fixed": {"T": 0.5, "duration": 0.8},
    "axes": {"K": {"log": [4000, 20000, 2]}, "B": {"values": [200.0, 500.0]},
            "target": {"values": [[0.45, -0.2], [0.5, 0.0]]}},
    "run": {"shard_size": 3},
}


def test_reach_sweep_is_worker_independent_and_matches_direct_runs(tmp_path):
    spec = parse_spec(SPEC)
    one = open_sweep(run_sweep(spec, tmp_path / "one.zarr", workers=1, progress=False))
    two = open_sweep(run_sweep(spec, tmp_path / "two.zarr", workers=2, progress=False))
    for name in ("final_error", "peak_mean_speed_ratio", "composite", "status"):
        a, b = one[name].values, two[name].values
        assert np.array_equal(a, b, equal_nan=True), name
    # instance 0 is K=4000, B=200, first target: the same numbers as warp_ep.run_reach
    direct = run_reach("arm3", np.array([[0.45, -0.2]]), stiffness=4000.0, damping=200.0,
                       ramp_steps=500, duration=0.8)
    assert one.K.values[0] == 4000 and one.B.values[0] == 200
    np.testing.assert_allclose(one.final_error.values[0], direct.scores["final_error"][0],
                               rtol=1e-6)
    # the subsampled hand path is kept per instance; the last sample is the final hand position
    path = one.hand_path.values
    assert path.shape == (8, 50, 2)
    target = one.target.values
    err = np.linalg.norm(path[:, -1] - target, axis=1)
    np.testing.assert_allclose(err, one.final_error.values, atol=1e-5)
    grid = open_sweep(tmp_path / "one.zarr", grid=True)
    assert grid.hand_path.sel(K=4000.0, B=200.0).shape[-2:] == (50, 2)
    from warp_ep.sweep import export_table
    import pandas as pd

    table = pd.read_csv(export_table(tmp_path / "one.zarr", tmp_path / "t.csv"))
    assert len(table) == 8 and not any(c.startswith("hand_path") for c in table.columns)
    report = make_report(tmp_path / "one.zarr", tmp_path / "report")
    text = (report / "report.md").read_text()
    assert "Top" in text and "| settled |" in text or "| running |" in text
    assert (report / "heatmaps_K_B.png").stat().st_size > 5000


def test_via_reach_task_switches_eps(tmp_path):
    spec = parse_spec({"task": "via-reach", "fixed": {"duration": 2.0, "target": [0.58, -0.18]},
                       "axes": {"K": {"values": [10000.0]}}, "run": {"shard_size": 4}})
    ds = open_sweep(run_sweep(spec, tmp_path / "via.zarr", workers=1, progress=False))
    assert ds.reachable.values[0] == 1
    assert ds.final_error.values[0] < 0.01
