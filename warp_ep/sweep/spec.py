"""Sweep specs: TOML in, a validated frozen :class:`Spec` out. Every check runs before any work.

Format (every key but ``task`` optional)::

    name = "k-b-grid"        # default: the file's stem (load_spec) or the task name
    task = "spring1d"        # a registered task (warp_ep.sweep.TASKS)
    description = "..."
    seed = 1                 # int >= 0; seeds the sampled design and every shard (default 0)
    repetitions = 1          # int >= 1; the whole design is run this many times

    [fixed]                  # task params held constant (the others keep their defaults)
    duration = 2.0           # a model is chosen the same way, e.g. model = "arm3" for tasks
                             # that have a "model" param

    [axes.K]                 # one table per swept param; exactly one of:
    log = [10, 1000, 9]      #   log    = [low, high, n]     n points, geometric, low, high > 0
    [axes.B]                 #   linear = [low, high, n]     n points, evenly spaced
    linear = [1, 20, 5]      #   values = [v0, v1, ...]      explicit, distinct
                             #   random = {low = .., high = .., n = .., log = false}
                             #   lhs    = {low = .., high = .., n = .., log = false}
    [run]
    shard_size = 256         # instances per shard (default sized for the device: 256 cpu,
                             # 65536 cuda, capped at 1 GiB of bytes_per_instance)
    memory_limit = "8 GiB"   # int bytes or "<number> [KMGT][i]B"; instances x the task's
                             # bytes_per_instance must not exceed it (default 8 GiB)
    retries = 3              # reruns of a failed shard (Dask retries / rebuilt local pool)
    workers = 8              # local processes when --workers is not given (default: one per
                             # core on the CPU, 1 on CUDA); never changes the results

Design. ``values``/``linear``/``log`` axes are *grid* axes, combined as an outer product in the
order they appear in the file (the last varies fastest). ``random``/``lhs`` axes are *sampled*
axes: they all share one design of ``n`` samples (so every sampled axis must give the same ``n``),
``random`` uniform (log-uniform with ``log = true``), ``lhs`` a Latin hypercube (each of the ``n``
equal strata of each axis, in the linear or log scale, hit exactly once). The sample set is one
more dimension, ``sample``, after the grid axes; ``repetition`` comes first. So instance order is
C order over ``(repetition, *grid axes, sample)``. Int params take rounded values (a grid whose
rounded values collide is refused); str params can only be swept with ``values``. Vector params
(``ParamSpec.shape`` not ``()``) take vectors wherever a bound or a value goes.

Validation raises :class:`warp_ep.errors.InputError` whose ``field`` is the path of the bad entry
(``axes.K.log[2]``, ``fixed.duration``, ``axes.B.lhs.n``, ``run.shard_size``) and whose message
shows the value: unknown keys at any level, unknown task or param, wrong types, non-finite
numbers, empty axes, n < 1, non-positive log bounds, values outside the ParamSpec range, a param
both fixed and swept, sampled axes with different n, repetitions < 1, and a design whose
instances x bytes_per_instance exceed ``run.memory_limit``.
"""

from __future__ import annotations

import dataclasses
import json
import math
import re
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Mapping

from ..errors import InputError
from .tasks import ParamSpec, Task, get_task, known_tasks

GRID_METHODS = ("values", "linear", "log")
SAMPLE_METHODS = ("random", "lhs")
METHODS = GRID_METHODS + SAMPLE_METHODS
TOP_KEYS = ("name", "task", "description", "seed", "repetitions", "fixed", "axes", "run")
RUN_KEYS = ("shard_size", "memory_limit", "retries", "workers")
SAMPLE_KEYS = ("low", "high", "n", "log")
DEFAULT_MEMORY_LIMIT = 8 * 2**30
MAX_INSTANCES = 2**40


@dataclass(frozen=True)
class Axis:
    """One swept param. ``values``: the explicit list (method "values"); ``low``/``high``/``n``:
    the range of the other methods; values and bounds are floats/ints/strs or nested tuples."""

    param: str
    method: str
    values: tuple | None = None
    low: object = None
    high: object = None
    n: int = 0
    log: bool = False

    @property
    def grid(self) -> bool:
        return self.method in GRID_METHODS

    @property
    def size(self) -> int:
        return len(self.values) if self.method == "values" else self.n

    def to_toml_value(self):
        if self.method == "values":
            return _plain(self.values)
        if self.method in ("linear", "log"):
            return [_plain(self.low), _plain(self.high), self.n]
        return {"low": _plain(self.low), "high": _plain(self.high), "n": self.n, "log": self.log}


