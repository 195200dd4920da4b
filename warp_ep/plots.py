"""Matplotlib pictures of runs: hand paths and speed profiles against minimum jerk."""

from __future__ import annotations

import os
import tempfile

import numpy as np


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def save_figure(fig, path) -> None:
    """Save atomically (temp file in the same folder, then rename)."""
    path = str(path)
    fd, tmp = tempfile.mkstemp(dir=os.path.dirname(os.path.abspath(path)),
                               suffix=os.path.splitext(path)[1])
    os.close(fd)
    try:
        fig.savefig(tmp, dpi=120, bbox_inches="tight")
        os.chmod(tmp, 0o644)  # mkstemp makes it private
        os.replace(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)
        _pyplot().close(fig)


def speed_profiles(t: np.ndarray, hand: np.ndarray) -> np.ndarray:
    """Hand speed (N, F) by central differences."""
    return np.linalg.norm(np.gradient(hand, t, axis=1), axis=-1)


def reach_overview(run, path, max_instances: int = 64) -> None:
    """Left: hand paths in the task plane with targets (and obstacle); right: speed profiles,
    each with the minimum-jerk profile of the same amplitude and movement time (dashed)."""
    from .scores import minjerk_speed

    plt = _pyplot()
    model, traj, scores = run.model, run.trajectory, run.scores
    axes_idx = list(model.planar_axes) if model.planar_axes else [0, 2]
    hand = traj.hand[:max_instances][:, :, axes_idx].astype(float)
    targets = run.plan.targets[:max_instances][:, axes_idx]
    fig, (ax_path, ax_speed) = plt.subplots(1, 2, figsize=(11, 4.5))
    colors = plt.cm.viridis(np.linspace(0, 1, max(len(hand), 2)))
    speed = speed_profiles(traj.t, hand)
    for i in range(len(hand)):
        ax_path.plot(hand[i, :, 0], hand[i, :, 1], color=colors[i], lw=1.2)
        ax_speed.plot(traj.t, speed[i], color=colors[i], lw=1.2)
        onset, duration = scores["onset_time"][i], scores["movement_time"][i]
        if np.isfinite(onset) and np.isfinite(duration) and duration > 0:
            amplitude = np.linalg.norm(hand[i, -1] - hand[i, 0])
            ax_speed.plot(traj.t, minjerk_speed(traj.t, amplitude, duration, onset),
                          color=colors[i], lw=0.8, ls="--")
    ax_path.plot(targets[:, 0], targets[:, 1], "rx", ms=8, label="target")
    ax_path.plot(hand[:, 0, 0], hand[:, 0, 1], "ko", ms=4, label="start")
    obstacle = run.options.get("obstacle")
    if obstacle:
        c, s = np.asarray(obstacle["center"]), np.asarray(obstacle["size"])
        ax_path.add_patch(plt.Rectangle((c[axes_idx[0]] - s[axes_idx[0]] / 2,
                                         c[axes_idx[1]] - s[axes_idx[1]] / 2),
                                        s[axes_idx[0]], s[axes_idx[1]], color="0.6"))
    ax_path.set_aspect("equal")
    ax_path.set_xlabel("x (m)")
    ax_path.set_ylabel("z (m)")
    ax_path.set_title(f"{model.name}: hand paths ({len(traj)} instances)")
    ax_path.legend(loc="best", fontsize=8)
    ax_speed.set_xlabel("time (s)")
    ax_speed.set_ylabel("hand speed (m/s)")
    ax_speed.set_title("speed profiles (dashed: minimum jerk, same amplitude and duration)")
    save_figure(fig, path)
