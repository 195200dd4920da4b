"""Running a sweep: validate, create or reopen the store, run the unfinished shards, write them.

Shards run on a local process pool (``ProcessPoolExecutor``, "spawn" start method, one process
per core by default; ``workers=1`` runs them in this process) or, when ``scheduler`` is given, on
a Dask cluster through ``distributed.Client.submit`` with ``retries``; a shard whose worker dies
is rerun on another worker by the scheduler. Workers only compute: they receive a shard's params
and return its outputs; this process is the store's single writer (see ``store``), writing each
shard as its result arrives, in any order: the store is the same whatever the number of
workers, the executor, or the completion order.
"""

from __future__ import annotations

import multiprocessing
import os
import re
import sys
import time
import uuid
from concurrent.futures import ProcessPoolExecutor, as_completed
from concurrent.futures.process import BrokenProcessPool
from pathlib import Path
from typing import Mapping

import numpy as np

from ..errors import InputError
from . import store
from .design import default_shard_size, expand, index_coords, shard_bounds
from .spec import Spec, load_spec, parse_spec
from .store import SweepError
from .tasks import Task, get_task


def run_shard(task: Task, params: dict, device: str, seed: int) -> tuple[dict, float]:
    """Run one shard (in a worker); returns its outputs and the task's wall time in seconds
    (stored as ``shard_seconds``). Module-level so it pickles by reference."""
    start = time.perf_counter()
    res = task.run(params, device=device, seed=seed)
    seconds = time.perf_counter() - start
    res = {k: np.asarray(v) for k, v in res.items()} if isinstance(res, Mapping) else res
    return res, seconds


def as_spec(spec_or_path) -> Spec:
    if isinstance(spec_or_path, Spec):
        return spec_or_path
    if isinstance(spec_or_path, Mapping):
        return parse_spec(spec_or_path)
    if isinstance(spec_or_path, (str, os.PathLike)):
        return load_spec(spec_or_path)
    raise InputError("spec", spec_or_path, "must be a Spec, a dict or a path to a TOML file")


def _check_device(device) -> str:
    if not isinstance(device, str) or not re.fullmatch(r"cpu|cuda(:\d+)?", device):
        raise InputError("device", device, "must be 'cpu', 'cuda' or 'cuda:N'")
    return device


def _kind(device: str) -> str:
    return device.split(":")[0]


def _check_resume(spec: Spec, task: Task, attrs: dict, device: str, out: Path):
    if list(attrs["params"]) != list(task.params) or list(attrs["outputs"]) != list(
            task.output_names()):
        raise InputError("task", spec.task, f"its params or outputs changed since the store at "
                         f"{out} was made; start a new store")
    if attrs["spec_key"] != spec.key():
        raise InputError("spec", spec.name, f"differs from the spec the store at {out} was made "
                         f"with; resume needs the same spec. Stored spec:\n{attrs['spec']}")
    if spec.shard_size is not None and spec.shard_size != attrs["shard_size"]:
        raise InputError("run.shard_size", spec.shard_size,
                         f"the store at {out} has shard_size {attrs['shard_size']}")
    if _kind(device) != _kind(attrs["device"]):
        raise InputError("device", device, f"the store at {out} was run on {attrs['device']}; "
                         "resume on the same kind of device")


def _checked(task: Task, res, n: int, where: str) -> dict:
    if not isinstance(res, Mapping):
        raise SweepError(f"{where}: task {task.name} returned {type(res).__name__}, not a dict")
    names = task.output_names()
    missing = [k for k in names if k not in res]
    extra = [k for k in res if k not in names]
    if missing or extra:
        raise SweepError(f"{where}: task {task.name} outputs: missing {missing}, undeclared {extra}")
    out = {}
    for name in names:
        arr = np.asarray(res[name])
        expected = (n,) + task.output_shape(name)
        if arr.shape != expected:
            raise SweepError(f"{where}: output {name} has shape {arr.shape}, expected {expected}")
        if name == "status" and not np.isin(arr, (0, 1, 2, 3)).all():
            raise SweepError(f"{where}: status values must be 0, 1, 2 or 3; got {np.unique(arr)}")
        out[name] = arr.astype(task.output_dtype(name), copy=False)
    return out


def _read_params(path: Path, task: Task) -> dict:
    import zarr

    with store._quiet():
        g = zarr.open_group(str(path), mode="r", zarr_format=3)
        out = {}
        for name, p in task.params.items():
            a = g[name][...]
            out[name] = np.array(a.tolist(), dtype=str) if p.kind == "str" else np.asarray(a, p.dtype)
    return out