@dataclass(frozen=True)
class Spec:
    task: str
    name: str
    seed: int = 0
    repetitions: int = 1
    description: str = ""
    fixed: tuple[tuple[str, object], ...] = ()
    axes: tuple[Axis, ...] = ()
    shard_size: int | None = None
    memory_limit: int = DEFAULT_MEMORY_LIMIT
    retries: int = 3
    workers: int | None = None
    source: str = field(default="", compare=False, repr=False)  # the TOML text, if any

    @property
    def fixed_dict(self) -> dict:
        return dict(self.fixed)

    @property
    def grid_axes(self) -> tuple[Axis, ...]:
        return tuple(a for a in self.axes if a.grid)

    @property
    def sampled_axes(self) -> tuple[Axis, ...]:
        return tuple(a for a in self.axes if not a.grid)

    @property
    def n_samples(self) -> int | None:
        s = self.sampled_axes
        return s[0].n if s else None

    @property
    def n_instances(self) -> int:
        return self.repetitions * math.prod(a.size for a in self.grid_axes) * (self.n_samples or 1)

    def to_dict(self) -> dict:
        """The spec as plain TOML-able data, defaults filled in."""
        run = {"memory_limit": self.memory_limit, "retries": self.retries}
        if self.shard_size is not None:
            run["shard_size"] = self.shard_size
        if self.workers is not None:
            run["workers"] = self.workers
        return {
            "name": self.name, "task": self.task, "description": self.description,
            "seed": self.seed, "repetitions": self.repetitions,
            "fixed": {k: _plain(v) for k, v in self.fixed},
            "axes": {a.param: {a.method: a.to_toml_value()} for a in self.axes},
            "run": run,
        }

    def key(self) -> str:
        """Canonical JSON of everything that determines the results (not memory_limit, retries,
        workers, shard_size: the store's layout checks the latter). Equal keys <=> equal sweeps."""
        d = self.to_dict()
        d["axes"] = [[k, v] for k, v in d["axes"].items()]  # axis order matters
        del d["run"]
        return json.dumps(d, sort_keys=True)

    def to_toml(self) -> str:
        return to_toml(self.to_dict())


# --------------------------------------------------------------------------------------------
# reading


def load_spec(path) -> Spec:
    """Read and validate a TOML spec file."""
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except OSError as exc:
        raise InputError("spec", str(path), f"cannot read the spec file: {exc.strerror}") from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise InputError("spec", str(path), f"not valid TOML: {exc}") from None
    return parse_spec(data, source=text, default_name=p.stem)


def parse_spec(data: Mapping, *, source: str | None = None, default_name: str | None = None) -> Spec:
    """Validate a spec given as a dict (as tomllib returns it) and return a frozen Spec."""
    if not isinstance(data, Mapping):
        raise InputError("spec", data, "must be a table (dict)")
    _no_unknown(data, TOP_KEYS, "")
    if "task" not in data:
        raise InputError("task", None, "missing: name the task to sweep")
    task_name = data["task"]
    if not isinstance(task_name, str):
        raise InputError("task", task_name, "must be a string")
    try:
        task = get_task(task_name)
    except KeyError:
        raise InputError("task", task_name, f"unknown task; known: {known_tasks()}") from None
    name = data.get("name", default_name or task_name)
    if not isinstance(name, str) or not name.strip():
        raise InputError("name", name, "must be a non-empty string")
    description = data.get("description", "")
    if not isinstance(description, str):
        raise InputError("description", description, "must be a string")
    seed = _int(data.get("seed", 0), "seed", 0, 2**63 - 1)
    repetitions = _int(data.get("repetitions", 1), "repetitions", 1)

    fixed_in = _table(data.get("fixed", {}), "fixed")
    fixed = []
    for key, value in fixed_in.items():
        p = _param(task, key, "fixed")
        fixed.append((key, coerce_value(p, value, f"fixed.{key}")))

    axes_in = _table(data.get("axes", {}), "axes")
    axes = []
    for key, table in axes_in.items():
        p = _param(task, key, "axes")
        if key in fixed_in:
            raise InputError(f"axes.{key}", table, f"also set in fixed.{key}; a param is fixed or swept")
        axes.append(_axis(p, table, f"axes.{key}"))
    sampled = [a for a in axes if not a.grid]
    for a in sampled[1:]:
        if a.n != sampled[0].n:
            first = sampled[0]
            raise InputError(f"axes.{a.param}.{a.method}.n", a.n, "sampled axes share one design; "
                             f"axes.{first.param}.{first.method}.n = {first.n}")

    run = _table(data.get("run", {}), "run")
    _no_unknown(run, RUN_KEYS, "run")
    shard_size = _int(run["shard_size"], "run.shard_size", 1) if "shard_size" in run else None
    retries = _int(run.get("retries", 3), "run.retries", 0, 100)
    memory_limit = _bytes(run.get("memory_limit", DEFAULT_MEMORY_LIMIT), "run.memory_limit")
    workers = _int(run["workers"], "run.workers", 1, 1024) if "workers" in run else None

    spec = Spec(task=task_name, name=name, seed=seed, repetitions=repetitions,
                description=description, fixed=tuple(fixed), axes=tuple(axes),
                shard_size=shard_size, memory_limit=memory_limit, retries=retries,
                workers=workers, source="")
    n = spec.n_instances
    need = n * task.bytes_per_instance
    if n > MAX_INSTANCES or need > memory_limit:
        raise InputError("run.memory_limit", memory_limit,
                         f"the design has {n} instances x {task.bytes_per_instance} B "
                         f"= {need / 2**30:.3g} GiB, over the limit; shrink the axes or raise it")
    return dataclasses.replace(spec, source=source if source is not None else spec.to_toml())


