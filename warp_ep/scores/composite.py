"""Composite scores: one number per instance, lower is better, for ranking sweep results.

Each term is a deviation from human behaviour divided by a human scale, so that a value of 1
means "one human band-width off"; the composite is ``sum_k w_k * term_k``. Any NaN term (a
diverged instance, a hand that never moved, a gait without a complete stride) makes the
composite ``+inf``. Scales marked (choice) are not from the literature but our choice; the others
are from ``REFERENCES.md``.
"""

from __future__ import annotations

import numpy as np

from .smoothness import MINJERK_PEAK_MEAN_RATIO

#: term name -> (weight, human scale, how the term is computed from the reach scores)
REACH_WEIGHTS: dict[str, tuple[float, float, str]] = {
    "final_error": (1.0, 0.01, "final_error / 0.01 m (choice: 1 cm, the default settle_tol)"),
    "minjerk_rmse": (1.0, 0.1, "minjerk_rmse / 0.1 (choice: 10 % of the min-jerk peak speed)"),
    "linearity_index": (1.0, 0.1, "linearity_index / 0.1 (upper end of the human 0.02-0.10)"),
    "peak_mean_speed_ratio": (
        1.0, 0.1, "|peak_mean_speed_ratio - 1.875| / 0.1 (human band 1.8-2.0)"),
    "peak_time_fraction": (1.0, 0.05, "|peak_time_fraction - 0.5| / 0.05 (human 0.45-0.50)"),
    "speed_peaks": (1.0, 1.0, "|speed_peaks - 1| (one bell-shaped peak in human reaches)"),
}

#: term name -> (weight, human scale, how the term is computed from the gait scores)
GAIT_WEIGHTS: dict[str, tuple[float, float, str]] = {
    "joint_rmse": (1.0, 10.0, "joint_rmse / 10 deg (choice)"),
    "speed": (1.0, 0.1, "|speed - 1.3| / 0.1 m/s (human 1.2-1.4 m/s)"),
    "cadence": (1.0, 10.0, "|cadence - 110| / 10 steps/min (human 100-120)"),
    "stance_fraction": (1.0, 0.05, "|stance_fraction - 0.6| / 0.05 (human about 0.6; choice)"),
}

#: the human value each term is measured from (0 for terms that are already deviations)
REACH_CENTRES = {"final_error": 0.0, "minjerk_rmse": 0.0, "linearity_index": 0.0,
                 "peak_mean_speed_ratio": MINJERK_PEAK_MEAN_RATIO, "peak_time_fraction": 0.5,
                 "speed_peaks": 1.0}
GAIT_CENTRES = {"joint_rmse": 0.0, "speed": 1.3, "cadence": 110.0, "stance_fraction": 0.6}


def _terms(scores: dict, weights: dict, centres: dict) -> dict[str, np.ndarray]:
    """``term_k = |score_k - centre_k| / scale_k`` for every weighted term, NaN where invalid."""
    terms = {}
    for name, (_, scale, _) in weights.items():
        value = np.asarray(scores[name], dtype=float)
        if name == "speed_peaks":
            value = np.where(value < 0, np.nan, value)  # -1 marks a diverged instance
        terms[name] = np.abs(value - centres[name]) / scale
    return terms


def _combine(terms: dict, weights: dict) -> np.ndarray:
    total = sum(weights[name][0] * term for name, term in terms.items())
    return np.where(np.isnan(total), np.inf, total)


def reach_composite_terms(scores: dict) -> dict[str, np.ndarray]:
    """The normalised terms of :func:`reach_composite`, each (N,), for reports."""
    return _terms(scores, REACH_WEIGHTS, REACH_CENTRES)


def reach_composite(scores: dict, weights: dict | None = None) -> np.ndarray:
    """Composite reach score ``sum_k w_k |s_k - c_k| / scale_k`` (see ``REACH_WEIGHTS``).

    ``scores`` is the output of :func:`score_reach`; ``weights`` optionally replaces
    ``REACH_WEIGHTS`` (same layout). Lower is better; NaN or diverged gives ``+inf``.
    """
    weights = REACH_WEIGHTS if weights is None else weights
    return _combine(_terms(scores, weights, REACH_CENTRES), weights)


def gait_composite_terms(scores: dict) -> dict[str, np.ndarray]:
    """The normalised terms of :func:`gait_composite`, each (N,), for reports."""
    return _terms(scores, GAIT_WEIGHTS, GAIT_CENTRES)


def gait_composite(scores: dict, weights: dict | None = None) -> np.ndarray:
    """Composite gait score ``sum_k w_k |s_k - c_k| / scale_k`` (see ``GAIT_WEIGHTS``).

    ``scores`` is the output of :func:`score_gait`. Lower is better; NaN gives ``+inf``.
    """
    weights = GAIT_WEIGHTS if weights is None else weights
    return _combine(_terms(scores, weights, GAIT_CENTRES), weights)
