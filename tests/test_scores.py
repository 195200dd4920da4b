"""Tests of the reach scores, smoothness measures, reference-trajectory fit and reach composite."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from warp_ep.errors import InputError
from warp_ep.scores import (
    REACH_WEIGHTS,
    SCORE_DOCS,
    count_speed_peaks,
    load_reference_trajectory,
    minjerk_position,
    minjerk_speed,
    reach_composite,
    reference_rmse,
    score_reach,
    speed,
)
from warp_ep.scores.gait import GAIT_SCORE_DOCS
from warp_ep.scores.reach import REACH_SCORE_DOCS

DT = 1e-3
T_MOVE, AMPLITUDE, HOLD = 0.6, 0.3, 0.3
T = np.arange(0.0, HOLD + T_MOVE + HOLD + DT / 2, DT)  # 1 kHz, hold - 0.6 s reach - hold
DIRECTION = np.array([0.6, 0.8, 0.0])
START = np.array([0.1, -0.2, 0.05])
GOAL = START + AMPLITUDE * DIRECTION


def minjerk_reach(start=START, goal=GOAL, duration=T_MOVE, t0=HOLD, t=T):
    return minjerk_position(t, start, goal, duration, t0=t0)


def two_peak_reach():
    """Two overlapping minimum-jerk sub-movements of half the amplitude each."""
    half = START + 0.5 * AMPLITUDE * DIRECTION
    first = minjerk_position(T, START, half, 0.4, t0=0.2)
    second = minjerk_position(T, START, half, 0.4, t0=0.55)
    return first + second - START


def arc_reach(radius=0.2, angle=np.pi / 2):
    """A circular arc of the given angle, traversed with a minimum-jerk time law."""
    phi = angle * minjerk_position(T, 0.0, 1.0, T_MOVE, t0=HOLD)
    return np.stack([radius * np.cos(phi), radius * np.sin(phi)], axis=1)


def one(scores: dict) -> dict:
    return {name: value[0] for name, value in scores.items()}


# ---------------------------------------------------------------------------------------------
# minimum jerk: the textbook values


def test_minjerk_reference_profile_matches_derivative_of_position():
    x = minjerk_reach()
    v = minjerk_speed(T, AMPLITUDE, T_MOVE, t0=HOLD)
    assert np.max(np.abs(speed(T, x) - v)) < 1e-4 * v.max()  # O(dt^2) central differences
    assert np.isclose(v.max(), 1.875 * AMPLITUDE / T_MOVE, rtol=1e-9)


def test_minimum_jerk_reach_scores_textbook_values():
    s = one(score_reach(T, minjerk_reach()[None], GOAL))
    assert s["peak_mean_speed_ratio"] == pytest.approx(1.875, abs=0.01)
    assert s["linearity_index"] < 1e-9
    assert s["path_length_ratio"] == pytest.approx(1.0, abs=1e-9)
    assert s["minjerk_rmse"] < 1e-3
    assert s["peak_time_fraction"] == pytest.approx(0.5, abs=0.01)
    assert s["ldlj"] == pytest.approx(-6.58, abs=0.05)
    assert s["ldlj_speed"] == pytest.approx(-5.31, abs=0.05)
    assert s["sparc"] == pytest.approx(-1.40, abs=0.05)
    assert s["speed_peaks"] == 1
    assert s["movement_time"] == pytest.approx(T_MOVE, abs=1.5 * DT)
    assert s["onset_time"] == pytest.approx(HOLD, abs=1.5 * DT)
    assert s["final_error"] < 1e-12
    assert s["overshoot"] < 1e-12


def test_settling_time_is_when_the_hand_enters_the_tolerance_for_good():
    tol = 0.01
    s = one(score_reach(T, minjerk_reach()[None], GOAL, settle_tol=tol))
    # analytic: 10 tau^3 - 15 tau^4 + 6 tau^5 = 1 - tol / AMPLITUDE, solved by bisection
    lo, hi = 0.0, 1.0
    for _ in range(60):
        mid = (lo + hi) / 2
        lo, hi = (mid, hi) if 10 * mid**3 - 15 * mid**4 + 6 * mid**5 < 1 - tol / AMPLITUDE \
            else (lo, mid)
    assert s["settling_time"] == pytest.approx(HOLD + lo * T_MOVE, abs=DT)


def test_settling_time_is_nan_when_the_hand_never_reaches_the_target():
    s = one(score_reach(T, minjerk_reach()[None], GOAL + np.array([0.05, 0, 0])))
    assert np.isnan(s["settling_time"])
    assert s["final_error"] == pytest.approx(0.05, rel=1e-9)


def test_overshoot_and_return_is_measured_and_gives_two_peaks():
    past = START + (AMPLITUDE + 0.02) * DIRECTION
    out = minjerk_position(T, START, past, 0.5, t0=0.1)
    back = minjerk_position(T, past, GOAL, 0.3, t0=0.7) - past
    s = one(score_reach(T, (out + back)[None], GOAL))
    assert s["overshoot"] == pytest.approx(0.02, abs=1e-9)
    assert s["speed_peaks"] == 2
    assert s["final_error"] < 1e-12


def test_two_submovements_give_two_peaks_and_worse_smoothness():
    smooth = one(score_reach(T, minjerk_reach()[None], GOAL))
    double = one(score_reach(T, two_peak_reach()[None], GOAL))
    v = speed(T, two_peak_reach())
    assert count_speed_peaks(v) == 2
    assert double["speed_peaks"] == 2
    assert double["sparc"] < smooth["sparc"] - 0.2
    assert double["ldlj"] < smooth["ldlj"]
    assert double["minjerk_rmse"] > 0.1


def test_peak_counter_ignores_small_ripple_and_low_bumps():
    v = minjerk_speed(T, AMPLITUDE, T_MOVE, t0=HOLD)
    ripple = v + 1e-3 * v.max() * np.sin(2 * np.pi * 200 * T)  # 200 Hz wiggle, 0.1 % of peak
    assert count_speed_peaks(ripple, min_prominence=0.0) > 1  # the wiggle makes local maxima
    assert count_speed_peaks(ripple) == 1
    bump = v + minjerk_speed(T, AMPLITUDE / 60, 0.2, t0=0.95)  # a late bump of 5 % height
    assert count_speed_peaks(bump) == 1
    assert count_speed_peaks(bump, height_fraction=0.01) == 2


def test_circular_arc_linearity_is_sagitta_over_chord():
    radius, angle = 0.2, np.pi / 2
    s = one(score_reach(T, arc_reach(radius, angle)[None], [0.0, radius]))
    sagitta = radius * (1 - np.cos(angle / 2))
    chord = 2 * radius * np.sin(angle / 2)
    assert s["linearity_index"] == pytest.approx(sagitta / chord, rel=1e-9)
    assert s["path_length_ratio"] == pytest.approx(radius * angle / chord, rel=1e-5)


@settings(max_examples=15, deadline=None)
@given(
    amplitude=st.floats(0.05, 0.5),
    duration=st.floats(0.3, 1.0),
    heading=st.floats(0.0, 2 * np.pi),
    t0=st.floats(0.1, 0.2),
)
def test_shape_measures_do_not_depend_on_amplitude_duration_or_direction(
    amplitude, duration, heading, t0
):
    t = np.arange(0.0, t0 + duration + 0.2, DT)
    goal = amplitude * np.array([np.cos(heading), np.sin(heading)])
    s = one(score_reach(t, minjerk_position(t, np.zeros(2), goal, duration, t0=t0)[None], goal))
    # onset off the sample grid: looser tolerances than the on-grid test above
    assert s["peak_mean_speed_ratio"] == pytest.approx(1.875, abs=0.02)
    assert s["peak_time_fraction"] == pytest.approx(0.5, abs=0.01)
    assert s["minjerk_rmse"] < 5e-3
    assert s["ldlj"] == pytest.approx(-6.58, abs=0.1)
    assert s["sparc"] == pytest.approx(-1.40, abs=0.05)
    assert s["speed_peaks"] == 1


# ---------------------------------------------------------------------------------------------
# batches, divergence, windows


def test_nan_instance_is_nan_and_does_not_change_the_others():
    good = [minjerk_reach(), two_peak_reach()]
    arc = np.concatenate([arc_reach(), np.zeros((T.size, 1))], axis=1)
    diverged = minjerk_reach().copy()
    diverged[700:, 1] = np.nan
    batch = np.stack([good[0], diverged, good[1], arc])
    targets = np.stack([GOAL, GOAL, GOAL, [0.0, 0.2, 0.0]])
    together = score_reach(T, batch, targets)
    for name, values in together.items():
        if name == "speed_peaks":
            assert values[1] == -1
        else:
            assert np.isnan(values[1]), name
    for i in (0, 2, 3):
        alone = score_reach(T, batch[i : i + 1], targets[i : i + 1])
        for name in together:
            assert together[name][i : i + 1].tobytes() == alone[name].tobytes(), (i, name)


def test_output_shapes_and_integer_peaks():
    s = score_reach(T, np.stack([minjerk_reach()] * 3), GOAL)
    assert set(s) == set(REACH_SCORE_DOCS)
    assert all(v.shape == (3,) for v in s.values())
    assert s["speed_peaks"].dtype.kind == "i"


def test_a_hand_that_never_moves_gets_nan_shape_and_zero_peaks():
    still = np.broadcast_to(START, (T.size, 3))[None]
    s = one(score_reach(T, still, GOAL))
    assert s["speed_peaks"] == 0
    assert np.isnan(s["ldlj"]) and np.isnan(s["peak_mean_speed_ratio"])
    assert s["final_error"] == pytest.approx(AMPLITUDE)


def test_threshold_window_cuts_the_slow_ends():
    s = one(score_reach(T, minjerk_reach()[None], GOAL, movement_window="threshold"))
    # 5 % threshold: tau in [0.059, 0.941], peak/mean about 1.69 instead of 1.875
    assert s["movement_time"] == pytest.approx(T_MOVE * (1 - 2 * 0.0593), abs=2 * DT)
    assert 1.6 < s["peak_mean_speed_ratio"] < 1.8


def test_explicit_window_is_used():
    s = one(score_reach(T, minjerk_reach()[None], GOAL, movement_window=(0.4, 0.8)))
    assert s["movement_time"] == pytest.approx(0.4, abs=1e-9)
    assert s["onset_time"] == pytest.approx(0.4, abs=1e-9)


def test_noisy_rest_does_not_stop_the_window_at_the_threshold():
    noisy = minjerk_reach() + np.random.default_rng(1).normal(0.0, 1e-6, (T.size, 3))
    s = one(score_reach(T, noisy[None], GOAL))
    # the ends are found near the 1 % rest level (0.57 s), not at the 5 % threshold (0.53 s)
    assert s["movement_time"] > 0.55
    assert s["speed_peaks"] == 1


def test_bad_inputs_name_the_field():
    with pytest.raises(InputError) as err:
        score_reach(T, minjerk_reach()[None, :, :1], GOAL[:1])
    assert err.value.field == "hand"
    with pytest.raises(InputError) as err:
        score_reach(T[::-1], minjerk_reach()[None], GOAL)
    assert err.value.field == "t"
    with pytest.raises(InputError) as err:
        score_reach(T, minjerk_reach()[None], np.zeros((2, 3)))
    assert err.value.field == "target"
    for window in ("auto", (0.8, 0.4)):
        with pytest.raises(InputError) as err:
            score_reach(T, minjerk_reach()[None], GOAL, movement_window=window)
        assert err.value.field == "movement_window"


# ---------------------------------------------------------------------------------------------
# reference trajectories


def test_reference_rmse_is_zero_for_itself_and_the_offset_otherwise():
    x = minjerk_reach()
    coarse_t = T[::10]
    batch = np.stack([x, x + np.array([0.0, 0.0, 0.01])])
    rmse = reference_rmse(T, batch, coarse_t, x[::10])
    # linear resampling of a coarse min-jerk reference: small but non-zero error for batch[0]
    assert rmse[0] < 1e-4
    assert rmse[1] == pytest.approx(0.01, abs=1e-4)
    assert reference_rmse(T, batch[:1], T, x)[0] == 0.0


def test_reference_rmse_nan_for_diverged_and_checks_dimensions():
    x = minjerk_reach()
    bad = x.copy()
    bad[5, 0] = np.nan
    assert np.isnan(reference_rmse(T, bad[None], T, x)[0])
    with pytest.raises(InputError) as err:
        reference_rmse(T, x[None], T, x[:, :2])
    assert err.value.field == "ref_hand"


def _write_csv(path, rows, header="t,x,y"):
    path.write_text(header + "\n" + "\n".join(",".join(str(v) for v in r) for r in rows) + "\n")
    return path


def test_load_reference_trajectory_csv_and_npz(tmp_path):
    rows = [(0.0, 0.1, 0.2), (0.1, 0.15, 0.25), (0.2, 0.2, 0.3)]
    t, hand = load_reference_trajectory(_write_csv(tmp_path / "ref.csv", rows, " T, X, Y "))
    assert np.array_equal(t, [0.0, 0.1, 0.2]) and hand.shape == (3, 2)
    assert hand[1, 1] == 0.25
    np.savez(tmp_path / "ref.npz", t=t, hand=np.c_[hand, np.zeros(3)])
    t2, hand2 = load_reference_trajectory(tmp_path / "ref.npz")
    assert np.array_equal(t2, t) and hand2.shape == (3, 3)


@pytest.mark.parametrize(
    "rows, header, field",
    [
        ([(0.0, 0.1, 0.2), (0.1, float("nan"), 0.25)], "t,x,y", "x"),
        ([(0.0, 0.1, 0.2), (0.1, 0.1, "nan")], "t,x,y", "y"),
        ([(0.0, 0.1, 0.2), (0.2, 0.1, 0.2), (0.1, 0.1, 0.2)], "t,x,y", "t"),
        ([(0.0, 0.1, 0.2), (0.0, 0.1, 0.2)], "t,x,y", "t"),
        ([(0.0, 0.1, 0.2), (0.1, 0.1, 0.2)], "time,x,y", "columns"),
        ([(0.0, 0.1), (0.1, 0.1)], "t,x", "columns"),
        ([(0.0, 0.1, 0.2), (0.1, "abc", 0.2)], "t,x,y", "x"),
    ],
)
def test_load_reference_trajectory_errors_name_the_field(tmp_path, rows, header, field):
    path = _write_csv(tmp_path / "bad.csv", rows, header)
    with pytest.raises(InputError) as err:
        load_reference_trajectory(path)
    assert err.value.field == field


def test_load_reference_trajectory_missing_file_and_key(tmp_path):
    with pytest.raises(InputError) as err:
        load_reference_trajectory(tmp_path / "nope.csv")
    assert err.value.field == "path"
    np.savez(tmp_path / "ref.npz", t=np.arange(3.0))
    with pytest.raises(InputError) as err:
        load_reference_trajectory(tmp_path / "ref.npz")
    assert err.value.field == "hand"


# ---------------------------------------------------------------------------------------------
# composite and docs


def test_reach_composite_ranks_min_jerk_best_and_diverged_inf():
    diverged = minjerk_reach().copy()
    diverged[100, 0] = np.inf
    arc = np.concatenate([arc_reach(), np.zeros((T.size, 1))], axis=1) + START
    arc_goal = START + np.array([0.0, 0.2, 0.0])
    batch = np.stack([minjerk_reach(), two_peak_reach(), diverged, arc])
    scores = score_reach(T, batch, np.stack([GOAL, GOAL, GOAL, arc_goal]))
    c = reach_composite(scores)
    assert c[0] < 0.05  # only the tiny minjerk_rmse / peak-mean terms remain
    assert c[1] > 1.0 and c[3] > 1.0
    assert c[2] == np.inf
    only_linearity = {name: (0.0, 1.0, "") for name in REACH_WEIGHTS}
    only_linearity["linearity_index"] = (1.0, 0.1, "")
    assert reach_composite(scores, only_linearity)[3] == pytest.approx(
        scores["linearity_index"][3] / 0.1)


def test_score_docs_cover_every_score_and_do_not_overlap():
    assert not set(REACH_SCORE_DOCS) & set(GAIT_SCORE_DOCS)
    assert set(REACH_SCORE_DOCS) | set(GAIT_SCORE_DOCS) <= set(SCORE_DOCS)
    assert all(isinstance(v, str) and v for v in SCORE_DOCS.values())


def test_scores_package_imports_no_warp():
    import subprocess
    import sys

    code = "import sys, warp_ep.scores; print(any(m == 'warp' or m.startswith(('warp.', " \
           "'warp_ep.kernels')) for m in sys.modules))"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"
