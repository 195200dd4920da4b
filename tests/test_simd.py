"""The engine's lane kernels (kernels/lanes.py, simd*.py; warp_ep/simd.py): lane algebra and
layout, 8 float32 lanes against one float64 lane (trajectories, EP schedule, status, ground
contact against the NumPy reference), lanes never mixing, the GPU's width and layout on the
CPU, scratch written before read, register caps and the cost model."""

import numpy as np
import pytest

from warp_ep import plan
from warp_ep.batch import (DIVERGED, RUNNING, Batch, Ground, forward_dynamics, rest_lengths,
                           simulate)
from warp_ep.bench import bench_batch
from warp_ep.errors import InputError
from warp_ep.models import get_model
from warp_ep.scene import FallTest, Scene
from warp_ep.simd import forward_dynamics_simd, from_lanes, to_lanes

from reference import forward_dynamics as reference_dynamics

HUMANOID = get_model("humanoid")
ARM = get_model("arm3")


def random_states(model, M, seed):
    rng = np.random.default_rng(seed)
    q = model.q_initial + 0.3 * rng.standard_normal((M, model.n_dof))
    qd = 0.5 * rng.standard_normal((M, model.n_dof))
    K = rng.uniform(0.5, 2.0, (M, model.n_springs)) * model.spring_stiffness
    B = rng.uniform(0.5, 2.0, (M, model.n_springs)) * model.spring_damping
    rest = rest_lengths(model, q + 0.1, K)
    return q, qd, rest, K, B


def test_lane_layout_round_trip_pads_with_a_real_instance():
    a = np.arange(13 * 2 * 3, dtype=np.float32).reshape(13, 2, 3)
    lanes = to_lanes(a, 8)
    assert lanes.shape == (2, 2, 3, 8)
    assert np.array_equal(lanes[1, ..., 5], a[0])  # lane 5 of group 1 is padding: instance 0
    assert np.array_equal(from_lanes(lanes, 13), a)


def test_lane_sincos_matches_libm():
    import warp as wp

    from warp_ep import simulator as sim
    from warp_ep.kernels import get_simd_kernels

    L = get_simd_kernels(8).lanes
    sim.warp()

    @wp.kernel(enable_backward=False)
    def sincos_kernel(x: wp.array(dtype=L.lane), s: wp.array(dtype=L.lane),
                      c: wp.array(dtype=L.lane)):
        i = wp.tid()
        sn, cs = L.sincos(x[i])
        s[i] = sn
        c[i] = cs

    x = np.linspace(-20.0, 20.0, 8 * 512).astype(np.float32).reshape(-1, 8)
    s = wp.zeros(len(x), dtype=L.lane)
    c = wp.zeros(len(x), dtype=L.lane)
    wp.launch(sincos_kernel, len(x), [wp.array(x, dtype=L.lane), s, c])
    x64 = x.astype(np.float64)
    assert np.abs(s.numpy() - np.sin(x64)).max() < 5e-7
    assert np.abs(c.numpy() - np.cos(x64)).max() < 5e-7


def test_float32_lanes_follow_the_float64_lane_over_one_second():
    """The bench start (random EPs, ramping springs), 13 humanoids (not a multiple of 8): the
    CPU's 8 float32 lanes against the float64 lane, the engine's two precisions (the float64
    lane itself is held to MuJoCo and the Lagrangian oracle, test_mujoco_parity.py and
    test_dynamics.py)."""
    batch = bench_batch(HUMANOID, 13, seed=3)
    ref64 = simulate(batch, duration=1.0, record_every=50, precision="float64")
    fast = simulate(batch, duration=1.0, record_every=50)
    assert np.abs(ref64.q[:, -1] - ref64.q[:, 0]).max() > 0.5  # the bodies really moved
    assert fast.q.shape == ref64.q.shape and np.isfinite(fast.q).all()
    assert np.abs(fast.q - ref64.q).max() < 2e-4
    assert np.abs(fast.qd - ref64.qd).max() < 2e-2
    assert np.abs(fast.hand - ref64.hand).max() < 1e-4
    assert np.abs(fast.energy - ref64.energy).max() < 1e-5 * np.abs(ref64.energy).max()
    assert np.array_equal(fast.status, ref64.status)
    assert np.array_equal(fast.ep_start_step, ref64.ep_start_step)


