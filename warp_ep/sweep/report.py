"""``warp-ep report STORE``: heat maps of scores over pairs of swept axes, the best instances,
failure counts, as PNGs and a Markdown summary ``report.md`` in ``STORE_report/`` (or --out).

Heat maps show the median of a score over every dimension but the two axes plotted (e.g. the
16 targets of the main job), so each cell is one (K, B) setting. Only scalar grid axes are
plotted; vector axes (targets) are aggregated over.
"""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np

from ..errors import InputError

DEFAULT_SCORES = ("composite", "final_error", "peak_mean_speed_ratio", "linearity_index",
                  "settling_time", "speed_peaks")
LOG_AXES_RATIO = 20.0  # an axis spanning more than this ratio is drawn on a log scale


def _scalar_grid_axes(grid) -> list[str]:
    dims = [d for d in grid.dims if d in grid.coords and grid[d].ndim == 1
            and np.issubdtype(grid[d].dtype, np.number) and d not in ("repetition", "sample")]
    return [d for d in dims if grid.sizes[d] > 1]


def make_report(store, out_dir=None, *, scores=DEFAULT_SCORES, top: int = 10,
                by: str = "composite") -> Path:
    from ..plots import _pyplot, save_figure
    from .store import open_sweep

    store = Path(store)
    if not (store / "zarr.json").exists():
        raise InputError("store", str(store), "is not a sweep store (no zarr.json)")
    flat = open_sweep(store)
    grid = open_sweep(store, grid=True)
    out = Path(out_dir) if out_dir else store.with_name(store.name.removesuffix(".zarr")
                                                        + "_report")
    out.mkdir(parents=True, exist_ok=True)
    scores = [s for s in scores if s in flat.data_vars]
    if not scores:  # a task without the reach scores (grasp, walk): its own scalar outputs
        scores = [v for v in flat.data_vars if v != "status" and flat[v].ndim == 1
                  and np.issubdtype(flat[v].dtype, np.number)][:6]
    if by not in flat.data_vars:
        raise InputError("by", by, f"not an output of this sweep; choose from "
                                   f"{sorted(v for v in flat.data_vars)}")
    plt = _pyplot()
    axes = _scalar_grid_axes(grid)
    pictures = []
    if len(axes) >= 2:
        ax_x, ax_y = axes[0], axes[1]
        ncol = min(3, len(scores))
        nrow = int(np.ceil(len(scores) / ncol))
        fig, panels = plt.subplots(nrow, ncol, figsize=(5 * ncol, 4.2 * nrow), squeeze=False)
        for panel, name in zip(panels.flat, scores):
            other = [d for d in grid[name].dims if d not in (ax_x, ax_y)]
            values = grid[name].astype(float)
            values = values.where(np.isfinite(values))
            with warnings.catch_warnings():  # all-NaN cells (every instance diverged) are blank
                warnings.simplefilter("ignore", RuntimeWarning)
                med = values.median(dim=other, skipna=True).transpose(ax_y, ax_x).values
            xs, ys = grid[ax_x].values, grid[ax_y].values
            mesh = panel.pcolormesh(xs, ys, med, shading="nearest", cmap="viridis")
            fig.colorbar(mesh, ax=panel)
            for axis, v, setter in ((ax_x, xs, panel.set_xscale), (ax_y, ys, panel.set_yscale)):
                if v.min() > 0 and v.max() / v.min() > LOG_AXES_RATIO:
                    setter("log")
            panel.set_xlabel(ax_x)
            panel.set_ylabel(ax_y)
            panel.set_title(f"median {name}" + (f" over {', '.join(other)}" if other else ""),
                            fontsize=9)
        for panel in list(panels.flat)[len(scores):]:
            panel.axis("off")
        path = out / f"heatmaps_{ax_x}_{ax_y}.png"
        save_figure(fig, path)
        pictures.append(path)

    status = flat.status.values
    names = {-1: "not run", 0: "running", 1: "settled", 2: "diverged", 3: "fallen"}
    counts = {names.get(int(k), str(k)): int((status == k).sum()) for k in np.unique(status)}
    table = _table(flat)
    ranked = table[np.isfinite(table[by])].sort_values(by).head(top)
    lines = [f"# Sweep report: {flat.attrs.get('name', store.name)}", "",
             f"Store `{store}`; task `{flat.attrs.get('task')}`; {flat.sizes['instance']} "
             f"instances; complete: {flat.attrs.get('complete')}.", "",
             "## Status", "", "| status | instances |", "|---|---|"]
    lines += [f"| {k} | {v} |" for k, v in counts.items()]
    if "reachable" in table:
        lines += [f"| unreachable target | {int((table['reachable'] == 0).sum())} |"]
    lines += ["", f"## Top {len(ranked)} by `{by}` (lower is better)", "",
              _markdown(ranked) if len(ranked) else "(none)", ""]
    if pictures:
        lines += ["## Heat maps", ""] + [f"![{p.name}]({p.name})" for p in pictures]
    (out / "report.md").write_text("\n".join(lines) + "\n")
    return out


def _markdown(df) -> str:
    def fmt(v):
        return f"{v:.4g}" if isinstance(v, (float, np.floating)) else str(v)

    rows = ["| " + " | ".join(df.columns) + " |", "|" + "---|" * len(df.columns)]
    rows += ["| " + " | ".join(fmt(v) for v in row) + " |" for row in df.itertuples(index=False)]
    return "\n".join(rows)


def _table(flat):
    """Instance table of swept scalar params and every output (pandas)."""
    import pandas as pd

    cols = {"instance": flat.instance.values}
    for name, coord in flat.coords.items():
        if name == "instance" or coord.dims[:1] != ("instance",) or \
                not np.issubdtype(coord.dtype, np.number):
            continue
        values = coord.values.reshape(coord.shape[0], -1)
        if np.unique(values, axis=0).shape[0] > 1:  # swept: keep it
            if values.shape[1] == 1:
                cols[name] = values[:, 0]
            else:
                for k in range(values.shape[1]):
                    cols[f"{name}_{k}"] = values[:, k]
    for name, var in flat.data_vars.items():
        if var.dims == ("instance",):
            cols[name] = var.values
    return pd.DataFrame(cols)
