"""The ``warp-ep`` command line. Every command validates its input before any long work."""

from __future__ import annotations

import sys
import tomllib
from pathlib import Path

import click
import numpy as np

from .errors import InputError, WarpEPError

REACH_KEYS = {"model", "targets", "K", "B", "T", "duration", "dt", "integrator",
              "record_every", "precision", "device", "workers", "rest_mode", "spring_mode",
              "switch_tol", "obstacle", "clearance", "skip_unreachable", "seed",
              "random_targets", "obstacle_contact", "obstacle_friction"}
#: warp_ep.batch.INTEGRATORS, written out so that the CLI starts without importing the engine
#: (tests/test_cli.py holds the two equal)
INTEGRATOR_CHOICES = ["euler", "rk4", "eulerdamp"]


def _fail(err: Exception) -> None:
    click.echo(f"error: {err}", err=True)
    sys.exit(2)


def _floats(text: str | None, field: str):
    """'1,2,3' -> array; a single number -> float; None -> None."""
    if text is None:
        return None
    try:
        values = [float(v) for v in str(text).split(",") if v.strip()]
    except ValueError:
        raise click.BadParameter(f"{field}={text!r}: expected numbers separated by commas")
    return values[0] if len(values) == 1 else np.array(values)


def _targets(text: str | None):
    """'x,z;x,z' -> (N, 2) (or (N, 3) with three numbers per target)."""
    if text is None:
        return None
    try:
        rows = [[float(v) for v in row.split(",")] for row in text.split(";") if row.strip()]
        return np.array(rows)
    except ValueError:
        raise click.BadParameter(f"targets={text!r}: expected 'x,z;x,z;...'")


def load_reach_config(path: str) -> dict:
    """A reach TOML file: the keys of ``warp-ep reach --help`` (targets as a list of lists)."""
    file = Path(path)
    if not file.exists():
        raise click.BadParameter(f"config={path!r}: file does not exist")
    try:
        data = tomllib.loads(file.read_text())
    except tomllib.TOMLDecodeError as err:
        raise click.BadParameter(f"config={path!r}: not valid TOML ({err})")
    unknown = sorted(set(data) - REACH_KEYS)
    if unknown:
        raise click.BadParameter(f"config key {unknown[0]!r} in {path}: unknown; "
                                 f"allowed keys are {sorted(REACH_KEYS)}")
    return data


@click.group()
@click.version_option(package_name="warp-ep")
@click.option("--verbose", is_flag=True,
              help="show Warp's start-up banner and a line per kernel module loaded, "
                   "'(compiled)' or '(cached)'")
def main(verbose):
    """warp-ep: batched Equilibrium-Point simulator (Gu & Ballard). Runs on the CPU by default;
    pass --device cuda to use a GPU."""
    if verbose:
        from . import simulator

        simulator.set_warp_verbose(True)


@main.command()
@click.option("--model", default=None, help="model name (default arm3)")
@click.option("--targets", default=None, help="targets 'x,z;x,z;...' in m (task plane)")
@click.option("--random-targets", type=int, default=None,
              help="instead: N random reachable targets (seeded by --seed)")
@click.option("--K", "K", default=None, help="spring stiffness, N/m: one value or one per spring")
@click.option("--B", "B", default=None, help="spring damping, N s/m: one value or one per spring")
@click.option("--T", "T", type=int, default=None, help="ramp duration of Eq. 8 in time steps")
@click.option("--duration", type=float, default=None, help="simulated time, s (default 1.5)")
@click.option("--dt", type=float, default=None, help="time step, s (default 0.001)")
@click.option("--integrator", type=click.Choice(INTEGRATOR_CHOICES), default=None)
@click.option("--record-every", type=int, default=None, help="record every k-th step (5)")
@click.option("--precision", type=click.Choice(["float32", "float64"]), default=None)
@click.option("--device", default=None, help="cpu (default), cuda or cuda:N")
@click.option("--workers", type=int, default=None, help="CPU processes (default 1)")
@click.option("--obstacle", default=None,
              help="a box obstacle: 'cx,cz,sx,sz' (a desk in the task plane of a planar "
                   "model) or 'cx,cy,cz,sx,sy,sz' (3-D centre and size), m")