def test_ep_schedule_switches_alike_in_both_precisions():
    """Two EPs per arm reach, switched once ||q - q_EP|| < tol, with per-instance T and tol:
    the same switch steps (within a step) and settled flags in float32 as in float64."""
    rng = np.random.default_rng(5)
    N = 11
    targets = np.column_stack([rng.uniform(0.3, 0.55, N), rng.uniform(-0.4, 0.1, N)])
    ep1 = plan.minimum_energy_posture(ARM, targets).q
    ep0 = 0.5 * (ep1 + ARM.q_initial)
    batch = Batch.build(ARM, np.stack([ep0, ep1], axis=1), ramp_steps=rng.integers(50, 300, N),
                        switch_tol=rng.uniform(0.05, 0.2, N),
                        stiffness=rng.uniform(5e3, 2e4, (N, 3)))
    ref = simulate(batch, duration=1.5, record_every=10, precision="float64")
    fast = simulate(batch, duration=1.5, record_every=10)
    assert (ref.ep_start_step[:, 1] > 0).sum() >= N // 2  # the second EP was reached
    assert np.abs(fast.ep_start_step - ref.ep_start_step).max() <= 1
    assert np.array_equal(fast.status, ref.status)
    assert np.abs(fast.q - ref.q).max() < 1e-3


def test_a_diverging_lane_stops_alone():
    """Instance 3 (stiffness 1e9 N/m, far beyond dt = 1 ms stability) diverges: it is flagged,
    its later frames are NaN, and the other instances of its group and of the others are
    bitwise those of the same batch without it."""
    N = 12
    batch = bench_batch(ARM, N, seed=1)
    K = batch.stiffness.copy()
    K[3] = 1e9
    bad = Batch.build(ARM, batch.ep_q, stiffness=K, ramp_steps=batch.ramp_steps)
    good = bad.select(np.r_[0:3, 4:N])
    run_bad = simulate(bad, duration=0.3, record_every=5)
    run_good = simulate(good, duration=0.3, record_every=5)
    assert run_bad.status[3] == DIVERGED
    assert (run_bad.status[np.r_[0:3, 4:N]] != DIVERGED).all()
    assert np.isnan(run_bad.q[3, -1]).all() and np.isfinite(run_bad.q[3, 0]).all()
    others = np.r_[0:3, 4:N]
    for name in ("q", "qd", "hand", "energy"):
        assert np.array_equal(getattr(run_bad, name)[others], getattr(run_good, name)), name
    one_lane = simulate(bad, duration=0.3, record_every=5, precision="float64")
    assert one_lane.status[3] == DIVERGED  # and at one lane per thread, stopped at that frame
    assert np.array_equal(np.isnan(one_lane.q), np.isnan(run_bad.q))


@pytest.mark.parametrize("N", [1, 7, 9])
def test_batch_sizes_not_a_multiple_of_the_width(N):
    """Each instance's result does not depend on the batch it runs in (padding is never
    written out, lanes never mix)."""
    full = bench_batch(HUMANOID, 16, seed=4)
    ref = simulate(full, duration=0.05, record_every=10)
    part = simulate(full.select(slice(0, N)), duration=0.05, record_every=10)
    assert part.q.shape[0] == N
    assert np.array_equal(part.q, ref.q[:N])
    assert np.array_equal(part.energy, ref.energy[:N])


def test_two_workers_give_the_one_process_result():
    batch = bench_batch(ARM, 21, seed=6)
    one = simulate(batch, duration=0.1, record_every=10)
    two = simulate(batch, duration=0.1, record_every=10, workers=2)
    assert np.array_equal(one.q, two.q)


