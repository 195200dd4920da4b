"""Sweep specs, validation and design expansion (warp_ep.sweep.spec / design / tasks)."""

from __future__ import annotations

import copy
import math
import string
import tomllib
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from warp_ep.errors import InputError
from warp_ep.sweep import expand, load_spec, parse_spec, run_sweep
from warp_ep.sweep.design import shard_bounds, shard_seed
from warp_ep.sweep.spec import METHODS, RUN_KEYS, SAMPLE_KEYS, TOP_KEYS
from warp_ep.sweep.tasks import TASKS, ParamSpec, Task, register_task, spring1d_trajectory

ROOT = Path(__file__).resolve().parents[1]

BASE = {
    "name": "t", "task": "spring1d", "seed": 1, "repetitions": 1,
    "fixed": {"duration": 0.5, "dt": 0.01},
    "axes": {"K": {"log": [10, 1000, 3]}, "B": {"linear": [1, 20, 2]},
             "T": {"lhs": {"low": 0.1, "high": 1.0, "n": 4}}},
    "run": {"shard_size": 4},
}


def _probe_run(params, *, device="cpu", seed=0):
    y = params["x"] * params["n"] + params["target"].sum(axis=1) + np.char.str_len(params["mode"])
    return {"y": y, "status": np.zeros(len(y), np.int8)}


PROBE = register_task(Task(
    name="probe",
    params={"n": ParamSpec("n", "int", 1, 0, 100), "mode": ParamSpec("mode", "str", "a"),
            "target": ParamSpec("target", "float", (0.0, 0.0), -1.0, 1.0, shape=(2,)),
            "x": ParamSpec("x", "float", 1.0, 0.0, 10.0)},
    outputs={"y": "x * n + sum(target) + len(mode), 1"}, run=_probe_run, bytes_per_instance=8))


def test_examples_parse_and_expand():
    grid = load_spec(ROOT / "sweeps" / "spring1d_grid.toml")
    design, params = expand(grid)
    assert design.dims == ("repetition", "K", "B") and design.shape == (1, 9, 5)
    assert grid.source.startswith("# A K x B grid")
    lhs = load_spec(ROOT / "sweeps" / "spring1d_lhs.toml")
    design, params = expand(lhs)
    assert design.dims == ("repetition", "x_ep", "sample") and len(params["K"]) == 400


# ---------------------------------------------------------------------------------- malformed


def _err(spec) -> InputError:
    with pytest.raises(InputError) as info:
        parse_spec(spec)
    return info.value


def _set(d, path, value):
    d = copy.deepcopy(d)
    node = d
    for key in path[:-1]:
        node = node[key]
    if value is _DELETE:
        del node[path[-1]]
    else:
        node[path[-1]] = value
    return d


_DELETE = object()
names = st.text(string.ascii_letters + "_", min_size=1, max_size=8)
not_int = st.one_of(st.floats(allow_nan=False), st.text(max_size=3), st.booleans(),
                    st.lists(st.integers(), max_size=2), st.none())
not_num = st.one_of(st.text(max_size=3), st.booleans(), st.lists(st.floats(), max_size=2),
                    st.none(), st.sampled_from([math.nan, math.inf, -math.inf]))


