"""The batched reach scores equal the per-instance reference (tests/reach_reference.py).

Every score is compared with ``assert_allclose(rtol=1e-9, atol=1e-12)``, NaN exactly where the
reference has NaN, and the integer ``speed_peaks`` exactly. Inputs: the noisy minimum-jerk
benchmark, damped-spring reaches in 2-D and 3-D (oscillating, overshooting, never settling,
diverging to NaN or to huge finite values, resting exactly still, quantised positions that make
speed plateaus), simulated reaches of the 3-DOF arm and of the humanoid, every window mode and
non-default thresholds.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from reach_reference import score_reach_reference

from warp_ep.scores import count_speed_peaks, score_reach, sparc
from warp_ep.scores.reach_batch import count_speed_peaks_batch, sparc_batch


def assert_same_scores(got: dict, want: dict):
    assert set(got) == set(want)
    for name, expected in want.items():
        value = got[name]
        assert value.shape == expected.shape, name
        if name == "speed_peaks":
            assert value.dtype == expected.dtype, name
            np.testing.assert_array_equal(value, expected, err_msg=name)
        else:
            np.testing.assert_array_equal(np.isnan(value), np.isnan(expected), err_msg=name)
            np.testing.assert_allclose(value, expected, rtol=1e-9, atol=1e-12, err_msg=name)


def check(t, hand, target, **options):
    got = score_reach(t, hand, target, **options)
    assert_same_scores(got, score_reach_reference(t, hand, target, **options))
    return got


# ---------------------------------------------------------------------------------------------
# inputs


def benchmark_reaches(n: int, seed: int = 0):
    """The benchmark of benchmarks/score_rate.py: minimum-jerk reaches plus 1 mm white noise."""
    t = np.linspace(0, 1, 201)
    s = 10 * t**3 - 15 * t**4 + 6 * t**5
    start = np.array([0.02, -0.22, 0.67])
    target = np.random.default_rng(seed).uniform([0.3, -0.45, 0.95], [0.55, -0.05, 1.35], (n, 3))
    hand = start + s[None, :, None] * (target - start)[:, None, :]
    hand = hand + 1e-3 * np.random.default_rng(seed + 1).standard_normal((n, 201, 3))
    return t, hand, target


def spring_reaches(n: int, dims: int, seed: int, frames: int = 201, duration: float = 1.0,
                   substeps: int = 5):
    """Unit-mass hands pulled by a damped spring whose rest point ramps (min-jerk) to the target.

    K from 5 to 5000 N/m, B from 0 (oscillating) to 100 N s/m (creeping, never settling), ramp
    0.1-0.8 s after a 0-0.3 s wait (the hand rests exactly still), semi-implicit Euler. Rows
    0-3 are special: explicit Euler with a large K (row 0 overflows to NaN, row 1 grows to 1e30
    or more and stays finite), a hand that starts on its target, positions rounded to 0.1 mm.
    """
    rng = np.random.default_rng(seed)
    dt = duration / ((frames - 1) * substeps)
    start = rng.uniform(-0.3, 0.3, (n, dims))
    target = start + rng.uniform(-0.4, 0.4, (n, dims))
    target[2] = start[2]
    K = np.exp(rng.uniform(np.log(5.0), np.log(5e3), n))
    B = np.exp(rng.uniform(np.log(0.05), np.log(100.0), n))
    B[rng.random(n) < 0.2] = 0.0
    K[:2], B[:2] = [1e3 / dt**2, 0.4 / dt**2], 0.0  # growth per step: 32, 1.18
    explicit = np.zeros(n, dtype=bool)
    explicit[:2] = True
    ramp, wait = rng.uniform(0.1, 0.8, n), rng.uniform(0.0, 0.3, n)
    x, vel = start.copy(), np.zeros((n, dims))
    path = [x]
    with np.errstate(over="ignore", invalid="ignore"):
        for i in range(1, (frames - 1) * substeps + 1):
            s = np.clip((i * dt - wait) / ramp, 0.0, 1.0)
            rest = start + (10 * s**3 - 15 * s**4 + 6 * s**5)[:, None] * (target - start)
            acc = K[:, None] * (rest - x) - B[:, None] * vel
            new_vel = vel + dt * acc
            x = x + dt * np.where(explicit[:, None], vel, new_vel)
            vel = new_vel
            if i % substeps == 0:
                path.append(x)
    hand = np.stack(path, axis=1)
    hand[3] = np.round(hand[3], 4)
    t = np.linspace(0.0, duration, frames)
    return t, hand, target


WINDOWS = [None, "threshold", (0.1, 0.6)]


# ---------------------------------------------------------------------------------------------
# whole score_reach against the reference


@pytest.mark.parametrize("window", WINDOWS)
def test_benchmark_input_matches_reference(window):
    check(*benchmark_reaches(300), movement_window=window)


@pytest.mark.parametrize("dims", [2, 3])
@pytest.mark.parametrize("window", WINDOWS)
def test_spring_reaches_match_reference(dims, window):
    t, hand, target = spring_reaches(200, dims, seed=dims)
    got = check(t, hand, target, movement_window=window)
    assert np.isnan(hand[0]).any() and np.isfinite(hand[1]).all() and np.abs(hand[1]).max() > 1e30
    assert got["speed_peaks"][0] == -1 and np.isnan(got["sparc"][0])
    assert np.isnan(got["settling_time"]).sum() > 5  # never settling or oscillating rows
    assert (got["speed_peaks"] > 1).sum() > 5 and (got["overshoot"] > 0.01).sum() > 5


def test_per_instance_windows_and_thresholds_match_reference():
    t, hand, target = spring_reaches(150, 3, seed=7)
    rng = np.random.default_rng(8)
    on = rng.uniform(-0.1, 0.8, hand.shape[0])
    windows = np.stack([on, on + rng.uniform(0.001, 0.6, on.size)], axis=1)  # some too short
    check(t, hand, target, movement_window=windows)
    check(t, hand, target, settle_tol=0.05, onset_threshold=0.2, rest_fraction=0.05,
          peak_fraction=0.01, peak_prominence=0.0)
    check(t, hand, target, peak_fraction=0.5, peak_prominence=0.2, rest_fraction=0.0)


def test_long_fine_and_slightly_uneven_sampling_matches_reference():
    t, hand, target = spring_reaches(60, 3, seed=11, frames=1201, duration=1.2, substeps=1)
    check(t, hand, target)
    uneven = t + np.random.default_rng(12).uniform(-1e-7, 1e-7, t.size)  # np.gradient with times
    check(uneven, hand, target)


def test_still_hands_and_targets_on_the_start_match_reference():
    t, hand, target = benchmark_reaches(6)
    hand[0] = hand[0, :1]  # never moves
    hand[1, :100] = hand[1, 100]  # rests exactly still, then moves
    target[2] = hand[2, 0]  # starts on the target
    hand[3, :, 1] = np.nan  # diverged
    target[4] = np.nan  # no target
    got = check(t, hand, target)
    assert got["speed_peaks"][0] == 0 and got["speed_peaks"][3] == got["speed_peaks"][4] == -1
    check(t, hand[:1], target[:1])  # a batch of one


@pytest.mark.parametrize("frames", [3, 4, 5, 7])
def test_few_frames_and_empty_batches_match_reference(frames):
    t, hand, target = spring_reaches(20, 3, seed=frames, frames=frames, substeps=50)
    hand, target = hand[2:], target[2:]  # rows 0-1 overflow, where the reference itself fails
    for window in WINDOWS[:2] + [(0.0, 1.0)]:
        check(t, hand, target, movement_window=window)
    check(t, hand[:0], target[:0])


@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 10_000), dims=st.sampled_from([2, 3]), noise=st.floats(0.0, 3e-3),
       window=st.sampled_from(WINDOWS))
def test_random_spring_batches_match_reference(seed, dims, noise, window):
    t, hand, target = spring_reaches(12, dims, seed, frames=101)
    hand = hand + noise * np.random.default_rng(seed).standard_normal(hand.shape)
    check(t, hand, target, movement_window=window)


# ---------------------------------------------------------------------------------------------
# simulated reaches


def test_simulated_arm_reaches_match_reference():
    from warp_ep.reach import run_reach

    rng = np.random.default_rng(5)
    n = 256
    K = np.exp(rng.uniform(np.log(20.0), np.log(1e7), (n, 1)))  # the stiffest ones diverge
    B = np.exp(rng.uniform(np.log(0.01), np.log(100.0), (n, 1)))
    B[::7] = 0.0
    targets = rng.uniform([0.25, -0.45], [0.55, 0.05], (n, 2))
    run = run_reach("arm3", targets, stiffness=K, damping=B, ramp_steps=300, duration=1.5,
                    skip_unreachable=True)
    traj = run.trajectory
    axes = list(run.model.planar_axes)
    hand = traj.hand[:, :, axes].astype(float)
    target = np.asarray(run.batch.labels["target"])[:, axes]
    got = check(traj.t, hand, target)
    assert_same_scores({k: run.scores[k] for k in got}, got)
    assert (got["speed_peaks"] == -1).sum() > 10 and np.isfinite(got["settling_time"]).sum() > 10
    assert (got["speed_peaks"] > 1).sum() > 10 and (got["overshoot"] > 0.01).sum() > 10


@pytest.fixture(scope="module")
def humanoid_hands():
    """Hand paths of the humanoid-reach sweep task with widely varied K and B (some diverge)."""
    import warp_ep.scores as scores
    from warp_ep import tasks_humanoid_reach as task
    from warp_ep.sweep import get_task

    captured = []
    real = scores.score_reach

    def capture(t, hand, target, **options):
        captured.append((np.array(t), np.array(hand), np.array(target)))
        return real(t, hand, target, **options)

    spec = get_task("humanoid-reach")
    n = 48
    rng = np.random.default_rng(3)
    params = {name: np.array([p.default] * n) for name, p in spec.params.items()}
    params["target"] = rng.uniform([0.3, -0.45, 0.95], [0.55, -0.05, 1.35], (n, 3))
    params["K_scale"] = np.exp(rng.uniform(np.log(0.02), np.log(50.0), n))
    params["B_scale"] = np.exp(rng.uniform(np.log(0.01), np.log(20.0), n))
    params["B_scale"][:6] = 0.0
    scores.score_reach = capture
    try:
        out = task.run_humanoid_reach_task(params)
    finally:
        scores.score_reach = real
    return captured, out


def test_simulated_humanoid_reaches_match_reference(humanoid_hands):
    captured, out = humanoid_hands
    (t, hand, target), = captured
    assert np.isnan(hand).any(axis=(1, 2)).sum() >= 1  # some diverged
    got = check(t, hand, target)
    assert np.isnan(got["settling_time"]).sum() > 5
    check(t, hand, target, movement_window="threshold")


# ---------------------------------------------------------------------------------------------
# the batched helpers against the single-trajectory functions


@settings(max_examples=60, deadline=None)
@given(seed=st.integers(0, 10_000), levels=st.sampled_from([3, 6, 1000]),
       height=st.sampled_from([0.0, 0.1, 0.5]), prominence=st.sampled_from([-0.1, 0.0, 0.02, 0.3]))
def test_peak_count_matches_on_profiles_with_plateaus(seed, levels, height, prominence):
    """Speeds with few distinct levels: plateaus everywhere, equal peaks, windows at random."""
    rng = np.random.default_rng(seed)
    frames, n = 40, 30
    v = rng.integers(0, levels, (frames, n)).astype(float) / levels
    on = rng.integers(0, frames - 4, n)
    off = np.minimum(on + rng.integers(3, frames, n), frames - 1)
    got = count_speed_peaks_batch(v, on, off, height_fraction=height, min_prominence=prominence)
    want = [count_speed_peaks(v[on[i] : off[i] + 1, i], height_fraction=height,
                              min_prominence=prominence) for i in range(n)]
    np.testing.assert_array_equal(got, want)


def test_sparc_matches_the_fft_definition():
    rng = np.random.default_rng(2)
    frames, n = 300, 40
    v = np.abs(rng.standard_normal((frames, n))).cumsum(axis=0) % 3.0
    on = rng.integers(0, 150, n)
    off = np.minimum(on + rng.integers(3, 300, n), frames - 1)
    inside = (np.arange(frames)[:, None] >= on) & (np.arange(frames)[:, None] <= off)
    got = sparc_batch(np.where(inside, v, 0.0), off - on + 1, 250.0)
    want = [sparc(v[on[i] : off[i] + 1, i], 250.0) for i in range(n)]
    np.testing.assert_allclose(got, want, rtol=1e-9, atol=1e-12)