WALKER = get_model("humanoid-walk")


@pytest.mark.parametrize("precision, tolerance", [("float64", 1e-8), ("float32", 2e-3)])
def test_ground_contact_accelerations_match_the_numpy_reference(precision, tolerance):
    """Planar base, feet pressed up to 5 cm into the floor: Hunt-Crossley normal forces and
    cone-clipped stiction forces (anchors at the world origin) in the engine's ABA against the
    NumPy Lagrangian with the same contact law written independently (tests/reference.py);
    tolerance relative to the largest qdd."""
    rng = np.random.default_rng(0)
    M = 13
    q, qd, rest, K, B = random_states(WALKER, M, seed=7)
    q[:, 1] = rng.uniform(-0.05, 0.0, M)  # slide z of the base
    ground = Ground()
    lanes = forward_dynamics(WALKER, q, qd, rest, K, B, precision=precision, ground=ground)
    free = forward_dynamics(WALKER, q, qd, rest, K, B, precision="float64")
    expected = np.array([reference_dynamics(WALKER, q[i], qd[i], rest[i], K[i], B[i],
                                            ground=ground) for i in range(M)])
    assert np.abs(expected - free).max() > 1e3  # the contacts matter
    scale = np.abs(expected).max()
    assert np.abs(lanes - expected).max() < tolerance * scale


def test_walker_standing_on_the_ground_alike_in_both_precisions():
    """The walker dropped onto its feet with its start posture as EP, 9 instances, 0.5 s,
    float32 against float64. For the first 25 ms (frames 0 and 1) the feet settle
    onto the floor smoothly and q is held to float32 round-off (measured 1.9e-5 rad for both
    float32 paths; bound three times that). Then toes touch down and loaded contacts switch
    between stiction and sliding (from 31 ms on), which amplifies round-off differently on
    every CPU (a toe touches a step earlier or later), so the stance over the last 75 ms
    (frames 17-20; a walker or two still rock on their feet) is compared by population means:
    status (all standing), the posture (each coordinate's mean), the pelvis height and the
    floor's total normal force on the feet, which carries the weight. Tolerances are about
    three times the largest difference between either float32 path and float64 in 20
    round-off realizations (joint angles of q0 shifted by about k 1e-6 rad): 6.8e-5 rad,
    1.0e-6 m, 3.1e-5 of the load; a 10 % stiffer floor in the lane path moves them by 5.1e-4
    rad, 1.7e-4 m and 9e-4 (and the first 25 ms by 7.4e-4 rad)."""
    N = 9
    q0 = np.broadcast_to(WALKER.q_initial, (N, WALKER.n_dof)).copy()
    q0[:, 2:] += np.random.default_rng(1).normal(scale=0.01, size=(N, WALKER.n_dof - 2))
    batch = Batch.build(WALKER, q0, q_initial=q0, ramp_steps=100)
    run = dict(scene=Scene(ground=Ground(), fall=FallTest("pelvis", 0.3)), duration=0.5,
               record_every=25)
    ref = simulate(batch, precision="float64", **run)
    fast = simulate(batch, **run)
    assert np.abs(fast.q[:, :2] - ref.q[:, :2]).max() < 6e-5
    assert (ref.status == RUNNING).all() and (fast.status == RUNNING).all()
    stance = slice(-4, None)
    posture, posture_ref = (t.q[:, stance].mean(axis=(0, 1)) for t in (fast, ref))
    assert np.abs(posture - posture_ref).max() < 2e-4
    z = WALKER.dof_index("base_z")
    assert abs(posture[z] - posture_ref[z]) < 3e-6
    assert np.nanmin(fast.contact_force[:, stance]) >= 0
    load, load_ref = (np.nansum(t.contact_force[:, stance], axis=2).mean() for t in (fast, ref))
    weight = WALKER.body_mass.sum() * 9.81
    assert abs(load_ref - weight) < 0.01 * weight  # standing on its feet
    assert abs(load - load_ref) < 1e-4 * load_ref