@st.composite
def malformed(draw):
    """(spec dict, the field path the error must name)."""
    kind = draw(st.integers(0, 13))
    if kind == 0:  # unknown key at some level
        where = draw(st.sampled_from([((), TOP_KEYS), (("axes", "K"), METHODS),
                                      (("axes", "T", "lhs"), SAMPLE_KEYS), (("run",), RUN_KEYS),
                                      (("fixed",), tuple(TASKS["spring1d"].params)),
                                      (("axes",), tuple(TASKS["spring1d"].params))]))
        path, allowed = where
        key = draw(names.filter(lambda k: k not in allowed))
        return _set(BASE, path + (key,), 1), ".".join(path + (key,))
    if kind == 1:  # wrong int types
        path, field = draw(st.sampled_from([
            (("seed",), "seed"), (("repetitions",), "repetitions"),
            (("run", "shard_size"), "run.shard_size"), (("axes", "T", "lhs", "n"), "axes.T.lhs.n"),
            (("axes", "K", "log", 2), "axes.K.log[2]"), (("run", "workers"), "run.workers")]))
        return _set(BASE, path, draw(not_int)), field
    if kind == 2:  # wrong float types / non-finite
        path, field = draw(st.sampled_from([
            (("fixed", "duration"), "fixed.duration"), (("axes", "T", "lhs", "low"), "axes.T.lhs.low"),
            (("axes", "B", "linear", 0), "axes.B.linear[0]")]))
        return _set(BASE, path, draw(not_num)), field
    if kind == 3:  # empty axes
        which = draw(st.sampled_from(["table", "values"]))
        if which == "table":
            return _set(BASE, ("axes", "K"), {}), "axes.K"
        return _set(BASE, ("axes", "K"), {"values": []}), "axes.K.values"
    if kind == 4:  # n < 1
        n = draw(st.integers(-5, 0))
        if draw(st.booleans()):
            return _set(BASE, ("axes", "K", "log", 2), n), "axes.K.log[2]"
        return _set(BASE, ("axes", "T", "lhs", "n"), n), "axes.T.lhs.n"
    if kind == 5:  # log range with a non-positive bound (B may be 0, so the range check passes)
        lo = draw(st.sampled_from([0, 0.0]))
        return _set(BASE, ("axes", "B"), {"log": [lo, 20, 3]}), "axes.B.log[0]"
    if kind == 6:  # values out of the ParamSpec range
        bad = draw(st.one_of(st.floats(-1e9, 0.0), st.floats(1e6 + 1, 1e9)))
        i = draw(st.integers(0, 2))
        vals = [10.0, 20.0, 30.0]
        vals[i] = bad
        return _set(BASE, ("axes", "K"), {"values": vals}), f"axes.K.values[{i}]"
    if kind == 7:  # both fixed and swept
        return _set(BASE, ("fixed", "K"), 50.0), "axes.K"
    if kind == 8:
        return _set(BASE, ("run", "memory_limit"), draw(st.integers(1, 500))), "run.memory_limit"
    if kind == 9:
        return _set(BASE, ("repetitions",), draw(st.integers(-3, 0))), "repetitions"
    if kind == 10:
        return _set(BASE, ("task",), draw(names.filter(lambda n: n not in TASKS))), "task"
    if kind == 11:  # high < low
        return _set(BASE, ("axes", "T", "lhs", "high"), 0.05), "axes.T.lhs.high"
    if kind == 12:  # sampled axes disagree on n
        return _set(BASE, ("axes", "x_ep"), {"random": {"low": 0, "high": 1, "n": 5}}), \
            "axes.x_ep.random.n"
    # two methods / a non-table axis
    if draw(st.booleans()):
        return _set(BASE, ("axes", "K", "values"), [10.0]), "axes.K.values"
    return _set(BASE, ("axes", "K"), draw(st.one_of(st.integers(), st.lists(st.integers())))), \
        "axes.K"


def test_base_spec_is_valid():
    spec = parse_spec(BASE)
    assert spec.n_instances == 3 * 2 * 4


def test_run_workers_is_kept_checked_and_not_part_of_the_key():
    """[run] workers: the local pool when --workers is not given; it never changes the
    results, so two specs that differ only in it are the same sweep (resumable)."""
    spec = parse_spec(_set(BASE, ("run", "workers"), 3))
    assert spec.workers == 3 and parse_spec(BASE).workers is None
    assert spec.key() == parse_spec(BASE).key()
    assert parse_spec(tomllib.loads(spec.to_toml())).workers == 3
    for bad in (0, -2, 2000):
        with pytest.raises(InputError, match=r"run\.workers"):
            parse_spec(_set(BASE, ("run", "workers"), bad))


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(case=malformed())
def test_malformed_specs_fail_early_naming_the_field(case, tmp_path_factory):
    spec, field = case
    err = _err(spec)
    assert err.field == field, str(err)
    assert str(err).startswith(f"{field}="), str(err)
    out = tmp_path_factory.getbasetemp() / "never"
    with pytest.raises(InputError):
        run_sweep(spec, out, progress=False)
    assert not out.exists()


def test_error_messages_show_value():
    err = _err(_set(BASE, ("axes", "K", "log"), [10, -1000, 3]))
    assert err.field == "axes.K.log[1]" and "-1000" in str(err)
    err = _err(_set(BASE, ("axes", "K", "log"), [10, 100]))
    assert err.field == "axes.K.log" and "[10, 100]" in str(err)
    err = _err(_set(BASE, ("axes", "bogus"), {"values": [1]}))
    assert err.field == "axes.bogus" and "known:" in str(err)
    err = _err(_set(BASE, ("axes", "K"), {"values": [10.0, 20.0, 10.0]}))
    assert err.field == "axes.K.values[2]" and "duplicate of axes.K.values[0]" in str(err)
    err = _err(_set(BASE, ("axes", "T", "lhs", "logg"), True))
    assert err.field == "axes.T.lhs.logg" and "allowed: low, high, n, log" in str(err)
    err = _err(_set(BASE, ("fixed", "dt"), 5.0))
    assert err.field == "fixed.dt" and "5.0" in str(err) and "range" in str(err)