@click.option("--obstacle-contact", is_flag=True, default=None,
              help="make the obstacle solid in the simulation too: every body capsule "
                   "(segments, palm, phalanges) is stopped at its surface (docs/contacts.md; "
                   "use --dt 0.0005)")
@click.option("--obstacle-friction", type=float, default=None,
              help="friction coefficient of the body on the solid obstacle (default 0.8)")
@click.option("--config", "config", default=None, help="TOML file with any of these options")
@click.option("--seed", type=int, default=None)
@click.option("--skip-unreachable", is_flag=True, default=None,
              help="simulate unreachable targets anyway (flagged reachable=false)")
@click.option("--out", default="outputs/reach", show_default=True, help="run folder to create")
@click.option("--progress/--no-progress", default=True)
def reach(model, targets, random_targets, K, B, T, duration, dt, integrator, record_every,
          precision, device, workers, obstacle, obstacle_contact, obstacle_friction, config, seed,
          skip_unreachable, out, progress):
    """Plan and simulate a batch of reaches; write a run folder (run.json, trajectory.npz,
    reach.png). With no options: 8 reaches of the 3-DOF arm to an arc of targets."""
    from . import plan as planning
    from .models import get_model
    from .reach import run_reach
    from .runfolder import check_out_dir, write_reach_run

    try:
        cfg = load_reach_config(config) if config else {}
        given = {"model": model, "targets": _targets(targets), "K": _floats(K, "K"),
                 "B": _floats(B, "B"), "T": T, "duration": duration, "dt": dt,
                 "integrator": integrator, "record_every": record_every,
                 "precision": precision, "device": device, "workers": workers,
                 "obstacle": _floats(obstacle, "obstacle"), "seed": seed,
                 "skip_unreachable": skip_unreachable, "random_targets": random_targets,
                 "obstacle_contact": obstacle_contact, "obstacle_friction": obstacle_friction}
        cfg.update({k: v for k, v in given.items() if v is not None})
        check_out_dir(out)
        m = get_model(cfg.get("model", "arm3"))
        targets_arr = cfg.get("targets")
        if cfg.get("random_targets"):
            targets_arr = random_reachable_targets(m, int(cfg["random_targets"]),
                                                   cfg.get("seed", 0))
        box = None
        if cfg.get("obstacle") is not None:
            o = np.asarray(cfg["obstacle"], dtype=float).ravel()
            if o.shape == (4,):  # a desk in the task plane of a planar model
                box = planning.Box(center=(o[0], 0.0, o[1]), size=(o[2], 1.0, o[3]))
            elif o.shape == (6,):
                box = planning.Box(center=tuple(o[:3]), size=tuple(o[3:]))
            else:
                raise click.BadParameter(f"obstacle={cfg['obstacle']!r}: expected cx,cz,sx,sz "
                                         "or cx,cy,cz,sx,sy,sz")
        if cfg.get("obstacle_contact") and cfg.get("dt", 1e-3) > 5e-4:
            click.echo("note: with --obstacle-contact use --dt 0.0005 or less (and a T twice as "
                       "long): at 1 ms an arm pressed on the obstacle chatters "
                       "(docs/contacts.md)", err=True)
        run = run_reach(
            m, None if targets_arr is None else np.asarray(targets_arr, dtype=float),
            stiffness=cfg.get("K"), damping=cfg.get("B"), ramp_steps=cfg.get("T", 600),
            obstacle=box, clearance=cfg.get("clearance", 0.05),
            duration=cfg.get("duration", 1.5), dt=cfg.get("dt", 1e-3),
            integrator=cfg.get("integrator", "euler"),
            record_every=cfg.get("record_every", 5), precision=cfg.get("precision", "float32"),
            device=cfg.get("device", "cpu"), workers=cfg.get("workers", 1),
            rest_mode=cfg.get("rest_mode", "hold"), spring_mode=cfg.get("spring_mode", "muscle"),
            switch_tol=cfg.get("switch_tol", 0.05),
            skip_unreachable=bool(cfg.get("skip_unreachable", False)), progress=progress,
            obstacle_contact=bool(cfg.get("obstacle_contact", False)),
            obstacle_friction=cfg.get("obstacle_friction", 0.8))
        folder = write_reach_run(run, out, command=" ".join(sys.argv), seed=cfg.get("seed"))
    except WarpEPError as err:
        _fail(err)
    s = run.scores
    ok = np.isfinite(s["final_error"])
    click.echo(f"{len(run.batch)} reaches of {m.name}: "
               f"{int((run.trajectory.status == 2).sum())} diverged; median final error "
               f"{np.nanmedian(s['final_error']) * 1000 if ok.any() else float('nan'):.2f} mm, "
               f"peak/mean speed {np.nanmedian(s['peak_mean_speed_ratio']):.2f}, "
               f"linearity {np.nanmedian(s['linearity_index']):.3f}")
    box_force = run.trajectory.box_force
    if box_force.size:
        click.echo(f"solid obstacle: largest normal force {np.nanmax(box_force):.1f} N, "
                   f"{int((np.nanmax(box_force, axis=(1, 2)) > 0).sum())} of {len(run.batch)} "
                   "reaches touched it")
    click.echo(f"run folder: {folder}  (run.json, trajectory.npz, reach.png)")


