"""CUDA path: run on the GPU machine with `pytest -m cuda`; CI (CPU-only) skips these."""

import numpy as np
import pytest

pytestmark = pytest.mark.cuda


@pytest.fixture(scope="module", autouse=True)
def need_cuda():
    import warp as wp

    wp.init()
    if wp.get_cuda_device_count() == 0:
        pytest.skip("no CUDA device")


def test_cuda_matches_cpu_float32():
    from test_batch import random_batch
    from warp_ep.batch import simulate

    batch = random_batch(2048, seed=9)
    cpu = simulate(batch, duration=1.0, record_every=50, device="cpu")
    gpu = simulate(batch, duration=1.0, record_every=50, device="cuda")
    ref = simulate(batch, duration=1.0, record_every=50, device="cpu", precision="float64")
    assert np.array_equal(cpu.status == 2, gpu.status == 2)
    # "float32 tolerance": where float32 itself tracks float64 (the instance is not chaotic
    # or chattering), CUDA and CPU float32 agree as closely
    f32_error = np.nan_to_num(np.abs(cpu.q - ref.q), nan=np.inf).max(axis=(1, 2))
    well = f32_error < 1e-3
    assert well.mean() > 0.9
    # there the GPU's float32 is as close to float64 as float32 gets (measured on an H100: one
    # instance of 2046 at 2.1e-3 apart from the CPU's float32, each ~1e-3 from float64)
    gpu_error = np.nan_to_num(np.abs(gpu.q - ref.q), nan=np.inf).max(axis=(1, 2))
    assert gpu_error[well].max() < 3e-3, gpu_error[well].max()
    assert np.median(np.abs(cpu.q - gpu.q)) < 1e-6


def test_cuda_float64_matches_cpu_float64():
    from test_batch import random_batch
    from warp_ep.batch import simulate

    batch = random_batch(256, seed=4)
    cpu = simulate(batch, duration=1.0, record_every=50, device="cpu", precision="float64",
                   integrator="rk4")
    gpu = simulate(batch, duration=1.0, record_every=50, device="cuda", precision="float64",
                   integrator="rk4")
    assert np.abs(cpu.q - gpu.q).max() < 1e-9


def test_cuda_planning_matches_cpu():
    from warp_ep import plan
    from warp_ep.models import get_model

    arm = get_model("arm3")
    targets = np.column_stack([np.linspace(0.3, 0.55, 64), np.linspace(-0.4, 0.1, 64)])
    cpu = plan.minimum_energy_posture(arm, targets, device="cpu")
    gpu = plan.minimum_energy_posture(arm, targets, device="cuda")
    assert np.array_equal(cpu.reachable, gpu.reachable)
    ok = cpu.reachable
    # the same minimum, to the planner's uniqueness tolerance (different sin/cos round-off
    # takes the two devices along slightly different iterates)
    assert np.abs(cpu.q[ok] - gpu.q[ok]).max() < 1e-4
    # at a constrained minimum dPE = lambda . dr: residuals differing by ~1e-7 m move PE ~1e-6 J
    np.testing.assert_allclose(cpu.potential[ok], gpu.potential[ok], atol=1e-5)


def test_cuda_divergence_is_isolated():
    from test_batch import random_batch
    from warp_ep.batch import simulate

    batch = random_batch(64, seed=2)
    bad = batch.select(slice(None))
    bad.stiffness = bad.stiffness.copy()
    bad.stiffness[5] = 1e9
    clean = simulate(batch, duration=0.5, record_every=10, device="cuda")
    mixed = simulate(bad, duration=0.5, record_every=10, device="cuda")
    assert mixed.status[5] == 2
    others = np.arange(64) != 5
    assert np.array_equal(mixed.q[others], clean.q[others])



@pytest.mark.parametrize("kernel", ["scalar", "simd"])
def test_cuda_layouts_are_bit_identical(kernel):
    """CUDA uses the body-major layout by default; instance-major must give the same numbers
    (the same kernels, only the strides differ), on both kernels."""
    from warp_ep import simulator as sim
    from warp_ep.batch import simulate
    from warp_ep.bench import bench_batch
    from warp_ep.models import get_model
    from warp_ep.scene import Ground, Scene

    batch = bench_batch(get_model("humanoid-walk"), 512, seed=1)
    runs = {}
    for layout in sim.LAYOUTS:
        with sim.forced_layout(layout):
            runs[layout] = simulate(batch, Scene(ground=Ground()), duration=0.3,
                                    record_every=30, device="cuda", kernel=kernel)
    a, b = runs["instance-major"], runs["body-major"]
    assert np.isfinite(a.q).all(axis=(1, 2)).mean() > 0.9 and np.nanmax(a.contact_force) > 0
    for name in ("q", "qd", "energy", "contact_force", "status"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name), name)


