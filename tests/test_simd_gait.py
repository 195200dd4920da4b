"""The gait features of the engine (kernels/simd_step.py, simd_gait.py): EP hold times, cyclic
schedules, push-offs, the floating origin and the walking balance rule, in float32 (8 lanes
per thread) against float64 (one lane), the float64 lane being held to MuJoCo and the NumPy
Lagrangian elsewhere (tests/test_mujoco_parity.py, test_dynamics.py).

Tolerances: without ground contact q is held to float32 round-off and discrete events (EP
start steps, status) agree. On the ground, trajectories are compared only until the feet
first touch it: every impact amplifies round-off, differently on every CPU (AVX2 or AVX-512,
FMA contraction), so after it the runs are compared by the statistics of what the walkers do
(tests/walk_stats.py)."""

from dataclasses import replace

import numpy as np

from warp_ep import plan
from warp_ep.batch import FALLEN, RUNNING, Batch, Ground, simulate
from warp_ep.models import get_model
from warp_ep.scene import FallTest, Scene
from warp_ep.scores.gait import heel_strikes
from warp_ep.simd import simulate_simd
from warp_ep.walk import run_walk, walk_batch

from walk_stats import assert_same_gait, assert_same_until_contact, perturbed_walkers

ARM = get_model("arm3")
WALKER = get_model("humanoid-walk")


#: rad, float32 against float64, about five times the measured difference (AMD EPYC, AVX2):
#: the cycling arms 4.3e-6 over 3 s, the flying walker 2.1e-5 over 1 s
CYCLIC_Q_TOLERANCE = 2e-5
FLYING_Q_TOLERANCE = 1e-4


def both_precisions(batch, **run):
    """(float32: 8 lanes per thread, float64: one lane) trajectories of the same run."""
    return simulate(batch, **run), simulate(batch, precision="float64", **run)


def test_cyclic_schedule_with_hold_times_switches_alike_in_both_precisions():
    """arm3, 11 instances: EP 0 and 2 switch on ||q - q_EP|| < tol, EP 1 after a hold time of
    100-400 steps; two of three instances then cycle back to EP 1, the rest stop at EP 2.
    Over 3 s the cycling arms pass their EPs 5-10 times: the same start steps in float32 as in
    float64 (within a step: a tolerance crossing), q within float32 round-off."""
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
    fast, ref64 = both_precisions(batch, duration=3.0, record_every=10)
    assert (ref64.ep_start_step[cycling, 1] > 2000).all()  # EP 1 was set again, late
    assert np.abs(fast.ep_start_step - ref64.ep_start_step).max() <= 1
    assert np.array_equal(fast.status, ref64.status)
    assert np.abs(fast.q - ref64.q).max() < CYCLIC_Q_TOLERANCE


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


def test_push_offs_fire_and_fall_alike_in_both_precisions():
    """11 standing walkers, pushes of 0-10 mm, 2 s, float32 against float64. Until the
    feet land (they start 2 mm above the floor, 10 ms) q and qd are held to float32 round-off
    (measured 1.0e-5 rad and 2.4e-3 rad/s for both float32 paths; bounds three times that).
    After the landing the contacts amplify round-off, as in walking, so the runs are compared
    by what the pushes do: which walkers they tip over (the three smallest pushes stand, the
    rest fall, in both paths), when (the first frame after a fallen walker's pelvis crossed the
    fall height, a 10 ms frame: within one frame per walker and half a frame on average;
    measured equal in 10 round-off realizations of both float32 paths, and a 10 % larger push
    falls 1-6 frames earlier), and the hold-time cycle (EP start steps, where set well before
    the walker fell, equal)."""
    batch = standing_pushers()
    start = {**STAND, "record_every": 1}
    fast = simulate(batch, duration=0.02, **start)
    ref = simulate(batch, precision="float64", duration=0.02, **start)
    assert_same_until_contact(fast, ref, q_tolerance=3e-5, qd_tolerance=7.5e-3)
    fast = simulate(batch, duration=2.0, **STAND)
    ref = simulate(batch, precision="float64", duration=2.0, **STAND)
    assert (ref.status[:3] == RUNNING).all() and (ref.status[3:] == FALLEN).all()
    assert np.array_equal(fast.status, ref.status)
    fell = ref.status == FALLEN
    fall, fall_ref = (np.isnan(run.q[:, :, 0]).argmax(axis=1) for run in (fast, ref))
    assert fall_ref[fell].max() < len(ref.t) - 2  # no fall at the end of the run
    shift = np.abs(fall - fall_ref)[fell]
    assert shift.max() <= 1 and shift.mean() <= 0.5, fall - fall_ref
    # the schedule runs on hold times alone; a switch in the last frames before a fall may
    # happen in one path only
    last = np.where(fell, (fall_ref - 2) * STAND["record_every"], np.iinfo(np.int64).max)
    before = (ref.ep_start_step < last[:, None]) & (fast.ep_start_step < last[:, None])
    assert before.sum() >= 0.9 * before.size
    assert np.array_equal(fast.ep_start_step[before], ref.ep_start_step[before])

    unpushed = simulate(replace(batch, push_amount=np.zeros(len(batch))), duration=2.0,
                        **STAND)
    assert (unpushed.status == 0).all()  # without the pushes every walker stands