def test_falls_are_flagged_per_lane():
    """No ground: the walker falls freely. Instances 0-4 start 0.5 m higher, so in 0.1 s only
    instances 5-9 drop their pelvis 1 cm (after about 45 ms) and are flagged FALLEN, at the
    same frame as in float64; the lanes beside them run on. Without contact the fall
    is smooth, so the frames are compared exactly: the step that crosses the fall height
    starts 0.29 mm above it and ends 0.16 mm below (float64), far beyond float32 round-off
    (1e-7 m)."""
    N = 10
    q0 = np.broadcast_to(WALKER.q_initial, (N, WALKER.n_dof)).copy()
    q0[:5, 1] = 0.5  # base slide z
    batch = Batch.build(WALKER, q0, q_initial=q0)
    hip = WALKER.meta["hip_height_m"]
    run = dict(scene=Scene(fall=FallTest("pelvis", hip - 0.01)), duration=0.1, record_every=5)
    ref = simulate(batch, precision="float64", **run)
    fast = simulate(batch, **run)
    assert (fast.status[5:] == 3).all() and (fast.status[:5] == 0).all()
    assert np.array_equal(fast.status, ref.status)
    assert np.array_equal(np.isnan(fast.q), np.isnan(ref.q))
    assert np.abs(fast.q[:5] - ref.q[:5]).max() < 1e-4


def test_bench_names_the_kernel_that_ran():
    from warp_ep.bench import bench_case

    fast = bench_case("arm3", batch=20, steps=20, repeats=1)
    assert fast["kernel"] == "lanes8" and fast["instance_steps_per_s"] > 0
    rk4 = bench_case("arm3", batch=20, steps=20, repeats=1, integrator="rk4",
                     precision="float64")
    assert rk4["kernel"] == "lanes1"
    two = bench_case("arm3", batch=20, steps=20, repeats=1, workers=2)
    assert two["kernel"] == "lanes8" and two["pool_seconds"] >= two["seconds"] > 0
    for case in (fast, rk4, two):  # the time-stepping launches are part of the whole call
        assert 0 < case["kernel_seconds"] < case["seconds"]
        assert case["kernel_instance_steps_per_s"] > case["instance_steps_per_s"]


def test_bench_against_mujoco_gives_both_ratios():
    """--vs-mujoco: the whole call's ratio and the launches' (like for like with MuJoCo's timed
    steps), each against the same MuJoCo rate."""
    pytest.importorskip("mujoco")
    from warp_ep.bench import bench_case

    case = bench_case("arm3", batch=16, steps=20, repeats=1, vs_mujoco=True)
    rate = case["mujoco_instance_steps_per_s"]
    assert case["mujoco_engine"] == "rollout" and rate > 0
    assert case["ratio"] == pytest.approx(case["instance_steps_per_s"] / rate)
    assert case["kernel_ratio"] == pytest.approx(case["kernel_instance_steps_per_s"] / rate)
    assert case["kernel_ratio"] > case["ratio"]


def test_only_the_shipped_lane_widths_are_built():
    """8 lanes (the CPU's AVX2 / AVX-512 registers of float32) and 1 (CUDA, float64)."""
    from warp_ep.kernels import SIMD_WIDTHS, get_simd_kernels

    assert SIMD_WIDTHS == (1, 8)
    with pytest.raises(ValueError, match="width"):
        get_simd_kernels(4)


