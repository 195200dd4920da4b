"""Scores of a batch of grasps (paper §III-C), from the recorded cylinder pose, the palm's pose
(host forward kinematics of ``hand-grasp``) and the hand's normal forces on the cylinder.
Pure NumPy.

``phase_start`` gives the times (s) at which the phases begin: ``lift`` (the lift EP is set),
``hold`` (the wrist has reached the top), ``release`` (the fingers open).
"""

from __future__ import annotations

import numpy as np

GRASP_SCORE_DOCS = {
    "lift_height": "highest rise of the cylinder's centre above its start, m",
    "held_time": "longest time the cylinder stayed >= 10 cm above its start, s",
    "slip": "largest displacement of the cylinder in the palm's frame while held (the hold, "
            "from the wrist reaching the top to the release), m",
    "hand_shift": "largest displacement of the cylinder in the palm's frame from the lift's "
             "start to the release (the grasp giving under the load, or a drop), m",
    "peak_grip": "largest grip force (sum of the hand's normal forces on the cylinder) "
                 "averaged over 0.1 s, N",
    "impact_grip": "largest recorded grip force (includes the fingers' 1-5 ms strikes), N",
    "hold_grip": "mean grip force while held, N",
    "dropped": "1 if the cylinder came back down to the table after the release",
    "final_drop": "cylinder height at the end above its start, m (about 0 after a drop)",
    "success": "1 if lifted >= 10 cm, held >= 1 s, slipped < 5 mm and dropped on release",
}
LIFTED = 0.10  # m
HELD = 1.0  # s
MAX_SLIP = 0.005  # m
PEAK_WINDOW = 0.1  # s, averaging window of peak_grip


def _moving_average(x: np.ndarray, window: int) -> np.ndarray:
    if window <= 1 or len(x) < window:
        return x
    return np.convolve(x, np.ones(window) / window, mode="valid")


def _longest_run(mask: np.ndarray) -> int:
    best = run = 0
    for m in mask:
        run = run + 1 if m else 0
        best = max(best, run)
    return best


def palm_coordinates(model, traj) -> np.ndarray:
    """The cylinder's centre in the palm's frame (the body of ``model.meta["palm_centre"]``:
    ``wrist_flex`` of hand-grasp, ``r_wrist_dev`` of the humanoid), (N, F, 3): what moves
    there moves relative to the hand, not with it."""
    from ..models import kinematics

    palm = model.dof_index(model.meta["palm_centre"]["body"])
    q = np.nan_to_num(traj.q)
    rot, pos = kinematics.body_transforms(model, q)
    d = traj.object_pose[:, :, :3] - pos[:, :, palm]
    return np.einsum("nfji,nfj->nfi", rot[:, :, palm], d)


def score_grasp(traj, phase_start: dict, *, model, lift, height, table_height: float = 0.0,
                mass=None) -> dict:
    """Per-instance grasp scores (see GRASP_SCORE_DOCS) of a grasp trajectory of ``model``
    (hand-grasp or the fixed-base humanoid)."""
    t = traj.t
    frame_dt = float(t[1] - t[0]) if len(t) > 1 else 0.0
    pose = traj.object_pose
    z = pose[:, :, 2]
    rise = z - z[:, :1]
    grip = np.nan_to_num(traj.object_force).sum(axis=-1)
    in_palm = palm_coordinates(model, traj)
    lifting = (t >= phase_start["lift"]) & (t < phase_start["release"])
    holding = (t >= phase_start["hold"]) & (t < phase_start["release"])
    after = t >= phase_start["release"] + 0.8
    N = len(traj)
    window = max(1, int(round(PEAK_WINDOW / frame_dt))) if frame_dt > 0 else 1
    out = {k: np.zeros(N) for k in GRASP_SCORE_DOCS}
    for i in range(N):
        r = np.nan_to_num(rise[i], nan=-1.0)
        out["lift_height"][i] = r[lifting].max() if lifting.any() else 0.0
        out["held_time"][i] = _longest_run(r >= LIFTED) * frame_dt
        rel = in_palm[i]
        for name, span in (("hand_shift", lifting), ("slip", holding)):
            if span.any():
                h = np.flatnonzero(span)
                d = np.linalg.norm(rel[h] - rel[h[0]], axis=1)
                out[name][i] = d.max() if np.isfinite(d).all() else np.nan  # diverged: inf
        if holding.any():
            out["hold_grip"][i] = grip[i, holding].mean()
        out["impact_grip"][i] = grip[i].max()
        out["peak_grip"][i] = _moving_average(grip[i], window).max()
        out["dropped"][i] = float(after.any() and np.all(r[after] < 0.02))
        out["final_drop"][i] = r[-1]
    for name in ("slip", "hand_shift"):
        out[name] = np.nan_to_num(out[name], nan=np.inf)
    out["success"] = ((out["lift_height"] >= LIFTED) & (out["held_time"] >= HELD)
                      & (out["slip"] < MAX_SLIP) & (out["dropped"] > 0)).astype(float)
    out["status"] = traj.status
    return out


def grasp_events(traj, phase_start: dict, *, touch: float = 0.1) -> dict:
    """Per-instance event times (s, NaN if it never happened): ``first_touch`` (grip force
    first above ``touch`` N), ``lift_off`` (the table first stops carrying the cylinder after
    the lift starts), ``touch_down`` (the table carries it again after the release)."""
    t = traj.t
    grip = np.nan_to_num(traj.object_force).sum(axis=-1)
    table = np.nan_to_num(traj.table_force)
    out = {k: np.full(len(traj), np.nan) for k in ("first_touch", "lift_off", "touch_down")}
    for i in range(len(traj)):
        for name, mask in (("first_touch", grip[i] > touch),
                           ("lift_off", (t >= phase_start["lift"]) & (table[i] <= 0)),
                           ("touch_down", (t >= phase_start["release"]) & (table[i] > touch))):
            hit = np.flatnonzero(mask)
            if hit.size:
                out[name][i] = t[hit[0]]
    return out
