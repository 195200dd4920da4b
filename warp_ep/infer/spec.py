"""Inference specs: TOML (or a dict) in, a validated frozen :class:`InferSpec` out.

Every check runs here, before any planning, simulation or sampling; a bad entry raises
:class:`warp_ep.errors.InputError` whose ``field`` is the path of the entry (``noise.sigma``,
``params.K.low``, ``sampler.walkers``). The format is documented in ``docs/inference.md``; in
short::

    name = "arm3-KBT"
    [data]     file = "package:observed_reach.csv"   # or a path relative to the spec file
    [model]    name, target ([x, z] m or "observed"), q_start, dt, duration, record_every,
               integrator, precision, device, rest_mode, spring_mode, ramp ("round"|"interpolate")
    [fixed]    K, B (scalar or one per spring), T (s), ep (rad offsets, one per joint)
    [noise]    sigma (m, or rad for joint-angle data); omit it and give [params.sigma] to infer it
    [params.NAME]  prior = "log-uniform"|"log-normal"|"normal"|"uniform", low, high,
                   mean + sd (normal) or median + sd_log (log-normal), init = [lo, hi] (optional)
    [sampler]  walkers, max_steps, check_every, tau_factor, tau_rtol, seed, moves, init,
               init_draws, init_spread, predictive_draws
    [truth]    known values (synthetic data): drawn on the plots, reported in the summary

Parameter names: ``K``/``B`` (one value for every spring), ``K_scale``/``B_scale`` (a factor on
the fixed per-spring values), ``K.<spring>``/``B.<spring>`` (one spring), ``T`` (ramp duration,
s), ``ep.<joint>`` (offset added to the planned EP, rad), ``target.<x|y|z>`` (the reach target,
m; re-planned every call), ``sigma`` (noise sd). ``[params.K.shoulder]`` is the same as
``[params."K.shoulder"]``.
"""

from __future__ import annotations

import json
import tomllib
from dataclasses import asdict, dataclass, field
from pathlib import Path

from ..errors import InputError, WarpEPError
from ..models import get_model
from .priors import (PRIOR_KINDS, Prior, _choice, _finite, _int, _known, _nonneg, _per,
                     _positive, _str, _table, _vector)

PRIOR_KEYS = {"prior", "low", "high", "mean", "sd", "median", "sd_log", "init"}
TOP_KEYS = ("name", "description", "data", "model", "fixed", "noise", "params", "sampler",
            "truth")
DATA_KEYS = ("file",)
MODEL_KEYS = ("name", "target", "q_start", "dt", "duration", "record_every", "integrator",
              "precision", "device", "rest_mode", "spring_mode", "ramp", "target_window")
FIXED_KEYS = ("K", "B", "T", "ep")
NOISE_KEYS = ("sigma",)
SAMPLER_KEYS = ("walkers", "max_steps", "check_every", "tau_factor", "tau_rtol", "seed", "moves",
                "init", "init_draws", "init_spread", "predictive_draws")
MOVES = ("stretch", "de", "de-snooker")
INITS = ("prior", "ball")
RAMPS = ("round", "interpolate")
UNITS = {"K": "N/m", "B": "N s/m", "K_scale": "-", "B_scale": "-", "T": "s", "ep": "rad",
         "target": "m", "sigma": "m"}


@dataclass(frozen=True)
class Param:
    """One inferred quantity: ``name`` as in the spec, ``kind`` its family (K, B, K_scale, B_scale,
    T, ep, target, sigma), ``index`` the spring, joint or axis it sets (None: all/none)."""

    name: str
    kind: str
    index: int | None
    prior: Prior
    init: tuple[float, float] | None = None
    unit: str = ""

    @property
    def label(self) -> str:
        return f"{self.name} ({self.unit})" if self.unit and self.unit != "-" else self.name


@dataclass(frozen=True)
class SamplerOptions:
    walkers: int = 32
    max_steps: int = 10000
    check_every: int = 100
    tau_factor: float = 50.0
    tau_rtol: float | None = 0.05
    seed: int = 0
    moves: str = "de-snooker"
    init: str = "ball"
    init_draws: int = 1024
    init_spread: float = 0.01
    predictive_draws: int = 100