@pytest.mark.parametrize("width, layout", [(1, "body-major"), (1, "instance-major")])
def test_the_gpu_lane_width_and_layout_give_the_cpu_trajectory(width, layout, monkeypatch):
    """CUDA runs the lane kernel with one lane per thread and the group axis innermost in
    memory (warp_ep/simd.py CUDA_WIDTH, simulator.layout_for); the same width and layout on the
    CPU give the width-8 trajectory bit for bit (lanes never mix)."""
    import warp_ep.simd as simd_module
    from warp_ep.simulator import forced_layout

    batch = bench_batch(get_model("humanoid-walk"), 11, seed=5)
    on_ground = Scene(ground=Ground())
    ref = simulate(batch, on_ground, duration=0.4, record_every=40)
    monkeypatch.setattr(simd_module, "DEFAULT_WIDTH", width)
    with forced_layout(layout):
        other = simulate(batch, on_ground, duration=0.4, record_every=40)
    assert np.abs(ref.q[:, -1] - ref.q[:, 0]).max() > 0.1
    assert np.isfinite(ref.contact_force).any() and (np.nan_to_num(ref.contact_force) > 0).any()
    for field in ("q", "qd", "hand", "energy", "contact_force", "status", "ep_start_step"):
        assert np.array_equal(getattr(other, field), getattr(ref, field), equal_nan=True), field


@pytest.mark.parametrize("width,layout", [(8, "instance-major"), (1, "body-major")])
def test_lane_kernels_never_read_scratch_they_did_not_write(width, layout, monkeypatch):
    """The lane scratch is left as allocated (simd.SCRATCH_FILL None: zeroing 0.7 GB at 65536
    humanoids took 0.34 s). Filled with NaN instead, every read of a value not written earlier
    in the same step would show: trajectories (humanoid, arm3 with muscle and with joint
    springs, the walker on the ground) and accelerations must be those of zeroed scratch, bit for
    bit, at the CPU's width and at the GPU's (one lane, group axis innermost)."""
    import warp_ep.simd as simd_module
    from warp_ep.simulator import forced_layout

    monkeypatch.setattr(simd_module, "DEFAULT_WIDTH", width)
    arm_joint = Batch.build(ARM, bench_batch(ARM, 11, seed=2).ep_q, stiffness=10.0,
                            damping=1.0, spring_mode="joint", rest_mode="kinematic")
    cases = [(bench_batch(HUMANOID, 11, seed=2), None), (bench_batch(ARM, 11, seed=2), None),
             (arm_joint, None), (bench_batch(get_model("humanoid-walk"), 11, seed=2), Ground())]
    with forced_layout(layout):
        for batch, ground in cases:
            model, spring_mode = batch.model, batch.spring_mode
            q, qd, rest, K, B = random_states(model, 9, seed=4)
            runs, accelerations = [], []
            for fill in (0.0, float("nan")):
                monkeypatch.setattr(simd_module, "SCRATCH_FILL", fill)
                runs.append(simulate(batch, Scene(ground=ground), duration=0.25,
                                     record_every=25))
                accelerations.append(forward_dynamics_simd(model, q, qd, rest, K, B,
                                                           spring_mode=spring_mode,
                                                           width=width))
            zeroed, nan_filled = runs
            assert (zeroed.status != DIVERGED).all(), (model.name, spring_mode)
            for field in ("q", "qd", "hand", "energy", "status", "contact_force"):
                assert np.array_equal(getattr(nan_filled, field), getattr(zeroed, field),
                                      equal_nan=True), (model.name, spring_mode, field)
            assert np.isfinite(accelerations[0]).all()
            assert np.array_equal(accelerations[1], accelerations[0]), (model.name, spring_mode)


@pytest.mark.parametrize("link_frame", [True, False])
def test_chain_handover_gives_the_accelerations_of_the_scratch_route(link_frame):
    """A chain link hands its values on to its child in registers; without the hand-over every
    value goes through scratch. The same accelerations bit for bit, in both one-lane kernels."""
    from warp_ep.simd import _chain_child

    assert _chain_child(HUMANOID, "cpu").numpy().any()  # (the humanoid has chains to hand over)
    assert not _chain_child(HUMANOID, "cpu", handover=False).numpy().any()
    q, qd, rest, K, B = random_states(HUMANOID, 9, seed=3)
    on = forward_dynamics_simd(HUMANOID, q, qd, rest, K, B, width=1, link_frame=link_frame)
    off = forward_dynamics_simd(HUMANOID, q, qd, rest, K, B, width=1, link_frame=link_frame,
                                chain_handover=False)
    assert np.isfinite(on).all()
    assert np.array_equal(off, on)


