"""``warp-ep export-usd`` and ``warp-ep render``: a run folder to a USD stage or to pictures.

Instance selection works on an *instance table* (a :class:`pandas.DataFrame`, one row per
instance): :func:`instance_table` builds it from a run folder's ``run.json``, and
:func:`select_instances` filters it with a :meth:`pandas.DataFrame.query` string and/or keeps the
``K`` rows with the lowest (or highest) value of one column. A sweep store can build the same kind
of table (its per-instance parameters and scores as columns, an ``index`` column naming the
instance) and reuse :func:`select_instances` unchanged.

Columns of a run folder's table: ``index``; ``K_0 .. K_{S-1}`` and ``B_0 .. B_{S-1}`` (per
spring, in ``run.json``'s ``spring_names`` order); ``T`` (ramp steps of the first EP) and
``n_eps``; ``target_x``, ``target_y``, ``target_z`` (m, world); ``status`` (a string: running,
settled, diverged, fallen), ``reachable``, ``plan_residual_m``; and every score in the instances'
``scores`` (NaN where ``run.json`` has null).
"""

from __future__ import annotations

import sys
import time as _time
from pathlib import Path

import click
import numpy as np

from .errors import InputError, WarpEPError


def _fail(err: Exception) -> None:
    click.echo(f"error: {err}", err=True)
    sys.exit(2)


# ---- the instance table -----------------------------------------------------------------------

def instance_table(meta: dict):
    """One row per instance of a run folder's ``run.json`` (see the module docstring)."""
    import pandas as pd

    rows = []
    for k, inst in enumerate(meta.get("instances") or []):
        row = {"index": int(inst.get("index", k))}
        for name in ("K", "B"):
            for s, v in enumerate(np.atleast_1d(np.asarray(inst.get(name, []), dtype=float))):
                row[f"{name}_{s}"] = v
        ramps = np.atleast_1d(np.asarray(inst.get("T", []), dtype=float))
        row["T"] = int(ramps[0]) if ramps.size else np.nan
        row["n_eps"] = len(inst.get("eps") or []) or int(ramps.size)
        target = inst.get("target")
        if target is not None:
            for axis, v in zip("xyz", np.asarray(target, dtype=float)):
                row[f"target_{axis}"] = v
        row["status"] = inst.get("status")
        if "reachable" in inst:
            row["reachable"] = bool(inst["reachable"])
        if "plan_residual_m" in inst:
            row["plan_residual_m"] = _float(inst["plan_residual_m"])
        for name, v in (inst.get("scores") or {}).items():
            if name in ("index", "status"):
                continue
            row[name] = v if isinstance(v, bool) else _float(v)
        rows.append(row)
    if not rows:
        raise InputError("run", meta.get("command", "run.json"), "has no instances")
    return pd.DataFrame(rows)


def _float(v) -> float:
    try:
        return float(v) if v is not None else float("nan")
    except (TypeError, ValueError):
        return float("nan")