@dataclass(frozen=True)
class InferSpec:
    name: str
    data_file: str  # resolved path, or "package:<name>"
    model: str
    target: tuple | str  # task-plane or world point, or "observed"
    q_start: tuple | None
    dt: float
    duration: float | None  # None: the last observed time
    record_every: int
    integrator: str
    precision: str
    device: str
    rest_mode: str
    spring_mode: str
    ramp: str
    target_window: float
    fixed: dict  # K, B (tuple per spring), T (s), ep (tuple per joint)
    sigma: float | None
    params: tuple[Param, ...]
    sampler: SamplerOptions
    truth: dict = field(default_factory=dict)
    description: str = ""
    source: str = ""  # the spec file, if any

    @property
    def names(self) -> list[str]:
        return [p.name for p in self.params]

    @property
    def ndim(self) -> int:
        return len(self.params)

    def fingerprint(self) -> str:
        """What a chain depends on (not the sampler's run length or output options)."""
        keep = asdict(self)
        for k in ("sampler", "truth", "description", "source", "name"):
            keep.pop(k)
        return json.dumps(keep, sort_keys=True, default=str)


# ---- parsing ------------------------------------------------------------------------------------
def load_spec(path) -> InferSpec:
    """Read and validate a TOML spec; relative data paths are taken from the spec's folder."""
    file = Path(path)
    if not file.is_file():
        raise InputError("spec", str(path), "file does not exist")
    try:
        raw = tomllib.loads(file.read_text())
    except tomllib.TOMLDecodeError as err:
        raise InputError("spec", str(path), f"is not valid TOML ({err})") from None
    raw.setdefault("name", file.stem)
    return parse_spec(raw, base_dir=file.parent, source=str(file))


def parse_spec(raw: dict, *, base_dir=".", source: str = "") -> InferSpec:
    """Validate a spec given as a dict (the TOML's tables); see the module docstring."""
    if not isinstance(raw, dict):
        raise InputError("spec", type(raw).__name__, "must be a table (dict)")
    _known("", raw, TOP_KEYS)
    data = _table(raw, "data", DATA_KEYS)
    if "file" not in data:
        raise InputError("data.file", None, "is required: the observed trajectory (CSV or NPZ)")
    data_file = _str(data["file"], "data.file")
    if not data_file.startswith("package:"):
        data_file = str((Path(base_dir) / data_file).resolve())
    m = _table(raw, "model", MODEL_KEYS)
    model_name = _str(m.get("name", "arm3"), "model.name")
    try:
        model = get_model(model_name)
    except WarpEPError as err:
        raise InputError("model.name", model_name, str(err)) from None
    S, n = model.n_springs, model.n_dof
    target = m.get("target", "observed")
    if isinstance(target, str):
        if target != "observed":
            raise InputError("model.target", target, 'must be a point [x, z] (m) or "observed"')
    else:
        dims = 2 if model.planar_axes else 3
        target = _vector(target, "model.target", (dims, 3) if dims == 2 else (3,))
    q_start = m.get("q_start")
    if q_start is not None:
        q_start = _vector(q_start, "model.q_start", (n,))
    dt = _positive(m.get("dt", 1e-3), "model.dt")
    duration = m.get("duration")
    if duration is not None:
        duration = _positive(duration, "model.duration")
        if duration < 2 * dt:
            raise InputError("model.duration", duration, f"must be at least two steps (2 x {dt})")
    record_every = _int(m.get("record_every", 10), "model.record_every", 1)
    choices = {"integrator": ("euler", "rk4", "eulerdamp"), "precision": ("float32", "float64"),
               "rest_mode": ("hold", "kinematic"), "spring_mode": ("muscle", "joint"),
               "ramp": RAMPS}
    defaults = {"integrator": "euler", "precision": "float32", "rest_mode": "hold",
                "spring_mode": "muscle", "ramp": "interpolate"}
    opts = {k: _choice(m.get(k, defaults[k]), f"model.{k}", v) for k, v in choices.items()}
    device = _str(m.get("device", "cpu"), "model.device")
    if not (device in ("cpu", "cuda") or (device.startswith("cuda:") and device[5:].isdigit())):
        raise InputError("model.device", device, 'must be "cpu", "cuda" or "cuda:N"')
    target_window = float(_nonneg(m.get("target_window", 0.05), "model.target_window"))

    fx = _table(raw, "fixed", FIXED_KEYS)
    fixed = {
        "K": _per(fx.get("K", model.spring_stiffness), "fixed.K", S, positive=True),
        "B": _per(fx.get("B", model.spring_damping), "fixed.B", S, positive=False),
        "T": _positive(fx.get("T", 0.6), "fixed.T"),
        "ep": _per(fx.get("ep", 0.0), "fixed.ep", n, positive=None),
    }
    params = _params(raw.get("params", {}), model)
    names = [p.name for p in params]
    for key in fx:  # fixed K/B/ep are the base of K.<spring>, K_scale, ep.<joint>; but
        if key in names:  # a quantity set whole is either fixed or inferred, never both
            raise InputError(f"fixed.{key}", fx[key], f"is also inferred (params.{key}); "
                             "remove one of the two")
    if isinstance(target, str) and any(p.startswith("target.") for p in names):
        raise InputError("model.target", target, "target.* params need a target point to "
                         "complete (give model.target = [x, z])")
    noise = _table(raw, "noise", NOISE_KEYS)
    sigma = None
    if "sigma" in noise:
        sigma = _positive(noise["sigma"], "noise.sigma")
        if "sigma" in names:
            raise InputError("noise.sigma", sigma, "is also inferred (params.sigma); remove one")
    elif "sigma" not in names:
        raise InputError("noise.sigma", None, "give the noise sd (m; rad for joint-angle data) "
                         "or infer it with a [params.sigma] prior")
    if not params:
        raise InputError("params", {}, "no parameter to infer; add a [params.NAME] table")
    sampler = _sampler(_table(raw, "sampler", SAMPLER_KEYS), len(params))
    truth = raw.get("truth", {})
    if not isinstance(truth, dict):
        raise InputError("truth", truth, "must be a table of known parameter values")
    for k, v in truth.items():
        if k not in names:
            raise InputError(f"truth.{k}", v, f"is not an inferred parameter ({names})")
        _finite(v, f"truth.{k}")
    return InferSpec(
        name=_str(raw.get("name", "inference"), "name"), data_file=data_file, model=model_name,
        target=target if isinstance(target, str) else tuple(target), q_start=None
        if q_start is None else tuple(q_start), dt=dt, duration=duration,
        record_every=record_every, device=device, target_window=target_window, fixed=fixed,
        sigma=sigma, params=tuple(params), sampler=sampler,
        truth={k: float(v) for k, v in truth.items()},
        description=str(raw.get("description", "")), source=source, **opts)