def test_cuda_register_caps_of_the_one_lane_time_steps():
    """The one-lane time steps' register caps on CUDA (128 for the link-frame kernel and for
    the world-frame one that the contact models take: measured best on an H100), each kernel
    in its own module; at 8 lanes (CPU) one module serves both."""
    from warp_ep.kernels import get_simd_kernels, simd_step

    assert simd_step.cuda_register_cap() == simd_step.CUDA_MAX_REGISTERS == 128
    assert simd_step.cuda_register_cap(world_frame=True) == simd_step.CUDA_MAX_REGISTERS_WORLD == 128
    K = get_simd_kernels(1)
    assert K.step.simulate.options["cuda_max_registers"] == simd_step.CUDA_MAX_REGISTERS
    assert K.step_world.simulate.options["cuda_max_registers"] == simd_step.CUDA_MAX_REGISTERS_WORLD
    assert K.step_world.simulate.module.name == K.step.simulate.module.name + "_world"
    assert get_simd_kernels(8).step_world is get_simd_kernels(8).step  # 8 lanes: one module


def test_the_contact_models_time_step_is_the_world_frame_kernel(monkeypatch):
    """At one lane per thread (CUDA) a model with ground contact takes the world-frame time step
    (module ``_world``: the width-8 source); run here in the GPU's width
    and layout it gives the width-8 walk bit for bit, and the link-frame kernel is not used."""
    import warp_ep.simd as simd_module
    from warp_ep.kernels import get_simd_kernels
    from warp_ep.simulator import forced_layout

    batch = bench_batch(get_model("humanoid-walk"), 5, seed=5)
    on_ground = Scene(ground=Ground())
    ref = simulate(batch, on_ground, duration=0.3, record_every=30)
    K = get_simd_kernels(1)
    monkeypatch.setattr(simd_module, "DEFAULT_WIDTH", 1)
    monkeypatch.setattr(K, "step", None)  # the link-frame kernel: must not be reached
    with forced_layout("body-major"):
        other = simulate(batch, on_ground, duration=0.3, record_every=30)
    assert np.isfinite(ref.contact_force).any()
    for field in ("q", "qd", "contact_force", "status", "ep_start_step"):
        assert np.array_equal(getattr(other, field), getattr(ref, field), equal_nan=True), field


def test_cost_model_counts_the_chain_links_the_kernel_hands_over():
    """benchmarks/cost_model.py counts the hand-over's savings from the topology on its own
    (docs/performance.md quotes it); it must name the same links as warp_ep.simd._chain_child,
    and the hand-over must lower the one-lane byte count."""
    import importlib.util
    from pathlib import Path

    from warp_ep.simd import _chain_child

    path = Path(__file__).parents[1] / "benchmarks" / "cost_model.py"
    spec = importlib.util.spec_from_file_location("cost_model", path)
    cost_model = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(cost_model)
    for name in ("arm3", "humanoid", "humanoid-walk"):
        model = get_model(name)
        counted = cost_model.count(model)
        flags = _chain_child(model, "cpu").numpy()
        assert counted["chained_links"] == int(flags.sum()), name
        assert counted["bytes_lanes_cuda"] < counted["bytes_lanes_cuda_no_chain"], name