def _walk_options(fn):
    """One --NAME option per walking parameter of warp_ep.walk (comma lists: one walker each)."""
    from .walk import WALK_PARAMS

    for name, (default, low, high, doc) in reversed(list(WALK_PARAMS.items())):
        fn = click.option(f"--{name.replace('_', '-')}", name, default=None,
                          help=f"{doc} [{low}..{high}; default {default}]")(fn)
    return fn


@main.command()
@_walk_options
@click.option("--duration", type=float, default=15.0, show_default=True, help="s")
@click.option("--dt", type=float, default=5e-4, show_default=True, help="time step, s")
@click.option("--device", default="cpu", show_default=True)
@click.option("--out", default="outputs/walk", show_default=True, help="run folder to create")
@click.option("--picture/--no-picture", default=True, help="a side-view strobe of walker 0")
@click.option("--precision", type=click.Choice(["float32", "float64"]), default="float32",
              show_default=True, help="float64 for walks beyond ~25 m (docs/walking.md)")
@click.option("--record-every", type=int, default=1, show_default=True,
              help="record every N-th time step (1: every step; the contact events and gait "
                   "measures are exact at 1)")
@click.option("--params", "params_file", default=None,
              help="JSON file of walking parameters (or a walk-search result) to start from")
@click.option("--run", "running", is_flag=True, help="start from RUN_PARAMS (a stronger push: "
              "running with a flight phase) instead of the walking defaults")
def walk(duration, dt, device, out, picture, precision, record_every, params_file, running,
         **params):
    """Walk the planar humanoid (four gait EPs per cycle switched on phase time and foot
    contact, state-dependent leg EPs from the balance rule, push-off at touchdown) and write a
    run folder with contact forces; prints the gait measures of every walker. Defaults: the
    shipped WALK_PARAMS (found by `warp-ep walk-search`, docs/walking.md)."""
    from .runfolder import check_out_dir, walk_record, write_run
    from .walk import RUN_PARAMS, run_walk

    try:
        check_out_dir(out)
        values = dict(RUN_PARAMS) if running else {}
        if params_file:
            import json
            from pathlib import Path

            path = Path(params_file)
            if not path.is_file():
                raise InputError("params", params_file, "no such file")
            loaded = json.loads(path.read_text())
            values.update(loaded.get("params", loaded))
        for name, text in params.items():
            if text is not None:
                values[name] = np.atleast_1d(_floats(text, name))
        run = run_walk(values, duration=duration, dt=dt, device=device,
                       record_every=record_every, precision=precision)

        def draw(folder):
            from .render import strobe

            traj = run.trajectory
            last = np.flatnonzero(np.isfinite(traj.q[0, :, 0]))[-1]
            frames = np.linspace(0, last, 8).astype(int)
            strobe(run.model, traj.q[0, frames], folder / "walk.png", times=traj.t[frames],
                   title="walker 0")

        folder = write_run(out, run.trajectory, walk_record(run, command=" ".join(sys.argv)),
                           draw if picture else None)
    except WarpEPError as err:
        _fail(err)
    s = run.scores
    click.echo(f"{len(run.batch)} walker(s): {int(s['fell'].sum())} fell")
    for i in range(len(run.batch)):
        click.echo(f"walker {i}: {'fell' if s['fell'][i] else 'walking'} after "
                   f"{s['time_walked'][i]:.2f} s; steps {int(s['steps'][i])}, speed "
                   f"{s['speed'][i]:.2f} m/s, cadence {s['cadence'][i]:.1f} steps/min, stance "
                   f"{s['stance_fraction'][i]:.3f}, double support "
                   f"{s['double_support_fraction'][i]:.3f}, flight {s['flight_fraction'][i]:.3f}"
                   f"; RMSE vs normative hip {s['hip_rmse'][i]:.1f}, knee {s['knee_rmse'][i]:.1f},"
                   f" ankle {s['ankle_rmse'][i]:.1f}, all {s['joint_rmse'][i]:.1f} deg; strides "
                   f"with a flight phase {int(s['flight_strides'][i])}/{int(s['strides'][i])}")
    click.echo(f"run folder: {folder}  (run.json, trajectory.npz"
               f"{', walk.png' if picture else ''})")