# --------------------------------------------------------------------------------------------
# checks


def _no_unknown(table: Mapping, allowed, path: str):
    for key in table:
        if key not in allowed:
            where = f"{path}.{key}" if path else str(key)
            raise InputError(where, table[key], f"unknown key; allowed: {', '.join(allowed)}")


def _table(value, path):
    if not isinstance(value, Mapping):
        raise InputError(path, value, "must be a table")
    return value


def _param(task: Task, key, path) -> ParamSpec:
    if key not in task.params:
        raise InputError(f"{path}.{key}", key,
                         f"unknown param of task {task.name}; known: {', '.join(task.params)}")
    return task.params[key]


def _is_int(v) -> bool:
    return isinstance(v, int) and not isinstance(v, bool)


def _int(value, path, low=None, high=None) -> int:
    if not _is_int(value):
        raise InputError(path, value, "must be an integer")
    if low is not None and value < low:
        raise InputError(path, value, f"must be >= {low}")
    if high is not None and value > high:
        raise InputError(path, value, f"must be <= {high}")
    return int(value)


def _number(value, path) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise InputError(path, value, "must be a number")
    if not math.isfinite(value):
        raise InputError(path, value, "must be finite")
    return value


_UNITS = {"": 1, "b": 1, "kb": 10**3, "mb": 10**6, "gb": 10**9, "tb": 10**12,
          "kib": 2**10, "mib": 2**20, "gib": 2**30, "tib": 2**40}


def _bytes(value, path) -> int:
    if _is_int(value):
        number, unit = value, ""
    elif isinstance(value, str):
        m = re.fullmatch(r"\s*([0-9]+(?:\.[0-9]*)?)\s*([A-Za-z]*)\s*", value)
        if not m or m.group(2).lower() not in _UNITS:
            raise InputError(path, value, 'must be bytes or like "8 GiB" (B, kB, MB, GB, KiB, ...)')
        number, unit = float(m.group(1)), m.group(2).lower()
    else:
        raise InputError(path, value, 'must be an int (bytes) or a string like "8 GiB"')
    out = int(number * _UNITS[unit])
    if out < 1:
        raise InputError(path, value, "must be positive")
    return out


def coerce_value(p: ParamSpec, value, path: str, shape=None):
    """Check ``value`` against ``p`` (kind, shape, range) and return it as a float/int/str or
    nested tuples of them. Errors name ``path`` (with ``[i]`` for vector components)."""
    shape = p.shape if shape is None else shape
    if shape:
        if not isinstance(value, (list, tuple)):
            raise InputError(path, value, f"must be a list of {shape[0]} (param shape {p.shape})")
        if len(value) != shape[0]:
            raise InputError(path, value, f"must have {shape[0]} entries (param shape {p.shape})")
        return tuple(coerce_value(p, v, f"{path}[{i}]", shape[1:]) for i, v in enumerate(value))
    if p.kind == "str":
        if not isinstance(value, str):
            raise InputError(path, value, f"must be a string (param {p.name} is a str)")
        return value
    if p.kind == "int":
        if not _is_int(value):
            raise InputError(path, value, f"must be an integer (param {p.name} is an int)")
    else:
        value = float(_number(value, path))
    if (p.low is not None and value < p.low) or (p.high is not None and value > p.high):
        raise InputError(path, value, f"outside the range [{p.low}, {p.high}] of param {p.name}")
    return value


def _flat(v):
    return [x for item in v for x in _flat(item)] if isinstance(v, tuple) else [v]