def test_load_spec_errors(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text("task = spring1d\n")
    with pytest.raises(InputError, match="not valid TOML"):
        load_spec(bad)
    with pytest.raises(InputError, match="cannot read"):
        load_spec(tmp_path / "missing.toml")


# ---------------------------------------------------------------------------------- round trip


@st.composite
def valid_specs(draw):
    axes = {}
    for name in draw(st.permutations(["K", "B", "T", "x_ep"]))[: draw(st.integers(0, 4))]:
        method = draw(st.sampled_from(["values", "linear", "log", "random", "lhs"]))
        lo, hi = sorted(draw(st.lists(st.floats(0.5, 50.0), min_size=2, max_size=2)))
        if method == "values":
            axes[name] = {"values": draw(st.lists(st.floats(0.5, 50.0), min_size=1, max_size=4,
                                                  unique=True))}
        elif method in ("linear", "log"):
            n = draw(st.integers(1, 4))
            axes[name] = {method: [lo, lo if n == 1 else hi, n]}
        else:
            axes[name] = {method: {"low": lo, "high": hi, "n": 3, "log": draw(st.booleans())}}
    fixed = {k: 1.0 for k in ["duration"] if draw(st.booleans())}
    return {"task": "spring1d", "name": draw(st.text(min_size=1, max_size=10).filter(str.strip)),
            "seed": draw(st.integers(0, 2**40)), "repetitions": draw(st.integers(1, 3)),
            "fixed": fixed, "axes": axes}


@settings(max_examples=100, deadline=None)
@given(d=valid_specs())
def test_toml_round_trip(d):
    spec = parse_spec(d)
    again = parse_spec(tomllib.loads(spec.source))
    assert again == spec and again.key() == spec.key()
    _, p1 = expand(spec)
    _, p2 = expand(again)
    assert all(np.array_equal(p1[k], p2[k]) for k in p1)


# ---------------------------------------------------------------------------------- expansion


def test_grid_sizes_and_order():
    spec = parse_spec({"task": "spring1d", "repetitions": 2,
                       "axes": {"K": {"log": [10, 1000, 3]}, "B": {"values": [1.0, 2.0]}}})
    design, p = expand(spec)
    assert design.dims == ("repetition", "K", "B") and design.shape == (2, 3, 2)
    k = np.array([10.0, 100.0, 1000.0])
    assert np.allclose(p["K"], np.tile(np.repeat(k, 2), 2), rtol=1e-14)
    assert p["K"][0] == 10.0 and p["K"][-1] == 1000.0  # exact end points
    assert np.array_equal(p["B"], np.tile([1.0, 2.0], 6))
    assert np.all(p["duration"] == TASKS["spring1d"].params["duration"].default)
    assert spec.n_instances == 12 == len(p["T"])


def test_samples_cross_grid():
    spec = parse_spec({"task": "spring1d", "axes": {
        "x_ep": {"values": [0.1, 0.2, 0.3]},
        "K": {"lhs": {"low": 10, "high": 100, "n": 7}}, "B": {"random": {"low": 1, "high": 2, "n": 7}}}})
    design, p = expand(spec)
    assert design.shape == (1, 3, 7) and design.dims[-1] == "sample"
    K = p["K"].reshape(3, 7)
    assert np.array_equal(K[0], K[1]) and np.array_equal(K[0], K[2])  # one sample set per point
    assert np.array_equal(K[0], design.samples["K"])
    assert np.all((p["B"] >= 1) & (p["B"] < 2))


@settings(max_examples=50, deadline=None)
@given(n=st.integers(1, 60), seed=st.integers(0, 2**32), log=st.booleans())
def test_lhs_stratification(n, seed, log):
    lo, hi = 2.0, 300.0
    spec = parse_spec({"task": "spring1d", "seed": seed, "axes": {
        "K": {"lhs": {"low": lo, "high": hi, "n": n, "log": log}},
        "B": {"lhs": {"low": 0.0, "high": 5.0, "n": n}}}})
    _, p = expand(spec)
    for x, a, b, lg in ((p["K"], lo, hi, log), (p["B"], 0.0, 5.0, False)):
        u = (np.log(x) - np.log(a)) / (np.log(b) - np.log(a)) if lg else (x - a) / (b - a)
        strata = np.minimum(np.floor(u * n).astype(int), n - 1)
        assert sorted(strata) == list(range(n))  # each stratum exactly once


def test_seed_determines_design():
    d = {"task": "spring1d", "axes": {"K": {"lhs": {"low": 10, "high": 100, "n": 20}},
                                      "T": {"random": {"low": 0.1, "high": 1, "n": 20}}}}
    a = expand(parse_spec(d | {"seed": 3}))[1]
    b = expand(parse_spec(d | {"seed": 3}))[1]
    c = expand(parse_spec(d | {"seed": 4}))[1]
    assert np.array_equal(a["K"], b["K"]) and np.array_equal(a["T"], b["T"])
    assert not np.array_equal(a["K"], c["K"]) and not np.array_equal(a["T"], c["T"])
    assert shard_seed(3, 0) == shard_seed(3, 0) != shard_seed(3, 1) != shard_seed(4, 1)


def test_int_str_vector_params():
    spec = parse_spec({"task": "probe", "axes": {
        "n": {"linear": [1, 5, 3]}, "mode": {"values": ["a", "bcd"]},
        "target": {"values": [[0.1, 0.2], [-0.5, 0.5]]},
        "x": {"lhs": {"low": 0, "high": 1, "n": 4}}}})
    design, p = expand(spec)
    assert design.shape == (1, 3, 2, 2, 4) and p["target"].shape == (48, 2)
    assert p["n"].dtype == np.int64 and list(np.unique(p["n"])) == [1, 3, 5]
    assert p["mode"].dtype.kind == "U" and p["mode"][8] == "bcd"
    assert _err({"task": "probe", "axes": {"n": {"linear": [1, 2, 5]}}}).field == "axes.n.linear"
    assert _err({"task": "probe", "axes": {"mode": {"linear": [1, 2, 2]}}}).field == "axes.mode.linear"
    assert _err({"task": "probe", "fixed": {"target": [0.1]}}).field == "fixed.target"
    assert _err({"task": "probe", "fixed": {"target": [0.1, 3.0]}}).field == "fixed.target[1]"
    assert _err({"task": "probe", "fixed": {"n": 2.0}}).field == "fixed.n"


def test_shard_bounds():
    assert shard_bounds(10, 4) == [(0, 4), (4, 8), (8, 10)]
    assert shard_bounds(3, 8) == [(0, 3)]


def test_memory_limit_units():
    spec = parse_spec(BASE | {"run": {"memory_limit": "1.5 MiB"}})
    assert spec.memory_limit == 1536 * 1024
    assert _err(BASE | {"run": {"memory_limit": "lots"}}).field == "run.memory_limit"


# ---------------------------------------------------------------------------------- spring1d


def _rk4(K, B, T, xe, dur, h=2e-4):
    x = v = 0.0
    f = lambda t, x, v: (v, K * (xe * min(t / T, 1) - x) - B * v)  # noqa: E731
    for i in range(int(round(dur / h))):
        t = i * h
        k1 = f(t, x, v)
        k2 = f(t + h / 2, x + h / 2 * k1[0], v + h / 2 * k1[1])
        k3 = f(t + h / 2, x + h / 2 * k2[0], v + h / 2 * k2[1])
        k4 = f(t + h, x + h * k3[0], v + h * k3[1])
        x += h / 6 * (k1[0] + 2 * k2[0] + 2 * k3[0] + k4[0])
        v += h / 6 * (k1[1] + 2 * k2[1] + 2 * k3[1] + k4[1])
    return x, v


@pytest.mark.parametrize("K,B", [(100, 5), (100, 20), (100, 20 + 1e-7), (100, 200), (400, 0)])
def test_spring1d_closed_form_matches_rk4(K, B):
    x, v = spring1d_trajectory(np.float64(0.5), K, B, 0.3, 0.2)
    xr, vr = _rk4(K, B, 0.3, 0.2, 0.5)
    assert abs(x - xr) < 1e-9 and abs(v - vr) < 1e-8


def test_spring1d_outputs():
    n = 4
    p = {"K": np.array([100.0, 100.0, 100.0, 1e6]), "B": np.array([20.0, 0.0, 20.0, 1e4]),
         "T": np.full(n, 0.3), "x_ep": np.array([0.2, 0.2, 0.0, -0.1]),
         "duration": np.full(n, 3.0), "dt": np.full(n, 1e-3)}
    r = TASKS["spring1d"].run(p, device="cpu", seed=0)
    assert list(r["status"]) == [1, 0, 1, 1]
    assert r["final_error"][0] < 1e-6 and np.isnan(r["settling_time"][1])
    assert r["settling_time"][2] == 0.0 and r["peak_speed"][2] == 0.0
    assert r["overshoot"][0] == 0.0 and r["overshoot"][1] > 0.1  # critical vs undamped
    assert 0.3 < r["settling_time"][3] < 0.32
