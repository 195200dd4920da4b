"""Scores of walking and running: spatio-temporal measures and joint-angle curves (pure NumPy).

Events. A heel strike of a foot is a frame ``i >= 1`` with ``contact[i]`` true and
``contact[i - 1]`` false (a foot already down at frame 0 has no heel strike there). A stride is the
interval between two successive heel strikes of the scored leg (foot 0); only complete strides
count. ``t`` must be uniformly sampled: fractions are fractions of the stride's frames.

Normative joint angles: the mean sagittal curves of the Vicon normal-gait data distributed with
the gaitutils package, tabulated every 10 % of the gait cycle in ``REFERENCES.md``; spatio-temporal
normals from Winter (Biomechanics and Motor Control of Human Movement) and Perry & Burnfield (Gait
Analysis), approximate.
"""

from __future__ import annotations

import numpy as np

from ..errors import InputError
from .smoothness import check_time

GRAVITY = 9.81  # m/s^2, for the Froude number

#: gait-cycle percentages of the normative table (from heel strike of the same leg)
NORMATIVE_PERCENT = np.arange(0.0, 101.0, 10.0)
#: mean sagittal angles in degrees, flexion / dorsiflexion positive (Vicon normal data of gaitutils,
#: as tabulated in REFERENCES.md); rows hip, knee, ankle
NORMATIVE_ANGLES_DEG = np.array(
    [
        [33.5, 31.6, 22.4, 9.9, -0.6, -7.8, -8.0, 10.5, 27.9, 34.4, 33.5],  # hip
        [0.4, 11.7, 14.9, 7.9, 1.8, 3.0, 20.6, 57.2, 61.0, 30.7, 1.0],  # knee
        [2.0, -0.4, 5.9, 9.5, 13.6, 16.3, 5.0, -10.6, 0.6, 1.8, 1.7],  # ankle
    ]
)
JOINTS = ("hip", "knee", "ankle")
#: percentages at which each stride is compared with the normative curves; 100 % is the next
#: stride's 0 %, so it is left out
RMSE_PERCENT = np.arange(0.0, 100.0, 1.0)

GAIT_SCORE_DOCS = {
    "steps": "heel strikes of both feet (count; -1 if diverged)",
    "strides": "complete strides of the scored leg, heel strike to heel strike (count; -1 if "
    "diverged)",
    "cadence": "steps per minute, 60 (n - 1) / (last - first heel strike time) over both feet",
    "stride_length": "forward pelvis travel over a stride, mean over strides (m)",
    "speed": "forward pelvis speed over the complete strides (m/s)",
    "stride_time": "time between successive heel strikes of the scored leg, mean (s)",
    "stance_fraction": "fraction of the stride with the scored foot on the ground, mean (-)",
    "double_support_fraction": "fraction of the stride with both feet on the ground, both double-"
    "support periods together (-; about 0.2 in walking)",
    "flight_fraction": "fraction of the stride with neither foot on the ground (-; 0 in walking)",
    "hip_rmse": "RMSE of the hip angle against the normative curve, mean over strides (deg)",
    "knee_rmse": "RMSE of the knee angle against the normative curve, mean over strides (deg)",
    "ankle_rmse": "RMSE of the ankle angle against the normative curve, mean over strides (deg)",
    "joint_rmse": "RMSE over hip, knee and ankle together, mean over strides (deg)",
    "stride_length_norm": "stride length over leg length (-; NaN without leg_length)",
    "froude": "Froude number speed^2 / (g leg_length) (-; NaN without leg_length)",
}
_INT_SCORES = ("steps", "strides")


def normative_gait_curves(percent) -> np.ndarray:
    """Normative hip, knee, ankle angles (deg) at gait-cycle ``percent`` (0..100), shape (..., 3).

    Piecewise-linear between the 10 % points of the table; ``percent`` is clipped to [0, 100].
    """
    p = np.clip(np.asarray(percent, dtype=float), 0.0, 100.0)
    return np.stack([np.interp(p, NORMATIVE_PERCENT, row) for row in NORMATIVE_ANGLES_DEG], -1)


