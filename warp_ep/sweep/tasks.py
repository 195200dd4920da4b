"""The task interface of the sweep machinery, the task registry, and the built-in ``spring1d``.

A *task* is anything that maps a batch of per-instance parameters to per-instance scalar outputs.
The sweep machinery (spec, design, store, runner) knows tasks only through this interface, so it
is independent of the physics. The physics tasks ("reach", "via-reach", "walk", "grasp") live in
``warp_ep/tasks_*.py`` and call :func:`register_task` when imported; :func:`get_task` imports
those modules the first time it is asked for a name it does not know. This module itself never
imports warp.

Contract of ``Task.run(params, *, device, seed)``:

* ``params`` maps every name in ``Task.params`` to an array of shape ``(N, *ParamSpec.shape)``
  (float64 for "float", int64 for "int", numpy str for "str");
* it returns a dict with one ``(N, *Task.output_shape(name))`` array (``(N,)`` for scalar
  scores) per name in ``Task.outputs`` plus ``"status"``
  (int8: 0 running/ok, 1 settled, 2 diverged, 3 fallen);
* it is deterministic given ``(params, device, seed)``; ``seed`` is the shard's seed (derived from
  the spec seed and the shard index), to be used for any randomness inside the task;
* it must be a module-level function so that the ``Task`` pickles by reference into worker
  processes (spawned pool workers and Dask workers import its module).

``spring1d`` is the machinery's self-check task: one 1-DOF linear damped spring, mass 1 kg,
``x'' = K (r(t) - x) - B x'`` with the rest position ``r(t) = x_ep * min(t / T, 1)`` ramping from
0 to the EP over ``T`` seconds (paper Eq. 8 in one dimension), starting at rest at x = 0. It is
evaluated by its exact closed-form solution sampled every ``dt`` seconds up to ``duration``
(the last sample is exactly ``t = duration``); ``dt`` sets the cost (about ``duration / dt``
samples per instance), which the tests use to make shards slow enough to be killed mid-run.
"""

from __future__ import annotations

import importlib
import pkgutil
from dataclasses import dataclass, field
from typing import Callable, Mapping

import numpy as np

KINDS = ("float", "int", "str")
STATUS_DOC = "int8: 0 running/ok, 1 settled, 2 diverged, 3 fallen (-1 in a store: not run yet)"
#: names the store uses for its own variables; no task param or output may take them
RESERVED = frozenset({"instance", "repetition", "sample", "shard", "shard_done", "shard_seed",
                       "shard_seconds"})
OUTPUT_DTYPES = ("float64", "float32", "int8", "int16", "int32", "int64")


@dataclass(frozen=True)
class ParamSpec:
    """One sweepable or fixed parameter of a task. ``low``/``high``: allowed range, inclusive."""

    name: str
    kind: str  # "float" | "int" | "str"
    default: object
    low: float | None = None
    high: float | None = None
    shape: tuple = ()  # per-instance shape, e.g. (2,) for a 2-D target; () scalar
    doc: str = ""

    @property
    def dtype(self) -> np.dtype:
        return np.dtype({"float": np.float64, "int": np.int64, "str": np.str_}[self.kind])


@dataclass(frozen=True)
class Task:
    """A batched computation the sweep machinery can run; see the module docstring."""

    name: str
    params: dict[str, ParamSpec]
    outputs: dict[str, str]  # output name -> one-line doc with units
    run: Callable[..., dict[str, np.ndarray]]
    bytes_per_instance: int = 1024  # memory estimate, for the "too large" check
    #: numpy dtype per output (one of OUTPUT_DTYPES); default float64. "status" is always int8.
    dtypes: Mapping[str, str] = field(default_factory=dict)
    doc: str = ""
    #: per-instance shape of array outputs (e.g. a subsampled hand path (50, 2)); default ()
    output_shapes: Mapping[str, tuple] = field(default_factory=dict)

    def output_names(self) -> tuple[str, ...]:
        """The outputs a store keeps: the declared ones, then ``status``."""
        return tuple(k for k in self.outputs if k != "status") + ("status",)

    def output_shape(self, name: str) -> tuple:
        return tuple(self.output_shapes.get(name, ()))

    def output_dtype(self, name: str) -> np.dtype:
        return np.dtype("int8") if name == "status" else np.dtype(self.dtypes.get(name, "float64"))


TASKS: dict[str, Task] = {}


