"""Expansion of a validated Spec into per-instance parameter arrays, and the shard layout.

Instance order is C order over the design dims ``(repetition, *grid axes in spec order, sample)``
(``sample`` only when the spec has sampled axes): instance ``i`` has the multi-index
``np.unravel_index(i, design.shape)``. Grid axes: ``values`` as given, ``linear`` by
``np.linspace``, ``log`` by ``np.geomspace`` (both with exact end points). Sampled axes draw from
one generator, ``np.random.default_rng(SeedSequence([seed, 0]))``, axis after axis in spec order;
``random`` is uniform on ``[low, high)`` (in log scale with ``log = true``), ``lhs`` puts, per
axis and vector component, one sample in each of the ``n`` equal strata
(``(permutation(n) + U[0, 1)) / n``). Int params are rounded to the nearest integer.

Shards are the contiguous instance ranges ``[k * shard_size, min((k + 1) * shard_size, N))``;
they depend only on the spec (and the device, when the spec leaves shard_size unset), never on
the number of workers. Shard ``k`` runs with the task seed ``shard_seed(spec.seed, k)``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .spec import Axis, Spec
from .tasks import ParamSpec, Task, get_task

DEFAULT_SHARD = {"cpu": 256, "cuda": 65536}
SHARD_BYTES = 2**30


@dataclass(frozen=True)
class Design:
    """The axis coordinates of an expanded spec.

    ``dims``/``shape``: the design dims in instance order; ``axes``: the coordinate values of each
    dim (``repetition`` and ``sample`` get ``arange``; a grid param its values, shape
    ``(n, *param shape)``); ``samples``: each sampled param's values, shape ``(n, *param shape)``.
    """

    dims: tuple[str, ...]
    shape: tuple[int, ...]
    axes: dict
    samples: dict

    @property
    def n_instances(self) -> int:
        return math.prod(self.shape)

    @property
    def grid_params(self) -> tuple[str, ...]:
        return tuple(d for d in self.dims if d not in ("repetition", "sample"))


def _as_array(value, p: ParamSpec) -> np.ndarray:
    return np.asarray(value, dtype=p.dtype)


def grid_values(axis: Axis, p: ParamSpec) -> np.ndarray:
    """The values of a grid axis, shape ``(n, *p.shape)``."""
    if axis.method == "values":
        out = np.asarray(axis.values, dtype=p.dtype if p.kind != "float" else np.float64)
    else:
        lo, hi = np.asarray(axis.low, np.float64), np.asarray(axis.high, np.float64)
        fn = np.linspace if axis.method == "linear" else np.geomspace
        out = fn(lo, hi, axis.n) if axis.n > 1 else lo[None].copy()
    if p.kind == "int":
        out = np.rint(out).astype(np.int64)
    return out


def sample_values(axes, params: dict, seed: int) -> dict:
    """Draw the sampled design: ``{param: (n, *shape) array}``."""
    if not axes:
        return {}
    n = axes[0].n
    rng = np.random.default_rng(np.random.SeedSequence([seed, 0]))
    out = {}
    for axis in axes:
        p = params[axis.param]
        lo = np.broadcast_to(np.asarray(axis.low, np.float64), p.shape)
        hi = np.broadcast_to(np.asarray(axis.high, np.float64), p.shape)
        k = math.prod(p.shape)
        if axis.method == "random":
            u = rng.random((n, k))
        else:  # lhs: each component its own permutation of the n strata
            strata = rng.permuted(np.tile(np.arange(n), (k, 1)), axis=1).T
            u = (strata + rng.random((n, k))) / n
        u = u.reshape((n, *p.shape))
        if axis.log:
            a, b = np.log(lo), np.log(hi)
            x = np.exp(a + u * (b - a))
        else:
            x = lo + u * (hi - lo)
        x = np.clip(x, lo, hi)
        if p.kind == "int":
            x = np.rint(x).astype(np.int64)
        out[axis.param] = x
    return out


def design_of(spec: Spec, task: Task | None = None) -> Design:
    task = task or get_task(spec.task)
    dims, shape, axes = ["repetition"], [spec.repetitions], {"repetition": np.arange(spec.repetitions)}
    for axis in spec.grid_axes:
        vals = grid_values(axis, task.params[axis.param])
        dims.append(axis.param)
        shape.append(len(vals))
        axes[axis.param] = vals
    samples = sample_values(spec.sampled_axes, task.params, spec.seed)
    if samples:
        dims.append("sample")
        shape.append(spec.n_samples)
        axes["sample"] = np.arange(spec.n_samples)
    return Design(tuple(dims), tuple(shape), axes, samples)


def expand(spec: Spec) -> tuple[Design, dict[str, np.ndarray]]:
    """``(design, params)``: the axis coordinates and one ``(N, *shape)`` array per task param
    (swept, fixed and default ones alike), in instance order."""
    task = get_task(spec.task)
    design = design_of(spec, task)
    n = design.n_instances
    fixed = spec.fixed_dict
    nd = len(design.dims)
    params = {}
    for name, p in task.params.items():
        if name in design.axes:
            d = design.dims.index(name)
            vals = design.axes[name]
            view = vals.reshape((1,) * d + (len(vals),) + (1,) * (nd - d - 1) + p.shape)
        elif name in design.samples:
            vals = design.samples[name]
            view = vals.reshape((1,) * (nd - 1) + (len(vals),) + p.shape)
        else:
            view = _as_array(fixed.get(name, p.default), p).reshape((1,) * nd + p.shape)
        full = np.broadcast_to(view, design.shape + p.shape)
        params[name] = np.ascontiguousarray(full).reshape((n, *p.shape))
    return design, params


def index_coords(design: Design) -> dict[str, np.ndarray]:
    """Per-instance ``repetition`` (and ``sample``) indices, int32."""
    idx = np.unravel_index(np.arange(design.n_instances), design.shape)
    out = {"repetition": idx[0].astype(np.int32)}
    if "sample" in design.dims:
        out["sample"] = idx[-1].astype(np.int32)
    return out


def default_shard_size(device: str, task: Task) -> int:
    kind = "cuda" if device.startswith("cuda") else "cpu"
    return max(1, min(DEFAULT_SHARD[kind], SHARD_BYTES // task.bytes_per_instance))


def shard_bounds(n_instances: int, shard_size: int) -> list[tuple[int, int]]:
    return [(a, min(a + shard_size, n_instances)) for a in range(0, n_instances, shard_size)]


def shard_seed(seed: int, k: int) -> int:
    """The task seed of shard ``k``: a 31-bit int derived from the spec seed and ``k``."""
    return int(np.random.SeedSequence([seed, 1, k]).generate_state(1, np.uint32)[0] & 0x7FFFFFFF)