def select_instances(table, *, select: str | None = None, top: int | None = None,
                     by: str | None = None):
    """The rows of ``table`` chosen by a query and/or a top-K ranking, in the order chosen.

    ``select`` is a :meth:`pandas.DataFrame.query` string over the table's columns (e.g.
    ``"final_error < 0.002 and K_0 > 5000"``). ``top`` and ``by`` go together: the ``top`` rows
    with the lowest ``by`` (ascending; ``-NAME`` for the highest), NaN never chosen; fewer rows are
    kept when fewer have a value. Applied in that order (first the query, then the ranking).
    Raises :class:`InputError` (field ``select``, ``top`` or ``by``) for an unknown column, a
    query that is not a row filter, or an empty selection.
    """
    columns = list(table.columns)
    chosen = table
    if select is not None:
        if not str(select).strip():
            raise InputError("select", select, "is empty; give a pandas query such as "
                                               "'final_error < 0.001'")
        try:
            mask = table.eval(str(select), engine="python")
        except Exception as err:  # pandas raises NameError, SyntaxError, ValueError, TypeError..
            why = str(err).strip().splitlines()[0] if str(err).strip() else type(err).__name__
            raise InputError("select", select, f"is not a valid query over the instance table "
                                               f"({why}); columns are {columns}") from None
        dtype = getattr(mask, "dtype", None)
        if getattr(mask, "shape", None) != (len(table),) or dtype is None or dtype.kind != "b":
            raise InputError("select", select, "must be a condition on each instance (a pandas "
                                               "query such as 'final_error < 0.001'), not a value")
        chosen = table[np.asarray(mask, dtype=bool)]
        if chosen.empty:
            raise InputError("select", select, f"selects no instance (of {len(table)})")
    if top is not None and by is None:
        raise InputError("by", by, f"--top {top} needs --by SCORE (the column to rank by)")
    if by is not None and top is None:
        raise InputError("top", top, f"--by {by} needs --top K (how many to keep)")
    if top is not None:
        if isinstance(top, bool) or not isinstance(top, (int, np.integer)) or top < 1:
            raise InputError("top", top, "must be a positive int")
        name = str(by)
        descending = name.startswith("-")
        name = name.lstrip("-+")
        if name not in columns:
            numeric = [c for c in columns if c != "status"]
            raise InputError("by", by, f"no such column; choose from {numeric}")
        values = chosen[name]
        if values.dtype == object or values.dtype == bool:
            try:
                values = values.astype(float)
            except (TypeError, ValueError):
                raise InputError("by", by, f"column {name!r} is not numeric") from None
        ranked = chosen.assign(_rank=values.to_numpy(dtype=float))
        ranked = ranked[np.isfinite(ranked["_rank"])]
        if ranked.empty:
            raise InputError("by", by, f"no selected instance has a value of {name!r}")
        ranked = ranked.sort_values("_rank", ascending=not descending, kind="stable")
        chosen = ranked.head(int(top)).drop(columns="_rank")
    return chosen


# ---- export-usd -------------------------------------------------------------------------------

@click.argument("run_dir", type=click.Path(file_okay=False))
@click.option("--out", required=True, help="the stage to write: FILE.usda, .usdc or .usd")
@click.option("--select", default=None,
              help="pandas query over the instance table, e.g. "
                   "\"final_error < 0.002 and status == 'settled'\"")
@click.option("--top", type=int, default=None, help="keep the K instances with the lowest --by")
@click.option("--by", default=None, help="the column --top ranks by (-NAME: highest first)")
@click.option("--fps", type=float, default=None,
              help="export frame rate (default: every recorded frame)")
def _export_usd(run_dir, out, select, top, by, fps):
    """Export the selected instances of the run folder or sweep store RUN_DIR to the USD stage OUT
    (.usda text, .usdc/.usd binary). Select with --select (a pandas query over the instance
    table: index, K_0.., B_0.., T, target_x.., status and every score) and/or --top K --by SCORE
    (the K lowest; --by -SCORE for the highest)."""
    try:
        info, chosen = export_run_usd(run_dir, out, select=select, top=top, by=by, fps=fps)
    except WarpEPError as err:
        _fail(err)
    sec = info["seconds"]
    click.echo(f"selected {len(chosen)} instance(s): {chosen['index'].tolist()}")
    click.echo(f"wrote {info['path']}: {info['n_instances']} instance(s) x {info['n_bodies']} "
               f"bodies x {info['n_frames']} frames ({info['time_codes_per_second']:g} fps); "
               f"{info['n_prims']} prims, {info['n_time_samples']} time samples, "
               f"{info['bytes'] / 1024:.1f} KiB")
    click.echo("export took " + ", ".join(f"{k} {v:.3f} s" for k, v in sec.items()))