def _grasp_options(fn):
    """One --NAME option per grasp parameter of warp_ep.grasp (comma lists: one grasp each)."""
    from .grasp import GRASP_PARAMS

    for name, (default, low, high, doc) in reversed(list(GRASP_PARAMS.items())):
        fn = click.option(f"--{name.replace('_', '-')}", name, default=None,
                          help=f"{doc} [{low}..{high}; default {default}]")(fn)
    return fn


@main.command()
@_grasp_options
@click.option("--model", "model_name", type=click.Choice(["hand-grasp", "humanoid"]),
              default="hand-grasp", show_default=True,
              help="the hand on a spring-driven wrist base, or the fixed-base humanoid's "
                   "right arm and hand (the arm's postures from the motor planner)")
@click.option("--duration", type=float, default=None, help="s (default: to 1 s after release)")
@click.option("--dt", type=float, default=5e-4, show_default=True, help="time step, s")
@click.option("--device", default="cpu", show_default=True)
@click.option("--workers", type=int, default=1, show_default=True, help="CPU processes")
@click.option("--out", default="outputs/grasp", show_default=True, help="run folder to create")
@click.option("--picture/--no-picture", default=True,
              help="Fig. 10 strobe of grasp 0 and a height / grip-force plot")
def grasp(model_name, duration, dt, device, workers, out, picture, **params):
    """Reach to a cylinder (with the hand on a moving wrist, or with the humanoid's arm), close
    the fingers with their EPs inside it, lift, hold, release (paper §III-C); write a run
    folder with the cylinder's pose, the contact forces and the grasp events. Comma lists give
    one grasp each."""
    from .grasp import run_grasp
    from .runfolder import check_out_dir, grasp_record, write_run

    try:
        check_out_dir(out)
        values = {k: np.atleast_1d(_floats(v, k)) for k, v in params.items() if v is not None}
        run = run_grasp(values, model=model_name, dt=dt,
                        record_every=max(1, int(round(0.01 / dt))), device=device,
                        workers=workers, duration=duration)

        def draw(folder):
            from .grasp_render import grasp_plot, grasp_strobe

            v = run.plan.values
            grasp_strobe(run.model, run.trajectory, run.plan.phase_start, v["radius"][0],
                         v["height"][0], folder / "grasp.png",
                         table_height=run.options["table_height"])
            grasp_plot(run.model, run.trajectory, run.plan.phase_start,
                       folder / "grasp_forces.png")

        folder = write_run(out, run.trajectory, grasp_record(run, command=" ".join(sys.argv)),
                           draw if picture else None)
    except WarpEPError as err:
        _fail(err)
    s = run.scores
    click.echo(f"{len(run.batch)} grasp(s): {int(s['success'].sum())} lifted >= 10 cm, held "
               f">= 1 s and released; lift {np.round(s['lift_height'], 3).tolist()} m, held "
               f"{np.round(s['held_time'], 2).tolist()} s, slip "
               f"{np.round(s['slip'] * 1000, 2).tolist()} mm, peak grip "
               f"{np.round(s['peak_grip'], 1).tolist()} N")
    click.echo(f"run folder: {folder}  (run.json, trajectory.npz"
               f"{', grasp.png, grasp_forces.png' if picture else ''})")


