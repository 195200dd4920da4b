"""The ``infer`` command: ``warp-ep infer SPEC.toml [--out DIR] [--resume] [--max-steps N]
[--no-progress] [--no-plots]`` (also ``python -m warp_ep.infer SPEC.toml ...``).

Exit status: 0 done (converged or not: see summary.md), 2 the spec, data or arguments are invalid
(nothing was sampled), 130 interrupted (the chain so far is kept: rerun with --resume).

``infer`` is a click command; the ``warp-ep`` group mounts it with ``main.add_command(infer)``.
"""

from __future__ import annotations

import sys

import click

from ..errors import WarpEPError


@click.command("infer")
@click.argument("spec", type=click.Path(dir_okay=False))
@click.option("--out", default=None, type=click.Path(file_okay=False),
              help="output folder (default outputs/infer/<spec name>)")
@click.option("--resume", is_flag=True, help="continue the chain already in --out")
@click.option("--max-steps", type=int, default=None,
              help="stop after this many steps in all (default: the spec's sampler.max_steps)")
@click.option("--progress/--no-progress", default=True, show_default=True)
@click.option("--plots/--no-plots", default=True, show_default=True,
              help="write corner.png, trace.png, predictive.png")
def infer(spec, out, resume, max_steps, progress, plots):
    """Sample the posterior of the parameters in SPEC (a TOML file) with emcee; write chain.h5,
    summary.json, summary.md and plots into --out."""
    from .sampler import run_inference
    from .spec import load_spec

    try:
        parsed = load_spec(spec)
        folder = out or f"outputs/infer/{parsed.name}"
        result = run_inference(parsed, folder, resume=resume, progress=progress,
                               max_steps=max_steps, plots=plots)
    except WarpEPError as err:
        click.echo(f"error: {err}", err=True)
        sys.exit(2)
    except KeyboardInterrupt:
        click.echo("interrupted: the chain so far is kept; continue it with --resume", err=True)
        sys.exit(130)
    s = result.summary
    click.echo(open(result.out / "summary.md").read())
    click.echo(f"{'converged' if s['converged'] else 'NOT converged'} after {s['iterations']} "
               f"steps ({s['wall_time_s']:.1f} s); output folder: {result.out}")