def _params(table, model) -> list[Param]:
    if not isinstance(table, dict):
        raise InputError("params", table, "must be a table of [params.NAME] tables")
    flat = {}
    for name, entry in table.items():
        if isinstance(entry, dict) and "prior" not in entry and entry and \
                all(isinstance(v, dict) for v in entry.values()):
            flat.update({f"{name}.{k}": v for k, v in entry.items()})  # [params.K.shoulder]
        else:
            flat[name] = entry
    out = []
    for name, entry in flat.items():
        kind, index = _param_target(name, model)
        out.append(_param(name, kind, index, entry))
    names = [p.name for p in out]
    for fam in ("K", "B"):
        group = [p for p in names if p == fam or p == f"{fam}_scale" or p.startswith(f"{fam}.")]
        if len(group) > 1 and (fam in group or f"{fam}_scale" in group):
            raise InputError(f"params.{group[1]}", group, f"{fam!r}/{fam + '_scale'!r} set every "
                             "spring: they cannot be combined with other "
                             f"{fam} parameters")
    return out


def _param_target(name: str, model) -> tuple[str, int | None]:
    field_ = f"params.{name}"
    if name in ("K", "B", "K_scale", "B_scale", "T", "sigma"):
        return name, None
    head, _, tail = name.partition(".")
    if head in ("K", "B") and tail:
        if tail not in model.spring_names:
            raise InputError(field_, name, f"unknown spring {tail!r}; {model.name} has "
                             f"{list(model.spring_names)}")
        return head, model.spring_names.index(tail)
    if head == "ep" and tail:
        if tail not in model.body_names:
            raise InputError(field_, name, f"unknown joint {tail!r}; {model.name} has "
                             f"{list(model.body_names)}")
        return "ep", model.body_names.index(tail)
    if head == "target" and tail:
        axes = [0, 1, 2] if model.planar_axes is None else list(model.planar_axes)
        if tail not in "xyz" or len(tail) != 1 or "xyz".index(tail) not in axes:
            raise InputError(field_, name, f"target axes of {model.name} are "
                             f"{['xyz'[a] for a in axes]}")
        return "target", "xyz".index(tail)
    raise InputError(field_, name, "unknown parameter; use K, B, K_scale, B_scale, K.<spring>, "
                     "B.<spring>, T, ep.<joint>, target.<axis> or sigma")


