"""The gait features on the CPU SIMD fast path (kernels/simd_step.py, simd_gait.py): EP hold
times, cyclic schedules, push-offs, the floating origin and the walking balance rule, held to
the scalar kernel on the same batches.

Tolerances: both float32 paths round differently (the lane path has fused multiply-adds and
polynomial sin / cos), so q is compared with the scalar float64 path, and the lane path's error
is held to a small multiple of the scalar float32 path's own error against float64; discrete
events (EP start steps, status, the frames where a lane stopped) must agree with the scalar
float32 path exactly."""

from dataclasses import replace

import numpy as np

from warp_ep import plan
from warp_ep.batch import FALLEN, RUNNING, Batch, Ground, simulate
from warp_ep.models import get_model
from warp_ep.scene import FallTest, Scene
from warp_ep.scores.gait import heel_strikes
from warp_ep.simd import choose_kernel, simulate_simd
from warp_ep.walk import WALK_PARAMS, foot_contacts, run_walk, walk_batch

ARM = get_model("arm3")
WALKER = get_model("humanoid-walk")


def three_paths(batch, **run):
    """(lane float32, scalar float32, scalar float64) trajectories of the same run."""
    return (simulate(batch, kernel="simd", **run), simulate(batch, kernel="scalar", **run),
            simulate(batch, kernel="scalar", precision="float64", **run))


def test_cyclic_schedule_with_hold_times_switches_like_the_scalar_path():
    """arm3, 11 instances: EP 0 and 2 switch on ||q - q_EP|| < tol, EP 1 after a hold time of
    100-400 steps; two of three instances then cycle back to EP 1, the rest stop at EP 2.
    Over 3 s the cycling arms pass their EPs 5-10 times: the same start steps as the scalar
    path, q within float32 round-off of the float64 path."""
    rng = np.random.default_rng(5)
    N = 11
    targets = np.column_stack([rng.uniform(0.3, 0.55, N), rng.uniform(-0.4, 0.1, N)])
    ep1 = plan.minimum_energy_posture(ARM, targets).q
    ep0 = 0.5 * (ep1 + ARM.q_initial)
    ep2 = np.broadcast_to(ARM.q_initial, ep1.shape)
    batch = Batch.build(ARM, np.stack([ep0, ep1, ep2], axis=1),
                        ramp_steps=rng.integers(50, 300, (N, 3)),
                        switch_tol=rng.uniform(0.05, 0.2, N),
                        stiffness=rng.uniform(5e3, 2e4, (N, 3)))
    hold = np.zeros((N, 3), dtype=int)
    hold[:, 1] = rng.integers(100, 400, N)
    cycling = np.arange(N) % 3 != 0
    batch = replace(batch, ep_hold_steps=hold, cycle_start=np.where(cycling, 1, -1))
    fast, ref32, ref64 = three_paths(batch, duration=3.0, record_every=10)
    assert (ref32.ep_start_step[cycling, 1] > 2000).all()  # EP 1 was set again, late
    assert np.array_equal(fast.ep_start_step, ref32.ep_start_step)
    assert np.array_equal(fast.status, ref32.status)
    float32_error = np.abs(ref32.q - ref64.q).max()
    assert np.abs(fast.q - ref64.q).max() <= 2 * float32_error + 1e-5


def standing_pushers(N=11, push=None):
    """The walking schedule (hold times, cycle, push-offs at heel contact) without the balance
    rule, on walkers that start still: they stand on their feet, swing their arms through the
    cycle, and each right (left) heel contact lengthens the left (right) ankle spring."""
    push = np.linspace(0.0, 0.01, N) if push is None else push
    batch = walk_batch(WALKER, {"speed0": np.zeros(N), "lean": np.linspace(2.0, 2.2, N),
                                "push": push}, dt=5e-4)
    return replace(batch, gait=None)


STAND = dict(scene=Scene(ground=Ground(), fall=FallTest("pelvis", 0.55)), dt=5e-4,
             record_every=20)