def _arm_with_an_antagonist():
    """arm3 plus a second (extensor-side) spring across the elbow: the one-lane tree pass
    applies one spring per body, so it leaves this one to apply_springs."""
    from warp_ep.models.builder import ModelBuilder

    b = ModelBuilder("arm3_biarticular")
    for k in range(ARM.n_dof):
        b.add_body(f"link{k}", int(ARM.parent[k]), axis=ARM.joint_axis[k],
                   pos=ARM.joint_pos[k], limits=(ARM.joint_lower[k], ARM.joint_upper[k]),
                   mass=ARM.body_mass[k], com=ARM.body_com[k], inertia=ARM.body_inertia[k],
                   q_initial=ARM.q_initial[k])
    for k in range(ARM.n_springs):
        b.add_spring(f"s{k}", int(ARM.spring_body_a[k]), ARM.spring_point_a[k],
                     int(ARM.spring_body_b[k]), ARM.spring_point_b[k],
                     ARM.spring_stiffness[k], ARM.spring_damping[k])
    flip = np.array([1.0, 1.0, -1.0])  # the other side of the segments
    b.add_spring("elbow_extensor", 0, ARM.spring_point_a[1] * flip, 1,
                 ARM.spring_point_b[1] * flip, ARM.spring_stiffness[1], ARM.spring_damping[1])
    return b.build(end_effector=("link2", (0.2, 0.0, 0.0)), check_springs=False)


def test_the_one_lane_tree_pass_gives_the_separate_passes_accelerations():
    """At one lane per thread (CUDA; the world-frame kernel, which the models with ground
    contact take, tests/test_simd_link.py holds the link-frame one) kinematics, velocities and each body's spring to its parent
    run in one pass (simd.tree_pass), other springs in apply_springs; at 8 lanes (CPU) all in
    separate passes; at one lane a chain link also hands its values on in registers. Same
    arithmetic in the same order: identical accelerations, with and without a second spring on
    one joint, and close to the float64 ABA."""
    from warp_ep.simd import _chain_child, _springs_in_tree_pass

    arm2 = _arm_with_an_antagonist()
    # the chain links whose values the one-lane kernel hands on in registers (the humanoid's
    # arm, leg, spine and finger chains; the arm's shoulder and elbow), so the comparison below
    # runs that path
    chained = {m.name: _chain_child(m, "cpu").numpy() for m in (HUMANOID, ARM)}
    assert chained["arm3"].tolist() == [1, 1, 0]
    assert chained["humanoid"].sum() == 23
    for b in np.flatnonzero(chained["humanoid"]):
        assert np.flatnonzero(HUMANOID.parent == b).tolist() == [b + 1]
    for model in (HUMANOID, ARM, arm2):
        body_spring, in_pass = (a.numpy() for a in _springs_in_tree_pass(model, "muscle", "cpu"))
        first = np.array([k == np.flatnonzero(model.spring_body_b == model.spring_body_b[k])[0]
                          for k in range(model.n_springs)])  # every spring spans one joint
        assert np.array_equal(in_pass == 1, first)
        assert np.array_equal(body_spring[model.spring_body_b[first]], np.flatnonzero(first))
        q, qd, rest, K, B = random_states(model, 11, seed=4)
        one = forward_dynamics_simd(model, q, qd, rest, K, B, width=1, link_frame=False)
        eight = forward_dynamics_simd(model, q, qd, rest, K, B, width=8)
        assert np.array_equal(one, eight)
        ref = forward_dynamics(model, q, qd, rest, K, B, precision="float64")
        assert np.abs(one - ref).max() < 1e-3 * np.abs(ref).max()
    assert not _springs_in_tree_pass(arm2, "muscle", "cpu")[1].numpy()[-1]
    assert not _springs_in_tree_pass(ARM, "joint", "cpu")[1].numpy().any()
    # the second spring matters: without it the accelerations differ
    q, qd, rest, K, B = random_states(arm2, 5, seed=1)
    K[:, -1] = 0.0
    B[:, -1] = 0.0
    weak = forward_dynamics_simd(arm2, q, qd, rest, K, B, width=1)
    q, qd, rest, K, B = random_states(arm2, 5, seed=1)
    assert np.abs(weak - forward_dynamics_simd(arm2, q, qd, rest, K, B, width=1)).max() > 1e-2