def register_task(task: Task, *, replace: bool = False) -> Task:
    """Add ``task`` to :data:`TASKS` (checked for consistency). Registering the identical task again
    is a no-op; a different task under a taken name needs ``replace=True``."""
    if not isinstance(task, Task):
        raise TypeError(f"register_task needs a Task, got {type(task).__name__}")
    if not task.name or not isinstance(task.name, str):
        raise ValueError(f"task name must be a non-empty string, got {task.name!r}")
    if not callable(task.run):
        raise ValueError(f"task {task.name}: run must be callable")
    if not isinstance(task.bytes_per_instance, int) or task.bytes_per_instance < 1:
        raise ValueError(f"task {task.name}: bytes_per_instance must be a positive int")
    for key, p in task.params.items():
        if not isinstance(p, ParamSpec) or p.name != key:
            raise ValueError(f"task {task.name}: params[{key!r}] must be a ParamSpec named {key!r}")
        if p.kind not in KINDS:
            raise ValueError(f"task {task.name}: param {key} has kind {p.kind!r}; one of {KINDS}")
        if key in RESERVED or key in task.outputs:
            raise ValueError(f"task {task.name}: param name {key!r} is reserved or an output name")
        if not all(isinstance(s, int) and s >= 1 for s in p.shape):
            raise ValueError(f"task {task.name}: param {key} has a bad shape {p.shape!r}")
    for key in task.outputs:
        if key in RESERVED:
            raise ValueError(f"task {task.name}: output name {key!r} is reserved")
    for key, shape in task.output_shapes.items():
        if key not in task.outputs or key == "status" or \
                not all(isinstance(d, int) and d >= 1 for d in shape):
            raise ValueError(f"task {task.name}: output_shapes[{key!r}]={shape!r}: bad shape")
    for key, dt in task.dtypes.items():
        if key not in task.outputs or (key != "status" and str(dt) not in OUTPUT_DTYPES):
            raise ValueError(f"task {task.name}: dtypes[{key!r}]={dt!r}: not an output / dtype")
    old = TASKS.get(task.name)
    if old is not None and old != task and not replace:
        raise ValueError(f"a different task named {task.name!r} is already registered")
    TASKS[task.name] = task
    return task


def _discover() -> list[str]:
    """Import every ``warp_ep.tasks_*`` module (they register their tasks). Returns the failures."""
    import warp_ep

    failures = []
    for info in pkgutil.iter_modules(warp_ep.__path__):
        if info.name.startswith("tasks_"):
            try:
                importlib.import_module(f"warp_ep.{info.name}")
            except Exception as exc:  # a broken physics module must not hide the built-in tasks
                failures.append(f"warp_ep.{info.name}: {exc!r}")
    return failures


def get_task(name: str) -> Task:
    """The registered task ``name``, importing ``warp_ep.tasks_*`` if needed; KeyError if none."""
    if name not in TASKS:
        failures = _discover()
        if name not in TASKS:
            raise KeyError(name, failures)
    return TASKS[name]


def known_tasks() -> list[str]:
    _discover()
    return sorted(TASKS)


# --------------------------------------------------------------------------------------------
# spring1d: the built-in self-check task
# --------------------------------------------------------------------------------------------


def _homogeneous(t, sig, w2, K):
    """``ch = e^{-sig t} cos(w t)`` and ``sh = e^{-sig t} sin(w t) / w`` with ``w = sqrt(w2)``
    (imaginary when w2 < 0), in forms that neither overflow nor cancel in any damping regime."""
    with np.errstate(all="ignore"):
        w = np.sqrt(np.abs(w2))
        wsafe = np.where(w > 0, w, 1.0)
        e = np.exp(-sig * t)
        # underdamped
        ch_u, sh_u = e * np.cos(w * t), e * np.sin(w * t) / wsafe
        # overdamped: modes sig -/+ a, the slow one written without cancellation
        slow = np.exp((-K / (sig + wsafe)) * t)
        fast = np.exp(-(sig + wsafe) * t)
        ch_o = 0.5 * (slow + fast)
        sh_o = np.where(w * t < 0.5, e * np.sinh(w * t) / wsafe, (slow - fast) / (2 * wsafe))
        ch = np.where(w2 > 0, ch_u, np.where(w2 < 0, ch_o, e))
        sh = np.where(w2 > 0, sh_u, np.where(w2 < 0, sh_o, t * e))
    return ch, sh


def _ramp_response(t, K, B):
    """Position and velocity of the unit system (m = 1) driven by the rest position r(t) = t,
    from rest at 0; zero for t <= 0."""
    sig, w2 = 0.5 * B, K - 0.25 * B * B
    tp = np.maximum(t, 0.0)
    ch, sh = _homogeneous(tp, sig, w2, K)
    c1, c2 = B / K, B * B / (2 * K) - 1.0
    x = tp - c1 + c1 * ch + c2 * sh
    v = 1.0 + c1 * (-sig * ch - w2 * sh) + c2 * (ch - sig * sh)
    return np.where(t > 0, x, 0.0), np.where(t > 0, v, 0.0)