def test_push_offs_fire_and_fall_like_the_scalar_path():
    """2 s: the hold-time cycle advances at the same steps, the pushes tip the walkers with the
    larger pushes over (FALLEN as in the scalar path), and before the first fall q stays
    within float32 round-off of the float64 path. The impacts (touchdowns, the fall) are
    sensitive to rounding, as in test_simd's standing walker, so the bound is twice the scalar
    float32 path's own error, and the frame where a fallen walker's pelvis crosses the fall
    height may differ by one (10 ms; the two float32 paths do differ there by one)."""
    batch = standing_pushers()
    fast, ref32, ref64 = three_paths(batch, duration=2.0, **STAND)
    assert (ref32.status[:3] == 0).all() and (ref32.status[4:] == FALLEN).all()
    assert np.array_equal(fast.status, ref32.status)
    assert np.array_equal(fast.ep_start_step, ref32.ep_start_step)
    fall_frame = {name: np.isnan(run.q[:, :, 0]).argmax(axis=1)
                  for name, run in (("fast", fast), ("32", ref32), ("64", ref64))}
    assert np.abs(fall_frame["fast"] - fall_frame["32"]).max() <= 1
    upright = slice(0, fall_frame["64"][ref64.status == FALLEN].min() - 1)
    error = np.abs(fast.q[:, upright] - ref64.q[:, upright]).max()
    assert error <= 2 * np.abs(ref32.q[:, upright] - ref64.q[:, upright]).max() + 1e-4
    unpushed = simulate(replace(batch, push_amount=np.zeros(len(batch))), kernel="simd",
                        duration=2.0, **STAND)
    assert (unpushed.status == 0).all()  # without the pushes every walker stands


def test_the_floating_origin_on_lanes():
    """The planar humanoid thrown forward and backward (test_floating_origin's flying
    humanoid, float32): the lane path moves the origin as the scalar path does (three shifts
    each way), records the slide with the origin added, and stays within float32 round-off of
    the float64 path."""
    q0 = np.tile(WALKER.q_initial, (2, 1))
    q0[:, WALKER.dof_index("base_z")] = 1.0
    qd0 = np.zeros_like(q0)
    qd0[:, WALKER.dof_index("base_x")] = [3.0, -2.5]
    qd0[:, WALKER.dof_index("pelvis")] = 0.5
    ep = np.tile(WALKER.q_initial, (2, 1))
    ep[:, WALKER.dof_index("r_hip")] = 0.4
    batch = Batch.build(WALKER, ep, q_initial=q0, qd_initial=qd0, ramp_steps=300)
    fast, ref32, ref64 = three_paths(batch, duration=1.0, dt=5e-4, record_every=20)
    x = fast.q[:, :, WALKER.dof_index("base_x")]
    assert x[0, -1] > 2.9 and x[1, -1] < -2.4
    lanes = simulate_simd(batch, fast.ep_rest_length, fast.initial_rest_length, steps=2000,
                          dt=5e-4, record_every=20, max_speed=1e3)
    assert lanes["origin"].tolist() == [2.0, -2.0]  # shifted at +-1 m: x 2.9 -> 0.9 + 2
    assert np.array_equal(lanes["q"], fast.q)
    assert np.abs(fast.q - ref64.q).max() <= 2 * np.abs(ref32.q - ref64.q).max() + 1e-5
    assert np.abs(fast.hand - ref32.hand).max() < 1e-4


def perturbed_walkers(N=11, seed=1):
    """The shipped walking parameters (stage 9, sweeps/walk_defaults.json) in instance 0, the
    others with start speed, foot placement gain, swing angle and push perturbed by ~3 % and
    shorter least swing times (down to 80 ms), so that their reach phases end on the swing
    foot's touchdown rather than on time."""
    rng = np.random.default_rng(seed)
    params = {k: WALK_PARAMS[k][0] * (1 + 0.03 * rng.standard_normal(N))
              for k in ("speed0", "c_d", "swing_hip", "push")}
    params["min_swing_time"] = np.linspace(WALK_PARAMS["min_swing_time"][0], 0.08, N)
    for name, values in params.items():
        values[0] = WALK_PARAMS[name][0]
    return params


