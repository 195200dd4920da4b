"""Reference implementation of :func:`warp_ep.scores.score_reach`: one instance at a time.

A Python loop over instances calling ``_score_one``, written independently of the batched
array code of ``warp_ep/scores/reach_batch.py``, so that the tests can check that the batched
code gives the same numbers. It uses the single-trajectory functions of
``warp_ep.scores.smoothness`` and ``warp_ep.scores.reach.movement_window_indices``.
"""

from __future__ import annotations

import numpy as np

from warp_ep.errors import InputError
from warp_ep.scores.reach import REACH_SCORE_DOCS, movement_window_indices
from warp_ep.scores.smoothness import (
    MINJERK_PEAK_MEAN_RATIO,
    check_time,
    count_speed_peaks,
    ldlj,
    ldlj_speed,
    minjerk_speed,
    sparc,
    speed,
    trapezoid,
)


def score_reach_reference(t, hand, target, *, movement_window=None, settle_tol=0.01,
                          onset_threshold=0.05, peak_fraction=0.1, peak_prominence=0.02,
                          rest_fraction=0.01) -> dict[str, np.ndarray]:
    """``score_reach`` as a loop over instances (same arguments, same output)."""
    hand = np.asarray(hand, dtype=float)
    n, frames, dims = hand.shape
    t = check_time(t, frames)
    target = np.broadcast_to(np.asarray(target, dtype=float), (n, dims)) if np.ndim(target) == 1 \
        else np.asarray(target, dtype=float)
    windows = _window_times(movement_window, n)

    out = {name: np.full(n, np.nan) for name in REACH_SCORE_DOCS}
    for name in ("speed_peaks",):
        out[name] = np.full(n, -1, dtype=np.int64)
    for i in range(n):
        if not (np.all(np.isfinite(hand[i])) and np.all(np.isfinite(target[i]))):
            continue  # diverged: keep the NaN / -1 fill
        scores = _score_one(
            t, hand[i], target[i], windows[i], settle_tol, onset_threshold, rest_fraction,
            peak_fraction, peak_prominence,
        )
        for name, value in scores.items():
            out[name][i] = value
    return out


def _window_times(movement_window, n: int) -> list:
    if movement_window is None or (isinstance(movement_window, str)
                                   and movement_window == "threshold"):
        return [movement_window] * n
    if isinstance(movement_window, str):
        raise InputError("movement_window", movement_window,
                         "must be None, 'threshold', (t_on, t_off) or an (N, 2) array")
    w = np.asarray(movement_window, dtype=float)
    if w.shape == (2,):
        w = np.broadcast_to(w, (n, 2))
    if w.shape != (n, 2) or np.any(w[:, 1] <= w[:, 0]):
        raise InputError("movement_window", movement_window,
                         f"must be (t_on, t_off) or an ({n}, 2) array with t_off > t_on")
    return [tuple(row) for row in w]


def _score_one(t, x, target, window_times, settle_tol, onset_threshold, rest_fraction,
               peak_fraction, peak_prominence) -> dict:
    """All reach scores of one finite trajectory ``x`` (F, D)."""
    v = speed(t, x)
    distance = np.sqrt(np.sum((x - target) ** 2, axis=1))
    scores = {"final_error": distance[-1], "peak_speed": np.max(v)}

    outside = np.nonzero(distance > settle_tol)[0]
    if outside.size == 0:
        scores["settling_time"] = 0.0
    elif outside[-1] < distance.size - 1:
        scores["settling_time"] = t[outside[-1] + 1] - t[0]

    start_to_target = target - x[0]
    reach_length = np.sqrt(np.sum(start_to_target**2))
    if reach_length > 0.0:
        past = (x - target) @ (start_to_target / reach_length)
        scores["overshoot"] = max(0.0, float(np.max(past)))

    if window_times is None or isinstance(window_times, str):
        rest = None if window_times == "threshold" else rest_fraction
        on, off = movement_window_indices(t, x, onset_threshold, rest)
    else:
        on = int(np.searchsorted(t, window_times[0]))
        off = int(np.searchsorted(t, window_times[1], side="right")) - 1
    if on < 0 or off - on < 3:
        scores["speed_peaks"] = 0
        return scores  # no movement: shape measures stay NaN

    window = slice(on, off + 1)
    tw, xw, vw = t[window], x[window], v[window]
    duration = tw[-1] - tw[0]
    chord = xw[-1] - xw[0]
    chord_length = float(np.sqrt(np.sum(chord**2)))
    scores["movement_time"] = duration
    scores["onset_time"] = tw[0]
    scores["speed_peaks"] = count_speed_peaks(
        vw, height_fraction=peak_fraction, min_prominence=peak_prominence
    )
    peak_index = int(np.argmax(vw))
    scores["peak_mean_speed_ratio"] = vw[peak_index] / (trapezoid(vw, tw) / duration)
    scores["peak_time_fraction"] = (tw[peak_index] - tw[0]) / duration
    scores["ldlj_speed"] = ldlj_speed(t, v, window)
    scores["sparc"] = sparc(vw, 1.0 / (t[1] - t[0]))
    if chord_length > 0.0:
        path = np.sum(np.sqrt(np.sum(np.diff(xw, axis=0) ** 2, axis=1)))
        scores["path_length_ratio"] = path / chord_length
        rel = xw - xw[0]
        along = rel @ (chord / chord_length)
        perp = rel - along[:, None] * (chord / chord_length)
        scores["linearity_index"] = np.max(np.sqrt(np.sum(perp**2, axis=1))) / chord_length
        reference = minjerk_speed(tw, chord_length, duration, t0=tw[0])
        rmse = np.sqrt(np.mean((vw - reference) ** 2))
        scores["minjerk_rmse"] = rmse / (MINJERK_PEAK_MEAN_RATIO * chord_length / duration)
        scores["ldlj"] = ldlj(t, x, window)
    return scores
