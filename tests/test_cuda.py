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



@pytest.mark.parametrize("precision", ["float32", "float64"])
def test_cuda_layouts_are_bit_identical(precision):
    """CUDA uses the body-major layout by default; instance-major must give the same numbers
    (the same kernels, only the strides differ), in both precisions."""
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
                                    record_every=30, device="cuda", precision=precision)
    a, b = runs["instance-major"], runs["body-major"]
    assert np.isfinite(a.q).all(axis=(1, 2)).mean() > 0.9 and np.nanmax(a.contact_force) > 0
    for name in ("q", "qd", "energy", "contact_force", "status"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name), name)


def test_cuda_walking_rule_and_grasp_match_cpu_float64():
    """The state-dependent gait EPs with ground contact, and the grasp (free cylinder, object
    contacts), on the GPU against the CPU in float64. Contact chatter amplifies rounding
    differences (FMA contraction differs between the compilers) about 100-fold per 10 ms
    (measured on an H100: 1e-15 rad at 10 ms, 1e-5 at 60 ms; base x of one walker of three
    0.070 m apart after 1 s on an H200), so the walks are compared trajectory by trajectory
    only until the feet first touch the floor (5.5 ms in), within 1e-9 rad and 1e-6 rad/s,
    and after that by their gait statistics, 16 walkers over 4 s (tests/walk_stats.py: the
    tolerances were set from the CPU's float32-float64 differences, far above float64's
    own); the grasps by what they are for: they lift the cylinder as high."""
    from walk_stats import assert_same_gait, assert_same_until_contact, perturbed_walkers
    from warp_ep.grasp import run_grasp
    from warp_ep.models import get_model
    from warp_ep.walk import run_walk

    params = perturbed_walkers(16)
    kw = dict(model=get_model("humanoid-walk"), dt=5e-4, precision="float64")
    start = dict(duration=0.01, record_every=1, **kw)
    cpu = run_walk(params, device="cpu", **start).trajectory
    gpu = run_walk(params, device="cuda", **start).trajectory
    assert_same_until_contact(gpu, cpu, q_tolerance=1e-9, qd_tolerance=1e-6)
    walk = dict(duration=4.0, record_every=20, **kw)
    assert_same_gait(run_walk(params, device="cuda", **walk),
                     run_walk(params, device="cpu", **walk))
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
    kernel on the CPU (8 lanes per thread), 1 s of the bench start; the random walkers'
    contacts are chaotic, so they are compared trajectory by trajectory only before the first
    impacts, then by statistics (below)."""
    from warp_ep.batch import DIVERGED, simulate
    from warp_ep.bench import bench_batch, bench_scene
    from warp_ep.models import get_model

    model = get_model(model_name)
    batch = bench_batch(model, 512, seed=2)
    run = dict(scene=bench_scene(model), duration=1.0, record_every=100)
    cpu = simulate(batch, device="cpu", **run)
    gpu = simulate(batch, device="cuda", **run)
    table = np.zeros((4, 4), dtype=int)  # rows: CPU status, columns: CUDA status
    np.add.at(table, (cpu.status, gpu.status), 1)
    print(model_name, "status CPU (rows) x CUDA (columns), running/settled/diverged/fallen:",
          table.tolist())
    # Away from divergence the devices agree on every status; the marginal instances of the
    # random walker batch are the exception: nvcc contracts a * b + c into FMAs where the CPU
    # compiler does not, and a walker on the edge of diverging (random EPs, chattering contacts)
    # may diverge on one device only (H100 and H200: 34 of 512 diverged on the CPU, 29 on CUDA,
    # 24 on both)
    diverged = (cpu.status == DIVERGED) | (gpu.status == DIVERGED)
    assert (cpu.status == gpu.status)[~diverged].all()
    n_diverged = ((cpu.status == DIVERGED).sum(), (gpu.status == DIVERGED).sum())
    if model_name == "humanoid":
        assert diverged.sum() == 0
    else:
        # which walker diverges is as chaotic as the rest (on the CPU the lane path against
        # float64 in three round-off realizations: 22-26 diverged on both of 40-46 on either),
        # so only the counts are compared (those differed by up to 7 there)
        assert abs(n_diverged[0] - n_diverged[1]) <= 0.03 * len(cpu.status)
    ok = ~diverged
    assert ok.mean() > 0.85

    def gap(a, b):  # per instance (of ok): the largest coordinate difference over the frames
        return np.abs(a.q[ok] - b.q[ok]).max(axis=(1, 2))

    if model_name == "humanoid":  # no contact: every instance close (H100 and H200: 3.2e-5 max)
        to_cpu = gap(gpu, cpu)
        print(model_name, "|q_gpu - q_cpu| median / 90 % / max:",
              np.quantile(to_cpu, [0.5, 0.9, 1]))
        assert to_cpu.max() < 2e-4
        assert np.median(to_cpu) < 1e-5
        energy_gap = np.abs(gpu.energy[ok] - cpu.energy[ok]).max(axis=1)
        assert np.median(energy_gap) < 1e-5 * np.abs(cpu.energy).max()
        return
    # The random walkers fall onto the floor (their feet touch it from the second step): from
    # about 20 ms on, impacts and stick-slip switches make them chaotic (on the CPU the lane
    # and the scalar float32 paths part from float64 by 5.5e-5 rad at 20 ms, 3e-2 at 30 ms,
    # 0.25 rad for one walker in ten after 1 s; a 10 % stiffer floor in the lane path moved
    # them no further). So they are compared trajectory by trajectory over the first 15 ms,
    # where both CPU float32 paths are within 4e-5 rad of float64 (bound 2e-4: two float32
    # paths may err in opposite directions; a 10 % stiffer floor: 2.7e-4 at 15 ms), and after
    # that by what the population does: the statuses above, and the mean posture and
    # mechanical energy after 1 s (CPU float32 paths against float64, three round-off
    # realizations: at most 0.037 rad and 19 J apart, of about 565 J; bounds 0.1 rad, 60 J).
    early = dict(scene=bench_scene(model), duration=0.015, record_every=1)
    cpu0 = simulate(batch, device="cpu", **early)
    gpu0 = simulate(batch, device="cuda", **early)
    assert np.abs(gpu0.q - cpu0.q).max() < 2e-4
    posture = np.abs(gpu.q[ok, -1].mean(axis=0) - cpu.q[ok, -1].mean(axis=0)).max()
    energy = abs(gpu.energy[ok, -1].mean() - cpu.energy[ok, -1].mean())
    print(model_name, "population mean posture and energy apart:", posture, energy)
    assert posture < 0.1 and energy < 60.0


def test_cuda_outputs_bring_back_only_the_named_frames():
    """simulate(outputs=...) on CUDA (the recorder skips qd and the rest lengths; the copies
    are skipped), in both precisions: the named arrays as in the full run."""
    from warp_ep.batch import simulate
    from warp_ep.bench import bench_batch
    from warp_ep.models import get_model

    batch = bench_batch(get_model("humanoid"), 300, seed=6)
    for precision in ("float32", "float64"):
        run = dict(duration=0.3, record_every=30, device="cuda", precision=precision)
        full = simulate(batch, **run)
        hand = simulate(batch, outputs=("hand",), **run)
        assert np.array_equal(hand.hand, full.hand, equal_nan=True), precision
        assert hand.q.shape == (300, 0, 33) and hand.energy.shape == (300, 0)
        energy = simulate(batch, outputs=("energy",), **run)
        assert np.array_equal(energy.energy, full.energy, equal_nan=True), precision
