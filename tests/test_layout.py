"""Memory layout of per-instance arrays: body-major (the CUDA layout, instance axis innermost in
memory) must give bit-identical results to instance-major (the CPU layout). There is no GPU in CI,
so the body-major layout is forced on the CPU here; the kernels see strided views either way."""

import numpy as np
import pytest

from warp_ep import simulator as sim
from warp_ep.batch import Ground, forward_dynamics, simulate
from warp_ep.bench import bench_batch
from warp_ep.errors import InputError
from warp_ep.models import get_model
from warp_ep.scene import Scene


def test_default_layouts_per_device():
    assert sim.layout_for("cpu") == "instance-major"
    assert sim.layout_for("cuda:0") == "body-major"
    with sim.forced_layout("body-major"):
        assert sim.layout_for("cpu") == "body-major"
    assert sim.layout_for("cpu") == "instance-major"
    with pytest.raises(InputError):
        with sim.forced_layout("diagonal"):
            pass


def test_body_major_arrays_are_strided_views():
    K = sim.kernels("float32")
    with sim.forced_layout("body-major"):
        s = sim.make_scratch("float32", 5, 7, "cpu")
        values = np.arange(5 * 7 * 3, dtype=np.float32).reshape(5, 7, 3)
        a = sim.instance_array(values, K.types.vec3, "cpu")
        r = sim.instance_zeros((5, 4, 7), K.types.scalar, "cpu", fill=np.nan)
    item = 9 * 4  # one float32 mat33
    assert s.rot.shape == (5, 7) and s.rot.strides == (item, 5 * item)  # instance innermost
    assert a.shape == (5, 7) and a.strides == (12, 5 * 12)
    np.testing.assert_array_equal(sim.to_numpy(a), values)
    assert r.shape == (5, 4, 7) and r.strides == (4, 4 * 5 * 7, 4 * 5)
    assert np.isnan(sim.to_numpy(r)).all()
    plain = sim.make_scratch("float32", 5, 7, "cpu")
    assert plain.rot.strides == (7 * item, item)


def run_both(fn):
    plain = fn()
    with sim.forced_layout("body-major"):
        strided = fn()
    return plain, strided


@pytest.mark.parametrize("model_name,integrator,ground", [
    ("arm3", "rk4", False), ("humanoid", "euler", False), ("humanoid-walk", "euler", True)])
def test_body_major_simulation_is_bit_identical(model_name, integrator, ground):
    model = get_model(model_name)
    batch = bench_batch(model, 6, seed=3)

    def run():
        return simulate(batch, Scene(ground=Ground() if ground else None), duration=0.2,
                        record_every=20, integrator=integrator)

    plain, strided = run_both(run)
    assert np.isfinite(plain.q).all() and np.abs(plain.q[:, -1] - plain.q[:, 0]).max() > 1e-3
    for name in ("q", "qd", "hand", "energy", "contact_force", "status", "ep_start_step"):
        np.testing.assert_array_equal(getattr(strided, name), getattr(plain, name), name)
    if ground:
        assert np.nanmax(plain.contact_force) > 0  # the contact path really ran


def test_body_major_forward_dynamics_is_bit_identical():
    model = get_model("humanoid")
    rng = np.random.default_rng(0)
    q = rng.uniform(model.joint_lower, model.joint_upper, size=(4, model.n_dof))
    qd = rng.normal(size=(4, model.n_dof))
    rest = np.full((4, model.n_springs), 0.1)
    plain, strided = run_both(lambda: forward_dynamics(model, q, qd, rest, 1e3, 50.0))
    assert np.abs(plain).max() > 0
    np.testing.assert_array_equal(strided, plain)


def test_gpu_layout_benchmark_runs_on_cpu(capsys):
    """benchmarks/memory_layouts.py, as a smoke test on the CPU: one JSON line per layout."""
    import importlib.util
    import json
    from pathlib import Path

    path = Path(__file__).parents[1] / "benchmarks" / "memory_layouts.py"
    spec = importlib.util.spec_from_file_location("memory_layouts", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    module.main(["--device", "cpu", "--model", "arm3", "--batch", "64", "--steps", "20",
                 "--repeats", "1"])
    lines = [json.loads(line) for line in capsys.readouterr().out.splitlines()]
    assert [line["layout"] for line in lines] == list(sim.LAYOUTS)
    assert all(line["instance_steps_per_s"] > 0 and line["batch"] == 64 for line in lines)


def test_body_major_planning_is_bit_identical():
    from warp_ep import plan

    model = get_model("humanoid")
    targets = np.array([[0.35, -0.3, 0.9], [0.3, -0.1, 1.1], [0.45, -0.25, 1.0]])

    def run():
        return plan.minimum_energy_posture(model, targets, precision="float32")

    plain, strided = run_both(run)
    assert plain.reachable.any()
    for name in ("q", "residual", "potential", "path"):
        np.testing.assert_array_equal(getattr(strided, name), getattr(plain, name), name)


def test_body_major_layout_is_bit_identical_for_a_grasp():
    """The grasp (free cylinder, object contacts, table) in the CUDA layout, forced on the CPU."""
    from warp_ep.grasp import run_grasp

    params = {"finger_k_scale": [4.0, 8.0]}
    plain = run_grasp(params, duration=0.6)
    with sim.forced_layout("body-major"):
        strided = run_grasp(params, duration=0.6)
    for name in ("q", "qd", "object_pose", "object_force", "hand_force"):
        np.testing.assert_array_equal(getattr(strided.trajectory, name),
                                      getattr(plain.trajectory, name), err_msg=name)


def test_body_major_layout_is_bit_identical_for_the_walking_rule():
    """The state-dependent gait EPs (kernels/simd_gait.py) with ground contact, in the CUDA layout."""
    from warp_ep.walk import run_walk

    kw = dict(duration=0.8, dt=5e-4, record_every=20)
    plain = run_walk({"speed0": [0.9, 1.1]}, **kw)
    with sim.forced_layout("body-major"):
        strided = run_walk({"speed0": [0.9, 1.1]}, **kw)
    for name in ("q", "qd", "contact_force"):
        np.testing.assert_array_equal(getattr(strided.trajectory, name),
                                      getattr(plain.trajectory, name), err_msg=name)