def _param(name, kind, index, entry) -> Param:
    f = f"params.{name}"
    if not isinstance(entry, dict):
        raise InputError(f, entry, "must be a table with prior, low, high, ...")
    _known(f, entry, PRIOR_KEYS)
    pk = entry.get("prior")
    if pk not in PRIOR_KINDS:
        raise InputError(f"{f}.prior", pk, f"unknown prior kind; use one of {list(PRIOR_KINDS)}")
    for b in ("low", "high"):
        if b not in entry:
            raise InputError(f"{f}.{b}", None, "every prior needs both bounds, low and high")
    low, high = _finite(entry["low"], f"{f}.low"), _finite(entry["high"], f"{f}.high")
    if not low < high:
        raise InputError(f"{f}.high", high, f"must be greater than low={low} (bounds reversed "
                         "or equal)")
    positive = kind in ("K", "B", "K_scale", "B_scale", "T", "sigma")
    if (pk.startswith("log") or positive) and low <= 0:
        raise InputError(f"{f}.low", low, "must be > 0 (a log prior, or a quantity that must be "
                         "positive)")
    need = {"normal": ("mean", "sd"), "log-normal": ("median", "sd_log")}.get(pk, ())
    extra = {}
    for k in ("mean", "sd", "median", "sd_log"):
        if k in entry and k not in need:
            raise InputError(f"{f}.{k}", entry[k], f"is not a parameter of a {pk} prior")
    for k in need:
        if k not in entry:
            raise InputError(f"{f}.{k}", None, f"a {pk} prior needs {' and '.join(need)}")
        extra[k] = _finite(entry[k], f"{f}.{k}")
    for k in ("sd", "sd_log", "median"):
        if k in extra and extra[k] <= 0:
            raise InputError(f"{f}.{k}", extra[k], "must be > 0")
    prior = Prior(pk, low, high, **extra)
    if prior.mass_inside() < 1e-3:
        key = "mean" if pk == "normal" else "median"
        raise InputError(f"{f}.{key}", extra[key], f"the {pk} prior has almost no mass "
                         f"({prior.mass_inside():.1e}) inside [low, high] = [{low}, {high}]")
    init = entry.get("init")
    if init is not None:
        init = _vector(init, f"{f}.init", (2,))
        if not init[0] < init[1]:
            raise InputError(f"{f}.init", init.tolist(), "must be [lo, hi] with lo < hi")
        if init[0] < low or init[1] > high:
            raise InputError(f"{f}.init", init.tolist(), f"initial walkers would lie outside "
                             f"the prior support [{low}, {high}]")
        init = (float(init[0]), float(init[1]))
    unit = UNITS.get(kind, "")
    return Param(name, kind, index, prior, init, unit)


def _sampler(s: dict, ndim: int) -> SamplerOptions:
    d = SamplerOptions()
    walkers = _int(s.get("walkers", max(d.walkers, 4 * ndim)), "sampler.walkers", 1)
    if walkers < 2 * ndim:
        raise InputError("sampler.walkers", walkers, f"needs at least 2 x {ndim} parameters = "
                         f"{2 * ndim} walkers")
    tau_rtol = s.get("tau_rtol", d.tau_rtol)
    if tau_rtol is False:
        tau_rtol = None
    elif tau_rtol is not None:
        tau_rtol = _positive(tau_rtol, "sampler.tau_rtol")
    opts = SamplerOptions(
        walkers=walkers, max_steps=_int(s.get("max_steps", d.max_steps), "sampler.max_steps", 1),
        check_every=_int(s.get("check_every", d.check_every), "sampler.check_every", 1),
        tau_factor=_positive(s.get("tau_factor", d.tau_factor), "sampler.tau_factor"),
        tau_rtol=tau_rtol, seed=_int(s.get("seed", d.seed), "sampler.seed", 0),
        moves=_choice(s.get("moves", d.moves), "sampler.moves", MOVES),
        init=_choice(s.get("init", d.init), "sampler.init", INITS),
        init_draws=_int(s.get("init_draws", d.init_draws), "sampler.init_draws", 1),
        init_spread=_positive(s.get("init_spread", d.init_spread), "sampler.init_spread"),
        predictive_draws=_int(s.get("predictive_draws", d.predictive_draws),
                              "sampler.predictive_draws", 0))
    if opts.init == "ball" and opts.init_draws < walkers:
        raise InputError("sampler.init_draws", opts.init_draws, f"must be >= walkers ({walkers})")
    return opts