def test_the_floating_origin_on_lanes():
    """The planar humanoid thrown forward and backward (test_floating_origin's flying
    humanoid, float32): the lanes move the origin (three shifts each way), record the slide
    with the origin added, and stay within float32 round-off of float64."""
    q0 = np.tile(WALKER.q_initial, (2, 1))
    q0[:, WALKER.dof_index("base_z")] = 1.0
    qd0 = np.zeros_like(q0)
    qd0[:, WALKER.dof_index("base_x")] = [3.0, -2.5]
    qd0[:, WALKER.dof_index("pelvis")] = 0.5
    ep = np.tile(WALKER.q_initial, (2, 1))
    ep[:, WALKER.dof_index("r_hip")] = 0.4
    batch = Batch.build(WALKER, ep, q_initial=q0, qd_initial=qd0, ramp_steps=300)
    fast, ref64 = both_precisions(batch, duration=1.0, dt=5e-4, record_every=20)
    x = fast.q[:, :, WALKER.dof_index("base_x")]
    assert x[0, -1] > 2.9 and x[1, -1] < -2.4
    lanes = simulate_simd(batch, fast.ep_rest_length, fast.initial_rest_length, steps=2000,
                          dt=5e-4, record_every=20, max_speed=1e3)
    assert lanes["origin"].tolist() == [2.0, -2.0]  # shifted at +-1 m: x 2.9 -> 0.9 + 2
    assert np.array_equal(lanes["q"], fast.q)
    assert np.abs(fast.q - ref64.q).max() < FLYING_Q_TOLERANCE
    assert np.abs(fast.hand - ref64.hand).max() < 1e-4


def test_walking_with_the_balance_rule_alike_in_both_precisions():
    """16 walkers (two lane groups), the walking schedule with the balance rule and the
    push-offs, float32 against float64. Until the first contact (the walkers start
    2 mm above the floor and touch it after 5.5 ms) the motion is smooth and q, qd are held to
    float32 round-off: measured 5.5e-6 rad and 1.9e-3 rad/s in float32 (the light
    bodies' large, balancing spring forces), bounds three to four times that. After it every
    touchdown amplifies round-off, differently on every CPU, so 4 s of walking are compared
    by their gait statistics (tests/walk_stats.py: status, steps, speed, cadence, stance
    fraction, stride length, ankle RMSE, pelvis height; tolerances about three times the
    largest difference between float32 and float64 runs)."""
    params = perturbed_walkers(16)
    start = dict(duration=0.01, dt=5e-4, record_every=1, model=WALKER)
    fast = run_walk(params, **start).trajectory
    ref = run_walk(params, precision="float64", **start).trajectory
    assert_same_until_contact(fast, ref, q_tolerance=2e-5, qd_tolerance=6e-3)
    run = dict(duration=4.0, dt=5e-4, record_every=20, model=WALKER)
    fast = run_walk(params, **run)
    ref = run_walk(params, precision="float64", **run)
    assert ref.scores["steps"].min() >= 8 and ref.scores["strides"].min() >= 3
    assert_same_gait(fast, ref)


def test_the_gpu_lane_width_and_layout_give_the_cpu_walk(monkeypatch):
    """As test_simd's layout test, for the walking features: one lane per thread with the
    group axis innermost in memory (the CUDA set-up of warp_ep/simd.py, here on the CPU)
    gives the width-8 walk bit for bit, so the gait arrays are uploaded layout-aware."""
    import warp_ep.simd as simd_module
    from warp_ep.simulator import forced_layout

    params = {k: v[:3] for k, v in perturbed_walkers().items()}
    run = dict(duration=0.6, dt=5e-4, record_every=40)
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
    run = dict(duration=0.6, dt=5e-4, record_every=40)
    walks = []
    for fill in (0.0, float("nan")):
        monkeypatch.setattr(simd_module, "SCRATCH_FILL", fill)
        walks.append(run_walk(params, **run).trajectory)
    zeroed, nan_filled = walks
    assert (zeroed.status == RUNNING).all() and (zeroed.ep_start_step[:, 1] > 0).all()
    for field in ("q", "qd", "contact_force", "status", "ep_start_step"):
        assert np.array_equal(getattr(nan_filled, field), getattr(zeroed, field),
                              equal_nan=True), field
