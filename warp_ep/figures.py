"""Reproductions of the paper's figures, regenerated from scratch by ``warp-ep figures``.

* Fig. 2 left  -- Torres-Zipser gradient: the postures it passes through and the hand path;
* Fig. 2 right -- energy minimisation from that end posture to the final, lower posture;
* Fig. 5       -- snapshots of the 3-DOF arm reaching the planned EP;
* Fig. 6       -- reaching over a desk with a via-point EP;
* Fig. 7       -- hand path and speed profile. The paper compares with captured human reaches,
  which are not available here; the reference drawn is the minimum-jerk profile (Flash & Hogan
  1985) with the same end points and duration, the usual model of such data;
* Figs. 5, 6 in 3-D (pyvista strobes), and Fig. 6 with the humanoid reaching over a table edge
  through a via point; Fig. 8 -- the four EPs of a gait cycle; Fig. 9 -- the
  humanoid walking from two views (the best walker found so far, which falls after about two
  strides: docs/walking.md); Fig. 10 -- the hand reaching for, grasping, lifting and releasing
  a cylinder (pyvista strobe, ``hand-grasp`` with the default grasp, docs/grasping.md), with
  its height and grip-force plot.

Every figure is written atomically and listed in ``index.md``.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from . import plan as planning
from .models import get_model, kinematics
from .plots import _pyplot, save_figure, speed_profiles
from .reach import run_reach

FIG2_TARGET = np.array([[0.30, 0.25]])  # above and in front of the shoulder, as in Fig. 2
FIG5_TARGET = np.array([[0.45, -0.15]])
DESK = planning.Box(center=(0.62, 0.0, -0.25), size=(0.3, 1.0, 0.04))
FIG6_TARGET = np.array([[0.58, -0.18]])
# Fig. 6 with the humanoid in 3-D: from the hanging arm over the near edge of a table top
TABLE = planning.Box(center=(0.42, -0.2, 0.85), size=(0.3, 0.5, 0.04))
TABLE_TARGET = np.array([[0.42, -0.2, 0.95]])


def _joint_points(model, q: np.ndarray) -> np.ndarray:
    """Shoulder, elbow, wrist, hand tip in the task plane for postures q (..., n): (..., 4, 2)."""
    rot, pos = kinematics.body_transforms(model, q)
    tip = kinematics.end_effector(model, q)
    pts = np.concatenate([pos, tip[..., None, :]], axis=-2)
    return pts[..., list(model.planar_axes)]


def _draw_arm(ax, model, q, **style):
    p = _joint_points(model, q)
    ax.plot(p[:, 0], p[:, 1], "-o", ms=style.pop("ms", 2), **style)


def figure2(out: Path, model=None) -> list[Path]:
    model = model or get_model("arm3")
    plt = _pyplot()
    tz = planning.torres_zipser(model, FIG2_TARGET, beta=0.01, tol=1e-4, max_iters=4000)
    em = planning.minimum_energy_posture(model, FIG2_TARGET, tz.q, warm_start="none",
                                         outer_iters=20)
    n_tz = int(np.argmax(np.all(tz.path[0] == tz.q[0], axis=1))) + 1
    fig, (left, right) = plt.subplots(1, 2, figsize=(11, 5), sharex=True, sharey=True)
    for q in tz.path[0, :n_tz:max(1, n_tz // 25)]:
        _draw_arm(left, model, q, color="0.6", lw=0.8)
    hand = kinematics.end_effector(model, tz.path[0, :n_tz])[:, list(model.planar_axes)]
    left.plot(hand[:, 0], hand[:, 1], color="green", lw=2, label="hand path (Eq. 2)")
    _draw_arm(left, model, tz.q[0], color="blue", lw=3, label="gradient end posture")
    left.set_title(f"Fig. 2A: Torres-Zipser gradient ({n_tz} steps)")
    for k, q in enumerate(em.path[0]):
        _draw_arm(right, model, q, color=plt.cm.Greys(0.3 + 0.5 * k / len(em.path[0])), lw=0.8)
    _draw_arm(right, model, tz.q[0], color="blue", lw=2, label="start (gradient end)")
    _draw_arm(right, model, em.q[0], color="red", lw=3, label="minimum-energy EP (Eq. 3)")
    right.set_title(f"Fig. 2B: energy minimisation, PE {tz.potential[0]:.2f} -> "
                    f"{em.potential[0]:.2f} J")
    for ax in (left, right):
        ax.plot(*FIG2_TARGET[0], "rx", ms=10)
        ax.set_aspect("equal")
        ax.set_xlabel("x (m)")
        ax.legend(loc="lower right", fontsize=8)
    left.set_ylabel("z (m)")
    path = out / "fig2_planning.png"
    save_figure(fig, path)
    return [path]


def _snapshots(ax, model, traj, frames, title):
    plt = _pyplot()
    for k, f in enumerate(frames):
        _draw_arm(ax, model, traj.q[0, f], color=plt.cm.viridis(k / max(1, len(frames) - 1)),
                  lw=2.5, ms=4, label=f"t = {traj.t[f]:.2f} s")
    hand = traj.hand[0][:, list(model.planar_axes)]
    ax.plot(hand[:, 0], hand[:, 1], "k--", lw=1, label="hand path")
    ax.set_aspect("equal")
    ax.set_title(title)
    ax.set_xlabel("x (m)")
    ax.set_ylabel("z (m)")
    ax.legend(fontsize=7, loc="upper left")


def figures_5_7(out: Path, model=None) -> list[Path]:
    from .scores import minjerk_speed

    model = model or get_model("arm3")
    plt = _pyplot()
    run = run_reach(model, FIG5_TARGET, duration=1.5, record_every=5, precision="float64")
    traj, s = run.trajectory, run.scores
    frames = np.linspace(0, np.searchsorted(traj.t, s["onset_time"][0] + s["movement_time"][0]),
                         4).astype(int)
    fig, ax = plt.subplots(figsize=(6, 6))
    _snapshots(ax, model, traj, frames, "Fig. 5: reaching executed by the spring EP model")
    ax.plot(*FIG5_TARGET[0], "rx", ms=10)
    p5 = out / "fig5_reach_snapshots.png"
    save_figure(fig, p5)

    fig, (ax_path, ax_speed) = plt.subplots(1, 2, figsize=(11, 4.5))
    hand = traj.hand[0][:, list(model.planar_axes)]
    onset, duration = s["onset_time"][0], s["movement_time"][0]
    reference = kinematics.end_effector(model, run.batch.q_initial[0])[list(model.planar_axes)]
    tau = np.clip((traj.t - onset) / duration, 0, 1)
    shape = 10 * tau**3 - 15 * tau**4 + 6 * tau**5
    mj = reference + (hand[-1] - reference) * shape[:, None]
    ax_path.plot(hand[:, 0], hand[:, 1], "b-", lw=2, label="model")
    ax_path.plot(mj[:, 0], mj[:, 1], "k--", lw=1.5, label="minimum jerk (straight)")
    ax_path.set_aspect("equal")
    ax_path.set_title("Fig. 7a: end-effector trajectory")
    ax_path.set_xlabel("x (m)")
    ax_path.set_ylabel("z (m)")
    ax_path.legend(fontsize=8)
    speed = speed_profiles(traj.t, hand[None])[0]
    ax_speed.plot(traj.t, speed, "b-", lw=2, label="model")
    ax_speed.plot(traj.t, minjerk_speed(traj.t, np.linalg.norm(hand[-1] - reference), duration,
                                        onset), "k--", lw=1.5, label="minimum jerk")
    ax_speed.set_xlabel("time (s)")
    ax_speed.set_ylabel("hand speed (m/s)")
    ax_speed.set_title(f"Fig. 7b: speed profile (peak/mean {s['peak_mean_speed_ratio'][0]:.2f}, "
                       f"minimum jerk 1.875)")
    ax_speed.legend(fontsize=8)
    p7 = out / "fig7_path_speed.png"
    save_figure(fig, p7)
    return [p5, p7]


def figure6(out: Path, model=None) -> list[Path]:
    model = model or get_model("arm3")
    plt = _pyplot()
    # joint-space EP motion bows the hand path outwards, so the via point keeps a wide margin
    run = run_reach(model, FIG6_TARGET, obstacle=DESK, clearance=0.12, ramp_steps=400,
                    switch_tol=0.03,
                    duration=2.5, record_every=5, precision="float64")
    traj = run.trajectory
    switch = int(traj.ep_start_step[0, 1]) // traj.record_every
    end = len(traj.t) - 1
    frames = np.unique(np.array([0, switch // 2, switch, (switch + end) // 2, end]).clip(0, end))
    fig, ax = plt.subplots(figsize=(6, 6))
    hand = traj.hand[0]
    lo = np.asarray(DESK.center) - np.asarray(DESK.size) / 2
    hi = np.asarray(DESK.center) + np.asarray(DESK.size) / 2
    inside = np.all((hand >= lo) & (hand <= hi), axis=1)
    _snapshots(ax, model, traj, frames, "Fig. 6: reaching over the desk via a second EP\n"
               f"(hand inside the desk in {int(inside.sum())} of {len(hand)} frames)")
    c, size = np.asarray(DESK.center)[[0, 2]], np.asarray(DESK.size)[[0, 2]]
    ax.add_patch(plt.Rectangle(c - size / 2, size[0], size[1], color="0.5", label="desk"))
    via = run.plan.ep_points[0, 0][list(model.planar_axes)]
    ax.plot(*via, "ms", ms=7, label="via point")
    ax.plot(*FIG6_TARGET[0], "rx", ms=10)
    ax.legend(fontsize=7, loc="upper left")
    path = out / "fig6_via_point.png"
    save_figure(fig, path)
    return [path]


def figures_3d(out: Path, model=None) -> list[Path]:
    """pyvista stroboscopic renderings of the reach (Fig. 5) and the desk reach (Fig. 6)."""
    from .render import pick_frames, strobe

    model = model or get_model("arm3")
    reach = run_reach(model, FIG5_TARGET, duration=1.5, record_every=5, precision="float64")
    desk = run_reach(model, FIG6_TARGET, obstacle=DESK, clearance=0.12, ramp_steps=400,
                     switch_tol=0.03, duration=2.5, record_every=5, precision="float64")
    paths = []
    for name, run, title, obstacles in (
            ("fig5_reach_strobe.png", reach, "Fig. 5: reaching (pyvista)", ()),
            ("fig6_desk_strobe.png", desk, "Fig. 6: reaching over the desk (pyvista)",
             (DESK.as_dict(),))):
        q = run.trajectory.q[0]
        frames = pick_frames(model, q, 6)
        path = out / name
        strobe(model, q[frames], path, obstacles=obstacles, title=title,
               times=run.trajectory.t[frames], trail=run.trajectory.hand[0],
               targets=run.plan.targets[:1])
        paths.append(path)
    return paths


def figure6_humanoid(out: Path) -> list[Path]:
    """Fig. 6 in 3-D with the 33-DOF humanoid: the right hand reaches from below a table top
    to a point above it through a via-point EP at the table's near edge (springs at twice
    their default stiffness; see tests/test_cli.py)."""
    from .render import pick_frames, strobe

    model = get_model("humanoid")
    run = run_reach(model, TABLE_TARGET, obstacle=TABLE, clearance=0.05,
                    stiffness=2 * model.spring_stiffness[None], switch_tol=0.02,
                    ramp_steps=800, duration=3.0, record_every=10)
    q = run.trajectory.q[0]
    frames = pick_frames(model, q, 5)
    path = out / "fig6_humanoid_table_strobe.png"
    strobe(model, q[frames], path, obstacles=(TABLE.as_dict(),), view=["side", "iso"],
           title="Fig. 6 in 3-D: the humanoid reaching over a table edge via a via point",
           times=run.trajectory.t[frames], trail=run.trajectory.hand[0],
           targets=run.plan.targets[:1])
    return [path]


def figures_8_9(out: Path) -> list[Path]:
    """Fig. 8: the postures at the four EP switches of one gait cycle (the leg EPs are
    state-dependent, kernels/simd_gait.py); Fig. 9: the humanoid walking with the shipped defaults,
    two views."""
    from .render import strobe
    from .walk import run_walk

    model = get_model("humanoid-walk")
    run = run_walk({}, duration=6.0, dt=5e-4, record_every=20)
    traj = run.trajectory
    frame_steps = traj.record_every
    starts = np.sort(traj.ep_start_step[0])  # the last cycle's four EP switches
    postures = traj.q[0, np.minimum(starts // frame_steps, traj.q.shape[1] - 1)].copy()
    postures[:, model.dof_index("base_x")] -= postures[0, model.dof_index("base_x")]
    p8 = out / "fig8_gait_eps.png"
    strobe(model, postures, p8, spacing=0.7, title="Fig. 8: postures at the four EP switches "
           "of one walking cycle (lift-off, reach, mirrored)")
    last = np.flatnonzero(np.isfinite(traj.q[0, :, 0]))[-1]
    frames = np.linspace(0, min(last, int(3.0 / (traj.dt * frame_steps))), 8).astype(int)
    p9 = out / "fig9_walking.png"
    strobe(model, traj.q[0, frames], p9, view=["side", "iso"], times=traj.t[frames],
           title="Fig. 9: walking with the shipped defaults, side and oblique views")
    return [p8, p9]


def figure10(out: Path) -> list[Path]:
    """Fig. 10: the default grasp as a strobe of five phases, and the cylinder's height and
    the grip force against time -- with the humanoid's arm and hand (the paper's figure) and
    with the hand on a moving wrist (docs/grasping.md)."""
    from .grasp import run_grasp
    from .grasp_render import grasp_plot, grasp_strobe

    written = []
    for model, stem in (("humanoid", "fig10_humanoid_grasp"), ("hand-grasp", "fig10_grasp")):
        run = run_grasp({}, model=model)
        v, ps = run.plan.values, run.plan.phase_start
        strobe = out / f"{stem}.png"
        grasp_strobe(run.model, run.trajectory, ps, v["radius"][0], v["height"][0], strobe,
                     table_height=run.options["table_height"])
        forces = out / f"{stem}_forces.png"
        grasp_plot(run.model, run.trajectory, ps, forces)
        written += [strobe, forces]
    return written


FIGURES = {"fig2": figure2, "fig5_7": figures_5_7, "fig6": figure6, "fig5_6_3d": figures_3d,
           "fig6_humanoid": figure6_humanoid, "fig8_9": figures_8_9, "fig10": figure10}


def make_figures(out_dir, only=None) -> list[Path]:
    """Regenerate every figure (or those named in ``only``) into ``out_dir`` with an index."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    written = []
    for name, fn in FIGURES.items():
        if only and name not in only:
            continue
        written += fn(out)
    lines = ["# Reproduced figures of Gu & Ballard", "",
             "Regenerated by `warp-ep figures`; see `warp_ep/figures.py` for what each shows.", ""]
    lines += [f"- [{p.name}]({p.name})" for p in written]
    (out / "index.md").write_text("\n".join(lines) + "\n")
    return written
