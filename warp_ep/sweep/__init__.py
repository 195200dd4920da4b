"""Parameter sweeps: TOML spec -> instances -> shards on a process pool or Dask -> a Zarr store.

Public API (see each module's docstring: ``spec`` for the TOML format, ``design`` for instance
order and sampling, ``store`` for the on-disk layout and why it survives kills, ``runner`` for
execution, ``tasks`` for the task interface)::

    load_spec(path) -> Spec                      parse_spec(dict) -> Spec
    expand(spec) -> (Design, {param: (N, *shape) array})
    run_sweep(spec_or_path, out_dir, *, device="cpu", workers=None, scheduler=None,
              resume=False, progress=True) -> Path
    open_sweep(path, *, grid=False) -> xarray.Dataset
    export_table(store, path) -> Path            (.csv / .parquet by extension)
    register_task(task), TASKS, Task, ParamSpec

Command line: ``python -m warp_ep.sweep SPEC --out DIR [--resume] [--workers N]``.

The heavy modules (xarray, zarr, dask) are imported only when used, so pool workers start fast.
"""

from .spec import Axis, Spec, load_spec, parse_spec
from .tasks import TASKS, ParamSpec, Task, get_task, register_task

_LAZY = {
    "expand": "design", "Design": "design",
    "run_sweep": "runner",
    "open_sweep": "store", "export_table": "store", "SweepError": "store",
}

__all__ = ["load_spec", "parse_spec", "expand", "run_sweep", "open_sweep", "export_table",
           "register_task", "get_task", "TASKS", "Task", "ParamSpec", "Spec", "Axis", "Design",
           "SweepError"]


def __getattr__(name):
    if name in _LAZY:
        import importlib

        return getattr(importlib.import_module(f"{__name__}.{_LAZY[name]}"), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