@main.command("walk-search")
@click.option("--generations", type=int, default=12, show_default=True)
@click.option("--population", type=int, default=128, show_default=True,
              help="walkers per generation (one batch)")
@click.option("--elite", type=int, default=16, show_default=True)
@click.option("--duration", type=float, default=8.0, show_default=True, help="s per walker")
@click.option("--dt", type=float, default=5e-4, show_default=True, help="time step, s")
@click.option("--seed", type=int, default=1, show_default=True)
@click.option("--start", default=None, help="JSON file of parameters (or an earlier search's "
              "result) to start the mean from (default: walk_search.INITIAL_GUESS)")
@click.option("--spread", type=float, default=0.25, show_default=True,
              help="initial standard deviation, as a fraction of each search-box side")
@click.option("--fixed", default=None, help="JSON object of parameters held fixed, e.g. "
              "'{\"push\": 0.05}'")
@click.option("--scenario", "scenarios", multiple=True, help="a perturbation every candidate "
              "must also survive, as a JSON object of factors, e.g. '{\"speed0\": 1.3}' "
              "(repeatable; the cost is the worst case)")
@click.option("--rmse-slope", type=float, default=0.2, show_default=True,
              help="walking cost per degree of joint RMSE above 9 deg")
@click.option("--ranges", default=None, help="JSON object replacing target ranges of the "
              "walking cost, {score: [low, high, penalty scale]}, e.g. "
              "'{\"cadence\": [95, 120, 5]}' (defaults: walk_search.TARGET_RANGES)")
@click.option("--goal", type=click.Choice(["walk", "run"]), default="walk", show_default=True,
              help="walk: human gait ranges; run: a flight phase on every stride")
@click.option("--workers", type=int, default=1, show_default=True, help="CPU processes")
@click.option("--device", default="cpu", show_default=True)
@click.option("--out", default="outputs/walk_search.json", show_default=True,
              help="JSON file for the best parameters, scores and history")
def walk_search(generations, population, elite, duration, dt, seed, start, spread, fixed,
                scenarios, rmse_slope, ranges, goal, workers, device, out):
    """Cross-entropy search for walking parameters (batched runs of the planar humanoid; the
    cost and the search box are in warp_ep/walk_search.py)."""
    import json
    from pathlib import Path

    from .walk_search import cross_entropy_search, write_result

    try:
        start_values = json.loads(Path(start).read_text()) if start else None
        if start_values and "params" in start_values:
            start_values = start_values["params"]
        fixed_values = json.loads(fixed) if fixed else None
        result = cross_entropy_search(generations=generations, population=population,
                                      elite=elite, duration=duration, dt=dt, seed=seed,
                                      start=start_values, spread=spread, fixed=fixed_values,
                                      goal=goal, workers=workers,
                                      scenarios=[json.loads(c) for c in scenarios],
                                      rmse_slope=rmse_slope,
                                      ranges=json.loads(ranges) if ranges else None,
                                      device=device, log=click.echo)
    except WarpEPError as err:
        _fail(err)
    Path(out).parent.mkdir(parents=True, exist_ok=True)
    write_result(result, out)
    click.echo(f"best cost {result['cost']:.3f}: {json.dumps(result['params'])}")
    click.echo(f"written: {out}")


def random_reachable_targets(model, n: int, seed: int) -> np.ndarray:
    """Hand positions of random postures within the joint limits: reachable by construction."""
    from .models import kinematics

    rng = np.random.default_rng(seed)
    q = rng.uniform(model.joint_lower, model.joint_upper, size=(n, model.n_dof))
    points = kinematics.end_effector(model, q)
    return points[:, list(model.planar_axes)] if model.planar_axes else points


