"""Pictures of grasp runs: the paper's Fig. 10 as a pyvista strobe (hand and cylinder at the
phases of one grasp, spread side by side), and a matplotlib plot of heights and grip force."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .models import Model
from .grasp_humanoid import table_box
from .objects import quat_axis

PHASE_SNAPSHOTS = (("reach", 0.0), ("close", 0.0), ("lift", 0.0), ("hold", 0.5),
                   ("release", 0.9))  # (phase, seconds after it starts)
SPACING = -0.32  # m between snapshots along x (seen from +y, -x runs to the right)
HUMANOID_SPACING = -0.9  # the same for the whole humanoid (arm reaching forward ~0.5 m)
VIEW = (0.35, 1.0, 0.55)  # from the palm side (+y), a little from above and the right


def snapshot_frames(t: np.ndarray, phase_start: dict) -> np.ndarray:
    times = [phase_start[p] + d for p, d in PHASE_SNAPSHOTS]
    return np.clip(np.searchsorted(t, times), 0, len(t) - 1)


def grasp_strobe(model: Model, traj, phase_start: dict, radius: float, height: float, path,
                 *, instance: int = 0, title: str | None = None,
                 table_height: float = 0.0) -> Path:
    """Fig. 10: the hand and the cylinder at the start of the reach, on arrival, closed, held
    up, and after the release, left to right (light to dark). A table above the ground
    (``table_height`` > 0, the humanoid's grasp) is drawn as a box under the cylinder."""
    from .render import strobe

    frames = snapshot_frames(traj.t, phase_start)
    offsets = np.zeros((len(frames), 3))
    offsets[:, 0] = (HUMANOID_SPACING if "base" in model.meta else SPACING) * np.arange(
        len(frames))
    obstacles = []
    for k, f in enumerate(frames):
        pose = traj.object_pose[instance, f]
        obstacles.append({"kind": "cylinder", "center": pose[:3] + offsets[k],
                          "radius": float(radius), "height": float(height),
                          "direction": quat_axis(pose[3:]), "color": (0.85, 0.45, 0.2)})
        if table_height > 0:
            obstacles.append(table_box(traj.object_pose[instance, 0, :3] + offsets[k],
                                       table_height))
    names = ("reach", "arrive", "close", "hold", "release")
    times = ", ".join(f"{n} {traj.t[f]:.1f}" for n, f in zip(names, frames))
    return strobe(model, traj.q[instance, frames], path, obstacles=obstacles, view=VIEW,
                  spacing=offsets, ground_z=0.0, title=title or "Fig. 10: reaching, grasping, "
                  f"lifting and releasing a cylinder (t = {times} s)")


def palm_height(model: Model, traj) -> np.ndarray:
    """Height (N, F) of the palm body's origin (the wrist joint) at every recorded frame."""
    from .models import kinematics

    palm = model.dof_index(model.meta["palm_centre"]["body"])
    return kinematics.body_transforms(model, np.nan_to_num(traj.q))[1][:, :, palm, 2]


def grasp_plot(model: Model, traj, phase_start: dict, path, *, lift=None) -> Path:
    """Cylinder height, wrist height and grip force against time, every instance."""
    from .plots import _pyplot, save_figure

    plt = _pyplot()
    wrist = palm_height(model, traj)
    fig, (ax_z, ax_f) = plt.subplots(2, 1, figsize=(8, 6), sharex=True)
    grip = np.nan_to_num(traj.object_force).sum(axis=-1)
    for i in range(len(traj)):
        ax_z.plot(traj.t, traj.object_pose[i, :, 2] - traj.object_pose[i, 0, 2], lw=1.5,
                  label="cylinder" if i == 0 else None)
        ax_z.plot(traj.t, wrist[i] - wrist[i, 0], "k:", lw=0.8,
                  label="wrist (from its start)" if i == 0 else None)
        ax_f.plot(traj.t, grip[i], lw=1)
    for ax in (ax_z, ax_f):
        for name, t0 in phase_start.items():
            ax.axvline(t0, color="0.7", lw=0.8)
    for name, t0 in phase_start.items():
        ax_z.text(t0, ax_z.get_ylim()[1], f" {name}", va="top", fontsize=8, color="0.4")
    ax_z.set_ylabel("rise (m)")
    ax_z.legend(fontsize=8, loc="center left")
    ax_f.set_ylabel("grip force (N)")
    ax_f.set_xlabel("time (s)")
    ax_z.set_title("grasp: cylinder height and grip force (sum of the hand's normal forces)")
    save_figure(fig, Path(path))
    return Path(path)