def spring1d_trajectory(t, K, B, T, x_ep):
    """Exact position and velocity of spring1d at times ``t`` (broadcasting)."""
    x1, v1 = _ramp_response(t, K, B)
    x2, v2 = _ramp_response(t - T, K, B)
    scale = x_ep / T
    return scale * (x1 - x2), scale * (v1 - v2)


def _spring1d_run(params, *, device: str = "cpu", seed: int = 0, block: int = 2048):
    K, B, T, x_ep, duration, dt = (
        np.asarray(params[k], dtype=np.float64)[:, None]
        for k in ("K", "B", "T", "x_ep", "duration", "dt")
    )
    n = K.shape[0]
    steps = np.ceil(duration[:, 0] / dt[:, 0] - 1e-9).astype(np.int64)  # samples 0..steps
    n_samples = int(steps.max()) + 1 if n else 0
    band = 0.02 * np.abs(x_ep)
    sign = np.sign(x_ep)
    overshoot = np.zeros((n, 1))
    peak = np.zeros((n, 1))
    last_out = np.full((n, 1), -1, dtype=np.int64)
    finite = np.ones((n, 1), dtype=bool)
    x_end = np.zeros((n, 1))
    for k0 in range(0, n_samples, block):
        k = np.arange(k0, min(k0 + block, n_samples), dtype=np.int64)[None, :]
        k = np.minimum(k, steps[:, None])  # samples past an instance's end repeat its last one
        t = np.where(k == steps[:, None], duration, k * dt)
        x, v = spring1d_trajectory(t, K, B, T, x_ep)
        finite &= np.all(np.isfinite(x) & np.isfinite(v), axis=1, keepdims=True)
        err = x - x_ep
        overshoot = np.maximum(overshoot, np.max(sign * err, axis=1, keepdims=True))
        peak = np.maximum(peak, np.max(np.abs(v), axis=1, keepdims=True))
        out = np.abs(err) > band
        idx = np.where(out, k, -1).max(axis=1, keepdims=True)
        last_out = np.maximum(last_out, idx)
        x_end = np.where(k[:, -1:] == steps[:, None], x[:, -1:], x_end)
    settled = last_out[:, 0] < steps
    t_settle = np.where(last_out[:, 0] < 0, 0.0, np.minimum((last_out[:, 0] + 1) * dt[:, 0],
                                                             duration[:, 0]))
    res = {
        "final_error": np.abs(x_end[:, 0] - x_ep[:, 0]),
        "overshoot": np.maximum(overshoot[:, 0], 0.0),
        "settling_time": np.where(settled, t_settle, np.nan),
        "peak_speed": peak[:, 0],
    }
    status = np.where(settled, 1, 0).astype(np.int8)
    bad = ~finite[:, 0]
    status[bad] = 2
    for key in res:
        res[key] = np.where(bad, np.nan, res[key])
    res["status"] = status
    return res


SPRING1D = register_task(
    Task(
        name="spring1d",
        params={
            "K": ParamSpec("K", "float", 100.0, 1e-3, 1e6, doc="stiffness, N/m"),
            "B": ParamSpec("B", "float", 10.0, 0.0, 1e4, doc="damping, N s/m"),
            "T": ParamSpec("T", "float", 0.5, 1e-4, 1e3, doc="ramp duration of the rest position, s"),
            "x_ep": ParamSpec("x_ep", "float", 0.1, -1e3, 1e3, doc="equilibrium point, m"),
            "duration": ParamSpec("duration", "float", 2.0, 1e-3, 1e4, doc="simulated time, s"),
            "dt": ParamSpec("dt", "float", 1e-3, 1e-7, 1.0, doc="sampling step of the outputs, s"),
        },
        outputs={
            "final_error": "|x(duration) - x_ep|, m",
            "overshoot": "max over t of (x - x_ep) * sign(x_ep), clipped at 0, m",
            "settling_time": "time after which |x - x_ep| <= 2% |x_ep| to the end, s (NaN: never)",
            "peak_speed": "max |x'| over the samples, m/s",
            "status": STATUS_DOC,
        },
        run=_spring1d_run,
        bytes_per_instance=256,
        doc="1-DOF damped spring with a ramped rest position, exact closed form (self-check)",
    )
)