def test_cuda_walking_rule_and_grasp_match_cpu_float64():
    """The state-dependent gait EPs with ground contact, and the grasp (free cylinder, object
    contacts), on the GPU against the CPU in float64. Contact chatter amplifies rounding
    differences (FMA contraction differs between the compilers) about 100-fold per 10 ms
    (measured on an H100: 1e-15 rad at 10 ms, 1e-5 at 60 ms), so the trajectories are compared
    exactly only over the first 40 ms, and after that by what the run is for: the walkers stay
    up and travel as far, the grasps lift the cylinder as high."""
    from warp_ep.grasp import run_grasp
    from warp_ep.walk import run_walk

    kw = dict(duration=1.0, dt=5e-4, record_every=20, precision="float64")
    cpu = run_walk({"speed0": [0.9, 1.0, 1.1]}, device="cpu", **kw).trajectory
    gpu = run_walk({"speed0": [0.9, 1.0, 1.1]}, device="cuda", **kw).trajectory
    assert np.abs(cpu.q[:, :5] - gpu.q[:, :5]).max() < 1e-9
    assert np.array_equal(cpu.status, gpu.status)
    # base x after 1 s, m: the walkers travel 0.5-1.0 m; with the stage-9 gait one of three
    # ended 0.031 m apart on an H100 (2026-12-13; 0.02 m was enough for the stage-6 gait), 0.070
    # m on an H200 (2026-12-14: 0.935 against 1.005 m): within a tenth of a metre
    np.testing.assert_allclose(gpu.q[:, -1, 0], cpu.q[:, -1, 0], atol=0.1)
    kw = dict(duration=1.5, precision="float64")
    cpu = run_grasp({"finger_k_scale": [4.0, 8.0]}, device="cpu", **kw)
    gpu = run_grasp({"finger_k_scale": [4.0, 8.0]}, device="cuda", **kw)
    assert np.array_equal(cpu.trajectory.status, gpu.trajectory.status)
    np.testing.assert_allclose(gpu.trajectory.object_pose[:, -1, :3],
                               cpu.trajectory.object_pose[:, -1, :3], atol=5e-3)


def test_cuda_box_contacts_match_cpu():
    """Body capsules against boxes on the GPU (body-major layout, arrays of structs): reaches
    pressing on a desk, per-instance boxes (every third instance has none), against the CPU."""
    from warp_ep import plan
    from warp_ep.batch import Batch, simulate
    from warp_ep.boxes import SolidBox
    from warp_ep.models import get_model
    from warp_ep.scene import Scene

    model = get_model("arm3")
    rng = np.random.default_rng(2)
    n = 96
    targets = np.c_[rng.uniform(0.42, 0.5, n), rng.uniform(-0.3, -0.2, n)]
    eps = plan.minimum_energy_posture(model, plan.targets_to_world(model, targets))
    batch = Batch.build(model, eps.q, ramp_steps=600)
    desk = SolidBox((0.55, 0.0, -0.25), (0.15, 0.5, 0.1))
    boxes = [None if i % 3 == 0 else [desk] for i in range(n)]
    run = dict(scene=Scene(boxes=boxes), duration=1.0, dt=5e-4, record_every=100)
    cpu = simulate(batch, device="cpu", **run)
    gpu = simulate(batch, device="cuda", **run)
    assert not (gpu.status == 2).any()
    with_box = np.array([b is not None for b in boxes])
    assert (cpu.box_force[with_box, -1, 0] > 1.0).all()
    np.testing.assert_allclose(gpu.box_force[with_box, -1, 0], cpu.box_force[with_box, -1, 0],
                               rtol=1e-3)
    assert np.isnan(gpu.box_force[~with_box]).all()
    np.testing.assert_allclose(gpu.hand[:, -1], cpu.hand[:, -1], atol=1e-4)