def run_sweep(spec_or_path, out_dir, *, device: str = "cpu", workers: int | None = None,
              scheduler=None, resume: bool = False, progress: bool = True) -> Path:
    """Run (or, with ``resume=True``, continue) a sweep into the store ``out_dir``; returns its
    path. ``scheduler``: a Dask scheduler address, a ``distributed.Client`` or a cluster object;
    else a local pool of ``workers`` processes (default: the spec's ``[run] workers``, else
    ``os.cpu_count()`` on the CPU and 1 on CUDA; with one worker, or
    one shard left, shards run in this process). ``progress``: a tqdm bar on stderr (instances,
    rate, ETA). ``device`` is passed to the task ("cpu", "cuda", "cuda:N"). An existing store is
    never overwritten: without ``resume`` it is refused; with it, the spec, the shard size and
    the device kind must match the stored ones, and only unfinished shards run."""
    spec = as_spec(spec_or_path)
    device = _check_device(device)
    if workers is None and scheduler is None:
        workers = spec.workers  # the spec's [run] workers, if it names them
    if workers is not None:
        if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
            raise InputError("workers", workers, "must be an integer >= 1")
        if scheduler is not None:
            raise InputError("workers", workers, "sets the local pool; a Dask scheduler was given")
    task = get_task(spec.task)
    out = Path(out_dir)
    state = store.inspect(out)
    if state == "other":
        raise InputError("out_dir", str(out), "exists and is not a warp_ep sweep store; "
                         "refusing to touch it")
    if state == "store":
        if not resume:
            raise InputError("out_dir", str(out), "a sweep store already exists here; pass "
                             "resume=True (--resume) to continue it, or choose another path")
        _check_resume(spec, task, store.read_attrs(out), device, out)
        held = store.lock(out)
        store.clean_partials(out)
    else:
        shard_size = spec.shard_size or default_shard_size(device, task)
        design, params = expand(spec)
        held = store.create(out, spec, task, design, params, index_coords(design),
                            device=device, shard_size=shard_size)
        del params
    try:
        attrs = store.read_attrs(out)
        n, shard_size = attrs["n_instances"], attrs["shard_size"]
        bounds = shard_bounds(n, shard_size)
        outputs = {k: task.output_dtype(k) for k in task.output_names()}
        writer = store.Writer(out, outputs)
        done = writer.done()
        todo = [(k, a, b) for k, (a, b) in enumerate(bounds) if not done[k]]
        if not todo:
            print(f"sweep {spec.name!r} is complete: {n} instances in {len(bounds)} shards "
                  f"at {out}", file=sys.stderr)
            return out
        params = _read_params(out, task)
        seeds = _read_seeds(out)
        jobs = [(k, a, b, {name: v[a:b] for name, v in params.items()}, int(seeds[k]))
                for k, a, b in todo]
        _execute(task, jobs, device, writer, workers, scheduler, spec.retries,
                 _bar(spec, n, n - sum(b - a for _, a, b in todo), progress))
    finally:
        held.close()
    return out


def _read_seeds(path: Path) -> np.ndarray:
    import zarr

    with store._quiet():
        return zarr.open_group(str(path), mode="r", zarr_format=3)["shard_seed"][...]


def _bar(spec: Spec, total: int, initial: int, progress: bool):
    from tqdm.auto import tqdm

    return tqdm(total=total, initial=initial, unit="inst", desc=spec.name,
                file=sys.stderr, disable=not progress, dynamic_ncols=True, smoothing=0.1)


def _execute(task, jobs, device, writer, workers, scheduler, retries, bar):
    def finish(job, result):
        k, a, b = job[:3]
        res, seconds = result
        writer.write(k, a, b, _checked(task, res, b - a, f"shard {k}"), seconds)
        bar.update(b - a)

    try:
        if scheduler is not None:
            _run_dask(task, jobs, device, scheduler, retries, finish)
        else:
            # one process per core on the CPU; one per GPU on CUDA (the device is named)
            default = 1 if device.startswith("cuda") else (os.cpu_count() or 1)
            n_workers = min(workers or default, len(jobs))
            if n_workers == 1:
                for job in jobs:
                    finish(job, _call(task, job, device))
            else:
                _run_pool(task, jobs, device, n_workers, retries, finish)
    finally:
        bar.close()


def _failed(task, job, exc) -> SweepError:
    k, a, b = job[:3]
    return SweepError(f"shard {k} (instances {a}..{b - 1}) of task {task.name} failed: {exc!r}; "
                      "finished shards are kept, rerun with resume to continue")


def _call(task, job, device):
    try:
        return run_shard(task, job[3], device, job[4])
    except Exception as exc:
        raise _failed(task, job, exc) from exc


def _run_pool(task, jobs, device, n_workers, retries, finish):
    pending = {job[0]: job for job in jobs}
    ctx = multiprocessing.get_context("spawn")
    broken = 0
    while pending:
        ex = ProcessPoolExecutor(max_workers=min(n_workers, len(pending)), mp_context=ctx)
        try:
            futs = {ex.submit(run_shard, task, job[3], device, job[4]): job
                    for job in pending.values()}
            for fut in as_completed(futs):
                job = futs[fut]
                try:
                    res = fut.result()
                except BrokenProcessPool:
                    raise
                except Exception as exc:
                    raise _failed(task, job, exc) from exc
                finish(job, res)
                del pending[job[0]]
        except BrokenProcessPool as exc:  # a worker died (OOM killer, segfault): new pool
            broken += 1
            if broken > retries:
                raise SweepError(f"the process pool broke {broken} times; last: {exc!r}") from exc
        finally:
            ex.shutdown(wait=False, cancel_futures=True)


def _client(scheduler):
    import distributed

    if isinstance(scheduler, distributed.Client):
        return scheduler, False
    if isinstance(scheduler, str) or hasattr(scheduler, "scheduler_address"):
        return distributed.Client(scheduler), True
    raise InputError("scheduler", scheduler, "must be an address, a distributed.Client or a cluster")


def _run_dask(task, jobs, device, scheduler, retries, finish):
    import distributed

    client, own = _client(scheduler)
    token = uuid.uuid4().hex[:12]
    try:
        futs = [client.submit(run_shard, task, job[3], device, job[4], retries=retries,
                              pure=False, key=f"warp-ep-shard-{token}-{job[0]:06d}")
                for job in jobs]
        by_key = {f.key: job for f, job in zip(futs, jobs)}
        for fut in distributed.as_completed(futs):
            job = by_key[fut.key]
            try:
                res = fut.result()
            except Exception as exc:
                client.cancel(futs)
                raise _failed(task, job, exc) from exc
            finish(job, res)
            fut.release()
    finally:
        if own:
            client.close()