def heel_strikes(contact: np.ndarray) -> np.ndarray:
    """Frame indices ``i >= 1`` with ``contact[i] and not contact[i - 1]`` (contact is (F,))."""
    c = np.asarray(contact, dtype=bool)
    return np.nonzero(c[1:] & ~c[:-1])[0] + 1


def score_gait(t, joint_angles_deg, foot_contact, pelvis_x, *, leg_length=None) -> dict:
    """Score a batch of gaits. Returns ``{name: array of shape (N,)}`` (see ``GAIT_SCORE_DOCS``).

    Parameters
    ----------
    t : (F,) sample times in seconds, uniformly spaced.
    joint_angles_deg : (N, F, 3) hip, knee, ankle angles of the scored leg in degrees (flexion and
        dorsiflexion positive).
    foot_contact : (N, F, 2) bool, contact of the scored foot and of the other foot.
    pelvis_x : (N, F) forward pelvis position in metres.
    leg_length : optional scalar or (N,) leg length in metres, for the dimensionless measures.

    Definitions, with heel strikes ``h_0 < h_1 < ... < h_S`` of the scored foot (S strides) and
    stride ``k`` the frames ``[h_k, h_{k+1})``:

    * ``stride_time = mean_k (t[h_{k+1}] - t[h_k])``
    * ``stride_length = mean_k (p[h_{k+1}] - p[h_k])`` with ``p`` the pelvis position
    * ``speed = (p[h_S] - p[h_0]) / (t[h_S] - t[h_0])``
    * ``stance_fraction``, ``double_support_fraction``, ``flight_fraction``: the fraction of the
      stride's frames with the scored foot / both feet / neither foot in contact, mean over strides
    * ``<joint>_rmse``: each stride is time-normalised, ``phase = 100 (t - t[h_k]) /
      (t[h_{k+1}] - t[h_k])``, resampled at 0, 1, ..., 99 % by linear interpolation and compared
      with :func:`normative_gait_curves`: ``sqrt(mean_phase (angle - normative)^2)``, mean over
      strides; ``joint_rmse`` pools the three joints in the mean
    * ``cadence = 60 (n - 1) / (t_last - t_first)`` over the n heel strikes of both feet (n >= 2)

    Instances with fewer than one complete stride get NaN in the stride measures; diverged
    instances (any non-finite angle or pelvis position) get NaN everywhere and -1 in the counts.
    """
    angles = np.asarray(joint_angles_deg, dtype=float)
    if angles.ndim != 3 or angles.shape[2] != 3:
        raise InputError("joint_angles_deg", angles.shape, "must have shape (N, F, 3)")
    n, frames, _ = angles.shape
    t = check_time(t, frames)
    contact = np.asarray(foot_contact)
    if contact.shape != (n, frames, 2):
        raise InputError("foot_contact", contact.shape, f"must have shape ({n}, {frames}, 2)")
    contact = contact.astype(bool)
    pelvis = np.asarray(pelvis_x, dtype=float)
    if pelvis.shape != (n, frames):
        raise InputError("pelvis_x", pelvis.shape, f"must have shape ({n}, {frames})")
    legs = np.full(n, np.nan) if leg_length is None else np.broadcast_to(
        np.asarray(leg_length, dtype=float), (n,))
    if np.any(legs <= 0):
        raise InputError("leg_length", leg_length, "must be positive")

    out = {name: np.full(n, np.nan) for name in GAIT_SCORE_DOCS}
    for name in _INT_SCORES:
        out[name] = np.full(n, -1, dtype=np.int64)
    for i in range(n):
        if not (np.all(np.isfinite(angles[i])) and np.all(np.isfinite(pelvis[i]))):
            continue  # diverged: keep the NaN / -1 fill
        for name, value in _score_one(t, angles[i], contact[i], pelvis[i], legs[i]).items():
            out[name][i] = value
    return out