def _axis(p: ParamSpec, table, path) -> Axis:
    if not isinstance(table, Mapping):
        raise InputError(path, table, "must be a table with one of: " + ", ".join(METHODS))
    if not table:
        raise InputError(path, table, "empty axis: give one of " + ", ".join(METHODS))
    _no_unknown(table, METHODS, path)
    if len(table) > 1:
        second = list(table)[1]
        raise InputError(f"{path}.{second}", table[second], f"an axis takes one method; has {list(table)}")
    method, spec = next(iter(table.items()))
    mpath = f"{path}.{method}"
    if p.kind == "str" and method != "values":
        raise InputError(mpath, spec, f"param {p.name} is a str: sweep it with values = [...]")
    if method == "values":
        if not isinstance(spec, list):
            raise InputError(mpath, spec, "must be a list of values")
        if not spec:
            raise InputError(mpath, spec, "empty axis: give at least one value")
        vals = tuple(coerce_value(p, v, f"{mpath}[{i}]") for i, v in enumerate(spec))
        seen = {}
        for i, v in enumerate(vals):
            if v in seen:
                raise InputError(f"{mpath}[{i}]", spec[i], f"duplicate of {mpath}[{seen[v]}]; "
                                 "use repetitions to run a value again")
            seen[v] = i
        return Axis(p.name, "values", values=vals)
    if method in ("linear", "log"):
        if not isinstance(spec, list) or len(spec) != 3:
            raise InputError(mpath, spec, "must be [low, high, n]")
        low = coerce_value(p, spec[0], f"{mpath}[0]")
        high = coerce_value(p, spec[1], f"{mpath}[1]")
        n = _int(spec[2], f"{mpath}[2]", 1)
        _check_bounds(low, high, method == "log", mpath + "[0]", mpath + "[1]")
        if n == 1 and low != high:
            raise InputError(f"{mpath}[2]", n, "n = 1 needs low == high; use values = [x]")
        if p.kind == "int":
            from .design import grid_values  # local: design imports this module

            vals = grid_values(Axis(p.name, method, low=low, high=high, n=n), p)
            if len({tuple(v.ravel()) for v in vals.reshape(n, -1)}) < n:
                raise InputError(mpath, spec, "int param: the rounded points collide; use fewer")
        return Axis(p.name, method, low=low, high=high, n=n)
    # random / lhs
    if not isinstance(spec, Mapping):
        raise InputError(mpath, spec, "must be a table {low = .., high = .., n = .., log = false}")
    _no_unknown(spec, SAMPLE_KEYS, mpath)
    for key in ("low", "high", "n"):
        if key not in spec:
            raise InputError(f"{mpath}.{key}", None, "missing")
    low = coerce_value(p, spec["low"], f"{mpath}.low")
    high = coerce_value(p, spec["high"], f"{mpath}.high")
    n = _int(spec["n"], f"{mpath}.n", 1)
    log = spec.get("log", False)
    if not isinstance(log, bool):
        raise InputError(f"{mpath}.log", log, "must be true or false")
    _check_bounds(low, high, log, f"{mpath}.low", f"{mpath}.high")
    return Axis(p.name, method, low=low, high=high, n=n, log=log)


def _check_bounds(low, high, log, low_path, high_path):
    for i, (lo, hi) in enumerate(zip(_flat(low), _flat(high))):
        if log and lo <= 0:
            raise InputError(low_path, low, "log range bounds must be > 0")
        if log and hi <= 0:
            raise InputError(high_path, high, "log range bounds must be > 0")
        if hi < lo:
            raise InputError(high_path, high, f"high must be >= low ({low!r})")


# --------------------------------------------------------------------------------------------
# writing


def _plain(v):
    return [_plain(x) for x in v] if isinstance(v, (tuple, list)) else v


def _toml_value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (int, float)):
        return repr(v)
    if isinstance(v, str):
        return _toml_str(v)
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    if isinstance(v, Mapping):
        return "{" + ", ".join(f"{_toml_key(k)} = {_toml_value(x)}" for k, x in v.items()) + "}"
    raise TypeError(f"cannot write {v!r} as TOML")


def _toml_str(s: str) -> str:
    def esc(c):
        if c in '"\\':
            return "\\" + c
        return f"\\u{ord(c):04x}" if ord(c) < 0x20 or ord(c) == 0x7F else c

    return '"' + "".join(esc(c) for c in s) + '"'


def _toml_key(k: str) -> str:
    return k if re.fullmatch(r"[A-Za-z0-9_-]+", k) else _toml_str(k)


def to_toml(d: Mapping) -> str:
    """Write a spec dict (as :meth:`Spec.to_dict` gives) as TOML text."""
    lines = [f"{_toml_key(k)} = {_toml_value(v)}" for k, v in d.items() if not isinstance(v, Mapping)]
    for k, v in d.items():
        if not isinstance(v, Mapping):
            continue
        if k == "axes":
            for ax, body in v.items():
                lines += ["", f"[axes.{_toml_key(ax)}]"]
                lines += [f"{_toml_key(m)} = {_toml_value(x)}" for m, x in body.items()]
        else:
            lines += ["", f"[{_toml_key(k)}]"]
            lines += [f"{_toml_key(m)} = {_toml_value(x)}" for m, x in v.items()]
    return "\n".join(lines) + "\n"