def export_run_usd(run_dir, out, *, select=None, top=None, by=None, fps=None):
    """Select instances of a run folder and export them with :func:`warp_ep.export_usd.export_usd`.

    Returns (export info dict, the selected rows of the instance table). Nothing is written when
    the path, the selection or the run folder is bad.
    """
    from .export_usd import _check_path, export_usd
    from .models import get_model
    from .runfolder import load_run

    t0 = _time.perf_counter()
    try:
        path, _ = _check_path(out)  # before any loading: a bad --out fails fast
    except InputError as err:
        raise InputError("out", out, err.why) from None
    if (Path(run_dir) / "zarr.json").exists():
        return _export_sweep_usd(run_dir, path, select=select, top=top, by=by, fps=fps, t0=t0)
    try:
        meta, traj = load_run(run_dir)
    except InputError as err:
        raise InputError("run_dir", str(run_dir), err.why) from None
    table = instance_table(meta)
    chosen = select_instances(table, select=select, top=top, by=by)
    rows = [int(i) for i in chosen.index]  # positions in the trajectory arrays
    try:
        model = get_model(meta["model"]["name"], **(meta["model"].get("options") or {}))
    except (KeyError, TypeError) as err:
        raise InputError("run_dir", str(run_dir), f"run.json has no usable model ({err})") \
            from None
    q = np.asarray(traj.q, dtype=float)[rows]
    q = _hold_last_finite(q, [meta["instances"][r].get("q_start") for r in rows], model)
    obstacle = (meta.get("options") or {}).get("obstacle")
    params = []
    for r in rows:
        inst = meta["instances"][r]
        params.append({"K": np.asarray(inst.get("K", []), float),
                       "B": np.asarray(inst.get("B", []), float),
                       "T": np.asarray(inst.get("T", []), dtype=np.int64),
                       "target": np.asarray(inst.get("target", [np.nan] * 3), float),
                       "status": str(inst.get("status"))})
    scores = []
    for r in rows:
        s = {}
        for name, v in (meta["instances"][r].get("scores") or {}).items():
            s[name] = v if isinstance(v, (bool, str)) else _float(v)
        scores.append(s)
    t_load = _time.perf_counter() - t0
    info = export_usd(path, model, np.asarray(traj.t, float), q,
                      instance_ids=chosen["index"].to_numpy(dtype=int), params=params,
                      scores=scores, obstacles=[obstacle] if obstacle else (), fps=fps,
                      instance_obstacles=_free_cylinders(meta, traj, rows))
    info["seconds"] = {"load_and_select": t_load, **info["seconds"]}
    return info, chosen


def _free_cylinders(meta: dict, traj, rows) -> list | None:
    """The grasped cylinder of each selected instance of a grasp run folder, as an obstacle
    whose time-sampled transform is its recorded pose, and the table it stands on when that is
    above the ground (None for runs without a cylinder)."""
    from .objects import pose_matrices

    pose = np.asarray(getattr(traj, "object_pose", np.zeros((0, 0, 7))), dtype=float)
    if pose.size == 0 or not np.isfinite(pose).any():
        return None
    out = []
    for r in rows:
        cyl = meta["instances"][r].get("cylinder") or {}
        p = pose[r].copy()
        bad = ~np.isfinite(p).all(axis=1)  # frames after a divergence: hold the last pose
        if bad.any():
            good = np.flatnonzero(~bad)
            if good.size:
                p[bad] = p[good[np.searchsorted(good, np.flatnonzero(bad), side="right") - 1]]
            else:
                p[:] = (0, 0, 0, 0, 0, 0, 1)
        group = [{"kind": "cylinder", "name": "cylinder", "center": (0.0, 0.0, 0.0),
                  "radius": float(cyl.get("radius", 0.02)),
                  "height": float(cyl.get("height", 0.12)), "axis": "Z",
                  "color": (0.85, 0.45, 0.2), "transform": pose_matrices(p)}]
        table = float((meta.get("options") or {}).get("table_height", 0.0))
        if table > 0:  # the humanoid's grasp: a table under the cylinder's start
            from .grasp_humanoid import table_box

            group.append({**table_box(p[0], table), "name": "table"})
        out.append(group)
    return out