def _score_one(t, angles, contact, pelvis, leg) -> dict:
    """All gait scores of one finite instance: angles (F, 3), contact (F, 2), pelvis (F,)."""
    strikes = heel_strikes(contact[:, 0])
    both = np.sort(np.concatenate((strikes, heel_strikes(contact[:, 1]))))
    scores = {"steps": both.size, "strides": max(strikes.size - 1, 0)}
    if both.size >= 2:
        span = t[both[-1]] - t[both[0]]
        scores["cadence"] = 60.0 * (both.size - 1) / span if span > 0 else np.nan
    if strikes.size < 2:
        return scores  # no complete stride

    per_stride = {key: [] for key in ("stance", "double", "flight", "hip", "knee", "ankle", "all")}
    for start, end in zip(strikes[:-1], strikes[1:]):
        c = contact[start:end]
        per_stride["stance"].append(np.mean(c[:, 0]))
        per_stride["double"].append(np.mean(c[:, 0] & c[:, 1]))
        per_stride["flight"].append(np.mean(~c[:, 0] & ~c[:, 1]))
        # time-normalise the stride (frames start..end inclusive) and resample at 0..99 %
        phase = 100.0 * (t[start : end + 1] - t[start]) / (t[end] - t[start])
        resampled = np.stack(
            [np.interp(RMSE_PERCENT, phase, angles[start : end + 1, j]) for j in range(3)], -1
        )
        error2 = (resampled - normative_gait_curves(RMSE_PERCENT)) ** 2
        for j, joint in enumerate(JOINTS):
            per_stride[joint].append(np.sqrt(np.mean(error2[:, j])))
        per_stride["all"].append(np.sqrt(np.mean(error2)))

    first, last = strikes[0], strikes[-1]
    scores["stride_time"] = (t[last] - t[first]) / (strikes.size - 1)
    scores["stride_length"] = (pelvis[last] - pelvis[first]) / (strikes.size - 1)
    scores["speed"] = (pelvis[last] - pelvis[first]) / (t[last] - t[first])
    scores["stance_fraction"] = np.mean(per_stride["stance"])
    scores["double_support_fraction"] = np.mean(per_stride["double"])
    scores["flight_fraction"] = np.mean(per_stride["flight"])
    for joint in JOINTS:
        scores[f"{joint}_rmse"] = np.mean(per_stride[joint])
    scores["joint_rmse"] = np.mean(per_stride["all"])
    scores["stride_length_norm"] = scores["stride_length"] / leg  # NaN when leg is NaN
    scores["froude"] = scores["speed"] ** 2 / (GRAVITY * leg)
    return scores


def foot_slip(foot_x, foot_contact) -> np.ndarray:
    """Largest horizontal travel of a foot during one contact period, shape (N,), metres.

    ``foot_x`` is (N, F) or (N, F, K) horizontal (forward) foot positions of K feet, and
    ``foot_contact`` bool of the same shape. For each contiguous run of contact frames the travel
    is ``max(x) - min(x)`` over the run; the score is the largest over runs and feet (0 with no
    contact). Instances with a non-finite foot position get NaN.
    """
    x = np.asarray(foot_x, dtype=float)
    c = np.asarray(foot_contact).astype(bool)
    if x.ndim == 2:  # one foot: add the foot axis
        x = x[:, :, None]
        c = c[:, :, None] if c.ndim == 2 else c
    if x.ndim != 3 or c.shape != x.shape:
        raise InputError("foot_contact", c.shape, f"must match foot_x's shape {x.shape}")
    out = np.zeros(x.shape[0])
    for i in range(x.shape[0]):
        if not np.all(np.isfinite(x[i])):
            out[i] = np.nan
            continue
        for k in range(x.shape[2]):
            # run boundaries: +1 where contact starts, -1 where it ends
            edges = np.diff(np.concatenate(([0], c[i, :, k].astype(np.int8), [0])))
            for start, stop in zip(np.nonzero(edges == 1)[0], np.nonzero(edges == -1)[0]):
                run = x[i, start:stop, k]
                out[i] = max(out[i], run.max() - run.min())
    return out