def test_walking_with_the_balance_rule_matches_the_scalar_path():
    """11 walkers (not a multiple of 8), 3 s at dt = 0.5 ms: all walk on both paths; the same
    step count, heel strikes within one 10 ms frame of the scalar float32 path's; EP start
    steps (phase changes on phase time and on touchdown) equal to the scalar float32 path's
    where that path and the float64 one agree, within 8 steps (4 ms) elsewhere: a touchdown
    is a threshold crossing of a foot falling ~0.25 mm per step, which float32 round-off moves
    by a few steps (the scalar float32 and float64 paths differ by up to 5). q against the
    float64 path over the first second: every impact (the drop onto the feet, each
    touchdown) amplifies round-off, in either float32 path at random, so the lane path's RMS
    error per walker is held to twice the scalar float32 path's largest, its median to twice
    the scalar float32 path's median, and its largest error to twice the scalar float32
    path's largest."""
    params = perturbed_walkers()
    run = dict(duration=3.0, dt=5e-4, record_every=20)
    fast = run_walk(params, kernel="simd", **run)
    ref32 = run_walk(params, kernel="scalar", **run)
    ref64 = run_walk(params, kernel="scalar", precision="float64", **run)
    assert (ref32.trajectory.status == RUNNING).all()
    assert np.array_equal(fast.trajectory.status, ref32.trajectory.status)
    assert np.array_equal(fast.scores["steps"], ref32.scores["steps"])
    assert ref32.scores["steps"].min() >= 7
    feet_fast = foot_contacts(fast.model, fast.trajectory)
    feet_ref = foot_contacts(ref32.model, ref32.trajectory)
    for i in range(len(feet_ref)):
        for foot in range(2):
            strikes = heel_strikes(feet_fast[i, :, foot])
            expected = heel_strikes(feet_ref[i, :, foot])
            assert len(strikes) == len(expected) and np.abs(strikes - expected).max() <= 1
    start = fast.trajectory.ep_start_step
    start32, start64 = ref32.trajectory.ep_start_step, ref64.trajectory.ep_start_step
    assert len(np.unique(start32[:, 1])) > 5  # the touchdowns differ between walkers
    robust = (start32 == start64).all(axis=1)
    assert robust.sum() >= 6 and np.array_equal(start[robust], start32[robust])
    assert np.abs(start - start32).max() <= 8
    first = slice(0, 101)  # frames of the first second
    q64 = ref64.trajectory.q[:, first]
    error = fast.trajectory.q[:, first] - q64
    error32 = ref32.trajectory.q[:, first] - q64
    rms, rms32 = (np.sqrt((e ** 2).mean(axis=(1, 2))) for e in (error, error32))
    assert rms.max() <= 2 * rms32.max() and np.median(rms) <= 2 * np.median(rms32)
    assert np.abs(error).max() <= 2 * np.abs(error32).max()


def test_a_walking_batch_takes_the_lane_kernel_on_the_cpu():
    batch = walk_batch(WALKER, {"push": [0.005, 0.006]})
    options = dict(integrator="euler", precision="float32", ground=Ground(), fall_body="pelvis")
    assert choose_kernel("auto", batch, device="cpu", **options) == "simd"
    assert choose_kernel("auto", batch.select([0]), device="cpu", **options) == "simd"


def test_the_gpu_lane_width_and_layout_give_the_cpu_walk(monkeypatch):
    """As test_simd's layout test, for the walking features: one lane per thread with the
    group axis innermost in memory (the CUDA set-up of warp_ep/simd.py, here on the CPU)
    gives the width-8 walk bit for bit, so the gait arrays are uploaded layout-aware."""
    import warp_ep.simd as simd_module
    from warp_ep.simulator import forced_layout

    params = {k: v[:3] for k, v in perturbed_walkers().items()}
    run = dict(duration=0.6, dt=5e-4, record_every=40, kernel="simd")
    ref = run_walk(params, **run).trajectory
    monkeypatch.setattr(simd_module, "DEFAULT_WIDTH", 1)
    with forced_layout("body-major"):
        other = run_walk(params, **run).trajectory
    assert (ref.ep_start_step[:, 1] > 0).all()
    for field in ("q", "qd", "contact_force", "status", "ep_start_step"):
        assert np.array_equal(getattr(other, field), getattr(ref, field), equal_nan=True), field


def test_walking_never_reads_scratch_it_did_not_write(monkeypatch):
    """tests/test_simd.py's NaN-filled scratch check for the walking features (hold times,
    phase changes on touchdown, push-offs, the balance rule): the walk of NaN-filled scratch
    is that of zeroed scratch, bit for bit."""
    import warp_ep.simd as simd_module

    params = {k: v[:3] for k, v in perturbed_walkers().items()}
    run = dict(duration=0.6, dt=5e-4, record_every=40, kernel="simd")
    walks = []
    for fill in (0.0, float("nan")):
        monkeypatch.setattr(simd_module, "SCRATCH_FILL", fill)
        walks.append(run_walk(params, **run).trajectory)
    zeroed, nan_filled = walks
    assert (zeroed.status == RUNNING).all() and (zeroed.ep_start_step[:, 1] > 0).all()
    for field in ("q", "qd", "contact_force", "status", "ep_start_step"):
        assert np.array_equal(getattr(nan_filled, field), getattr(zeroed, field),
                              equal_nan=True), field