def _export_sweep_usd(store, path, *, select, top, by, fps, t0):
    """export-usd of a sweep store: the instances' stored ``q_path`` (the reach tasks keep 50
    postures per instance, evenly spaced over the run) with their swept parameters and scores."""
    from .export_usd import export_usd
    from .models import get_model
    from .sweep import open_sweep
    from .sweep.report import _table

    flat = open_sweep(store)
    if "q_path" not in flat:
        raise InputError("run_dir", str(store), f"sweep task {flat.attrs.get('task')!r} stores "
                         "no postures (q_path) to animate")
    table = _table(flat).rename(columns={"instance": "index"})
    chosen = select_instances(table, select=select, top=top, by=by)
    rows = chosen["index"].to_numpy(dtype=int)
    for name in ("model", "duration"):
        values = np.unique(flat[name].values[rows])
        if values.size != 1:
            raise InputError("select", select, f"the selected instances have different {name}s "
                             f"{values.tolist()}; select instances of one {name}")
    model = get_model(str(flat.model.values[rows[0]]))
    q = np.asarray(flat.q_path.values[rows], dtype=float)
    q = _hold_last_finite(q, [flat.q_start.values[r] for r in rows], model)
    t = np.linspace(0.0, float(flat.duration.values[rows[0]]), q.shape[1])
    params = [{c: row[c] for c in table.columns if c not in flat.data_vars and c != "index"}
              for _, row in chosen.iterrows()]
    scores = [{c: _float(row[c]) for c in table.columns if c in flat.data_vars
               and c != "status"} for _, row in chosen.iterrows()]
    t_load = _time.perf_counter() - t0
    info = export_usd(path, model, t, q, instance_ids=rows, params=params, scores=scores,
                      fps=fps)
    info["seconds"] = {"load_and_select": t_load, **info["seconds"]}
    return info, chosen


def _hold_last_finite(q: np.ndarray, q_start, model) -> np.ndarray:
    """A diverged instance's NaN frames hold its last finite posture (or its start posture)."""
    q = q.copy()
    for i in range(q.shape[0]):
        bad = ~np.all(np.isfinite(q[i]), axis=1)
        if not bad.any():
            continue
        good = np.flatnonzero(~bad)
        if good.size:
            filler = q[i, good[-1]]
        elif q_start[i] is not None:
            filler = np.asarray(q_start[i], float)
        else:
            filler = model.q_initial
        q[i, bad] = filler
    return q


export_usd_cmd = click.command("export-usd")(_export_usd)


# ---- render -----------------------------------------------------------------------------------

@click.argument("run_dir", type=click.Path(file_okay=False))
@click.option("--out", required=True, help="folder for the pictures (created if missing)")
@click.option("--instance", type=int, default=0, show_default=True)
@click.option("--movie/--no-movie", default=True, show_default=True)
@click.option("--movie-format", type=click.Choice(["gif", "mp4"]), default="gif",
              show_default=True)
@click.option("--view", type=click.Choice(["side", "front", "iso"]), default="side",
              show_default=True)
@click.option("--snapshots", type=int, default=6, show_default=True,
              help="postures in the strobe picture")
@click.option("--fps", type=float, default=30.0, show_default=True, help="movie frame rate")
def _render(run_dir, out, instance, movie, movie_format, view, snapshots, fps):
    """Draw one instance of the run folder RUN_DIR into the folder OUT: a stroboscopic picture
    of its postures (strobe_<i>.png, like the paper's Figs. 5, 6) and a movie (movie_<i>.gif)."""
    from .render import render_run

    t0 = _time.perf_counter()
    try:
        written = render_run(run_dir, out, instance=instance, make_movie=movie,
                             movie_format=movie_format, view=view, n_snapshots=snapshots,
                             fps=fps)
    except WarpEPError as err:
        _fail(err)
    for path in written:
        click.echo(f"wrote {path}")
    click.echo(f"render took {_time.perf_counter() - t0:.2f} s")


render_cmd = click.command("render")(_render)
