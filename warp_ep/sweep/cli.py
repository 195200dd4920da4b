"""The sweep command. ``python -m warp_ep.sweep SPEC --out DIR [--resume] [--workers N] [--device D]
[--scheduler ADDR] [--quiet] [--dry-run]``: run a sweep spec into a store.

Exit status: 0 done (or already complete), 1 the sweep failed (finished shards are kept: rerun
with --resume), 2 the spec or the arguments are invalid (nothing was started).

``main`` is a click command; the ``warp-ep`` group can mount it with ``add_command(main)``.
"""

from __future__ import annotations

import sys
import time

import click

from ..errors import InputError


def timing_line(path, wall_s: float) -> str:
    """One line on where a sweep's time went: this run's wall time against the shards' task
    times (summed over the workers; the rest is start-up, store writes and waiting)."""
    import numpy as np

    from .store import shard_seconds

    seconds = shard_seconds(path)
    timed = seconds[np.isfinite(seconds)]
    if timed.size == 0:
        return f"wall time {wall_s:.1f} s (no shard timings in this store)"
    return (f"wall time {wall_s:.1f} s; {timed.size} shards timed: task time sum "
            f"{timed.sum():.1f} s, median {np.median(timed):.2f} s, max {timed.max():.2f} s")


@click.command(name="sweep")
@click.argument("spec", type=click.Path(dir_okay=False))
@click.option("--out", "out", required=True, type=click.Path(file_okay=False),
              help="the sweep's store directory (a Zarr group)")
@click.option("--resume", is_flag=True, help="continue an existing store (same spec)")
@click.option("--workers", type=int, default=None,
              help="local processes (default: the spec's [run] workers, else one per core on the "
                   "CPU, 1 on CUDA)")
@click.option("--device", default="cpu", show_default=True, help="cpu, cuda or cuda:N")
@click.option("--scheduler", default=None, help="Dask scheduler address, e.g. tcp://host:8786")
@click.option("--quiet", is_flag=True, help="no progress bar")
@click.option("--dry-run", is_flag=True, help="validate and show the design, run nothing")
def main(spec, out, resume, workers, device, scheduler, quiet, dry_run):
    """Run the sweep SPEC (a TOML file) into the store --out."""
    from .runner import run_sweep
    from .spec import load_spec

    try:
        parsed = load_spec(spec)
        if dry_run:
            from .design import default_shard_size, design_of
            from .tasks import get_task

            task = get_task(parsed.task)
            d = design_of(parsed, task)
            size = parsed.shard_size or default_shard_size(device, task)
            click.echo(f"{parsed.name}: task {parsed.task}, {d.n_instances} instances, dims "
                       f"{dict(zip(d.dims, d.shape))}, {-(-d.n_instances // size)} shards of "
                       f"{size}")
            return
        start = time.perf_counter()
        path = run_sweep(parsed, out, device=device, workers=workers, scheduler=scheduler,
                         resume=resume, progress=not quiet)
        click.echo(timing_line(path, time.perf_counter() - start), err=True)
    except InputError as exc:
        click.echo(f"error: {exc}", err=True)
        sys.exit(2)
    except RuntimeError as exc:
        click.echo(f"error: {exc}", err=True)
        sys.exit(1)
    click.echo(str(path))