@pytest.mark.parametrize("model_name", ["humanoid", "humanoid-walk"])
def test_cuda_lane_kernel_matches_the_cpu_lane_kernel(model_name):
    """The lane kernel on CUDA (one lane per thread, group axis innermost) against the same
    kernel on the CPU (8 lanes per thread) and the scalar CUDA kernel, 1 s of the bench start."""
    from warp_ep.batch import DIVERGED, simulate
    from warp_ep.bench import bench_batch, bench_scene
    from warp_ep.models import get_model

    model = get_model(model_name)
    batch = bench_batch(model, 512, seed=2)
    run = dict(scene=bench_scene(model), duration=1.0, record_every=100)
    cpu = simulate(batch, device="cpu", kernel="simd", **run)
    gpu = simulate(batch, device="cuda", kernel="simd", **run)
    scalar = simulate(batch, device="cuda", kernel="scalar", **run)
    table = np.zeros((4, 4), dtype=int)  # rows: CPU status, columns: CUDA status
    np.add.at(table, (cpu.status, gpu.status), 1)
    print(model_name, "status CPU (rows) x CUDA (columns), running/settled/diverged/fallen:",
          table.tolist(), "diverged on the scalar CUDA kernel:", int((scalar.status == 2).sum()))
    # Away from divergence the devices agree on every status; the marginal instances of the
    # random walker batch are the exception: nvcc contracts a * b + c into FMAs where the CPU
    # compiler does not, and a walker on the edge of diverging (random EPs, chattering contacts)
    # may diverge on one device only (H100 and H200, 2026-12-13: 34 of 512 diverged on the CPU,
    # 29 on CUDA, 24 on both; the same 29 on CUDA with the commit before the fused tree pass)
    diverged = (cpu.status == DIVERGED) | (gpu.status == DIVERGED)
    assert (cpu.status == gpu.status)[~diverged].all()
    n_diverged = ((cpu.status == DIVERGED).sum(), (gpu.status == DIVERGED).sum())
    if model_name == "humanoid":
        assert diverged.sum() == 0
    else:
        assert abs(n_diverged[0] - n_diverged[1]) <= 0.02 * len(cpu.status)
        assert (cpu.status == gpu.status)[diverged].mean() > 0.5
    ok = ~diverged & (scalar.status != DIVERGED)
    assert ok.mean() > 0.85

    def gap(a, b):  # per instance (of ok): the largest coordinate difference over the frames
        return np.abs(a.q[ok] - b.q[ok]).max(axis=(1, 2))

    to_cpu, to_scalar = gap(gpu, cpu), gap(gpu, scalar)
    print(model_name, "|q_gpu - q_cpu| median / 90 % / max:", np.quantile(to_cpu, [0.5, 0.9, 1]),
          " |q_gpu_lanes - q_gpu_scalar|:", np.quantile(to_scalar, [0.5, 0.9, 1]))
    if model_name == "humanoid":  # no contact: every instance close (H100 and H200: 3.2e-5 max)
        assert to_cpu.max() < 2e-4 and to_scalar.max() < 2e-4
        assert np.median(to_cpu) < 1e-5 and np.median(to_scalar) < 1e-5
        energy_gap = np.abs(gpu.energy[ok] - cpu.energy[ok]).max(axis=1)
        assert np.median(energy_gap) < 1e-5 * np.abs(cpu.energy).max()
        return
    # The random walkers fall onto the floor: impacts and stick-slip switches make them
    # chaotic, so float32 rounding alone moves them apart by centimetres within 0.1 s (on the
    # CPU, float32 against float64: median 0.038 rad, 90 % 0.25 rad after 1 s). The devices
    # must agree as well as the precisions do (H200, 2026-12-13: 0.037 / 0.28 rad).
    f64 = simulate(batch, device="cpu", kernel="scalar", precision="float64", **run)
    ok &= f64.status != DIVERGED
    rounding = gap(cpu, f64)
    for device_gap in (gap(gpu, cpu), gap(gpu, scalar)):
        assert np.median(device_gap) < 2 * np.median(rounding)
        assert np.quantile(device_gap, 0.9) < 2 * np.quantile(rounding, 0.9)


def test_cuda_outputs_bring_back_only_the_named_frames():
    """simulate(outputs=...) on CUDA (lane kernel: the recorder skips qd and the rest lengths;
    scalar kernel: the copies are skipped): the named arrays as in the full run."""
    from warp_ep.batch import simulate
    from warp_ep.bench import bench_batch
    from warp_ep.models import get_model

    batch = bench_batch(get_model("humanoid"), 300, seed=6)
    for kernel in ("simd", "scalar"):
        run = dict(duration=0.3, record_every=30, device="cuda", kernel=kernel)
        full = simulate(batch, **run)
        hand = simulate(batch, outputs=("hand",), **run)
        assert np.array_equal(hand.hand, full.hand, equal_nan=True), kernel
        assert hand.q.shape == (300, 0, 33) and hand.energy.shape == (300, 0)
        energy = simulate(batch, outputs=("energy",), **run)
        assert np.array_equal(energy.energy, full.energy, equal_nan=True), kernel