@main.command("export-mjcf")
@click.argument("model_name")
@click.argument("out")
@click.option("--dt", type=float, default=1e-3, show_default=True)
@click.option("--integrator", default="RK4", show_default=True)
def export_mjcf(model_name, out, dt, integrator):
    """Write MODEL_NAME as MuJoCo MJCF (springs as spatial tendons) to OUT."""
    from .models import get_model
    from .models.mjcf import write_mjcf

    try:
        write_mjcf(get_model(model_name), out, dt=dt, integrator=integrator)
    except WarpEPError as err:
        _fail(err)
    click.echo(f"wrote {out}")


@main.command()
@click.option("--model", "models", multiple=True, default=["arm3"], show_default=True)
@click.option("--batch", "batches", multiple=True, type=int, default=[1024, 4096],
              show_default=True)
@click.option("--steps", type=int, default=1000, show_default=True)
@click.option("--device", default="cpu", show_default=True)
@click.option("--workers", "workers", multiple=True, type=int, default=[1], show_default=True)
@click.option("--precision", type=click.Choice(["float32", "float64"]), default="float32")
@click.option("--integrator", type=click.Choice(INTEGRATOR_CHOICES), default="euler")
@click.option("--repeats", type=int, default=3, show_default=True)
@click.option("--kernel", type=click.Choice(["auto", "simd"]), default="auto",
              show_default=True,
              help="accepted for older command lines: there is one engine (8 instances per "
                   "thread in SIMD lanes on the CPU, one per thread on CUDA)")
@click.option("--vs-mujoco", is_flag=True,
              help="also time MuJoCo on the exported MJCF (mujoco.rollout on cpu, "
                   "MuJoCo Warp on cuda)")
@click.option("--json", "as_json", is_flag=True, help="(output is always one JSON object per line)")
def bench(models, batches, steps, device, workers, precision, integrator, repeats, kernel,
          vs_mujoco, as_json):
    """Instance-steps per second, one JSON line per case."""
    from .bench import run_bench

    try:
        run_bench(models, batches, steps, device=device, workers=workers, precision=precision,
                  integrator=integrator, vs_mujoco=vs_mujoco, repeats=repeats,
                  echo=click.echo)
    except WarpEPError as err:
        _fail(err)


@main.command()
@click.option("--out", default="outputs/figures", show_default=True)
@click.option("--only", multiple=True,
              help="figure names to make (fig2, fig5_7, fig6, fig5_6_3d, fig8_9, fig10)")
def figures(out, only):
    """Regenerate the reproduced paper figures into OUT, with an index.md."""
    from .figures import make_figures

    try:
        written = make_figures(out, only=only or None)
    except WarpEPError as err:
        _fail(err)
    for path in written:
        click.echo(f"wrote {path}")
    click.echo(f"index: {out}/index.md")


@main.command()
@click.argument("store")
@click.option("--out", default=None, help="report folder (default: STORE_report next to it)")
@click.option("--top", type=int, default=10, show_default=True)
@click.option("--by", default="composite", show_default=True, help="score to rank by")
def report(store, out, top, by):
    """Heat maps, best instances and failure counts of the sweep STORE (PNG + report.md)."""
    from .sweep.report import make_report

    try:
        folder = make_report(store, out, top=top, by=by)
    except WarpEPError as err:
        _fail(err)
    click.echo(f"report: {folder}/report.md")


@main.command("export-table")
@click.argument("store")
@click.argument("out")
def export_table_cmd(store, out):
    """Write the per-instance table of the sweep STORE as OUT.csv or OUT.parquet."""
    from .sweep import export_table

    try:
        path = export_table(store, out)
    except WarpEPError as err:
        _fail(err)
    click.echo(f"wrote {path}")


def _register_subcommands() -> None:
    """Commands defined beside the code they drive."""
    from .export_command import export_usd_cmd, render_cmd
    from .infer.command import infer
    from .sweep.cli import main as sweep_cmd

    main.add_command(export_usd_cmd)
    main.add_command(render_cmd)
    main.add_command(sweep_cmd, name="sweep")
    main.add_command(infer)


_register_subcommands()

if __name__ == "__main__":
    main()
