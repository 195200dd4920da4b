"""Run an inference: validate, initialise walkers, sample into an HDF5 chain, summarise, plot.

:func:`run_inference` is the API behind ``warp-ep infer``. Output folder ``OUT``:

``chain.h5``       emcee's :class:`~emcee.backends.HDFBackend` (group ``mcmc``; attributes
                   ``warp_ep_spec`` = what the chain depends on, ``param_names``, ``last_tau``,
                   ``total_wall_time_s``). Every step is written as it is made, so a killed run
                   loses at most the step in flight; ``resume=True`` continues from its last
                   state and random state (the iteration count grows, nothing restarts). An
                   existing chain is never overwritten without ``resume``, and a chain made from
                   another spec (data, model, priors) is refused.
``summary.json``   posterior medians and 5/95 % quantiles (natural units), tau, ESS, acceptance,
                   converged flag, timings; ``summary.md`` the same as tables.
``corner.png``, ``trace.png``, ``predictive.png``  see :mod:`warp_ep.infer.plots`.

Sampling stops when the chain is converged (see :mod:`warp_ep.infer.diagnostics`; checked
every ``check_every`` steps) or has ``max_steps`` steps in all.
"""

from __future__ import annotations

import hashlib
import json
import os
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import InputError
from . import diagnostics as diag
from .likelihood import ReachLikelihood
from .spec import InferSpec, load_spec, parse_spec

CHAIN = "chain.h5"


@dataclass
class InferenceResult:
    spec: InferSpec
    likelihood: ReachLikelihood
    backend: object  # emcee.backends.HDFBackend
    summary: dict
    out: Path

    @property
    def converged(self) -> bool:
        return bool(self.summary["converged"])

    def samples(self) -> np.ndarray:
        """Posterior samples (natural units), burn-in dropped and thinned: (n, ndim)."""
        flat = self.backend.get_chain(discard=self.summary["discard"],
                                      thin=self.summary["thin"], flat=True)
        return self.likelihood.values(flat)


def as_spec(spec) -> InferSpec:
    if isinstance(spec, InferSpec):
        return spec
    if isinstance(spec, dict):
        return parse_spec(spec)
    return load_spec(spec)


def make_moves(kind: str):
    import emcee

    if kind == "stretch":
        return [(emcee.moves.StretchMove(), 1.0)]
    if kind == "de":
        return [(emcee.moves.DEMove(), 1.0)]
    return [(emcee.moves.DEMove(), 0.8), (emcee.moves.DESnookerMove(), 0.2)]


def initial_positions(spec: InferSpec, lik: ReachLikelihood, initial=None) -> np.ndarray:
    """Walkers' start (W, ndim) in sampled coordinates; raises InputError if any is outside
    the prior support. ``initial`` (natural units) overrides the spec's ``sampler.init``."""
    W, ndim = spec.sampler.walkers, spec.ndim
    if initial is not None:
        vals = np.asarray(initial, dtype=float)
        if vals.shape != (W, ndim):
            raise InputError("initial", vals.shape, f"must be (walkers, params) = ({W}, {ndim})")
        _check_support(spec, vals)
        return lik.to_theta(vals)
    rng = np.random.default_rng(spec.sampler.seed)
    n = W if spec.sampler.init == "prior" else spec.sampler.init_draws
    cols = []
    for p in spec.params:
        if p.init is not None:  # an explicit start box, uniform in the sampled coordinate
            lo, hi = p.prior.to_u(p.init[0]), p.prior.to_u(p.init[1])
            cols.append(rng.uniform(lo, hi, n))
        else:
            cols.append(p.prior.sample_u(rng, n))
    draws = np.stack(cols, axis=1)
    if spec.sampler.init == "prior":
        theta = draws
    else:  # a small ball around the best of init_draws draws (one batched evaluation)
        lp = lik(draws)
        if not np.isfinite(lp).any():
            raise InputError("sampler.init", "ball", f"all {n} prior draws have zero "
                             "likelihood (diverged or unreachable); narrow the priors or init")
        best = draws[int(np.argmax(lp))]
        lo = np.array([p.prior.u_bounds[0] for p in spec.params])
        hi = np.array([p.prior.u_bounds[1] for p in spec.params])
        theta = best + spec.sampler.init_spread * (hi - lo) * rng.normal(size=(W, ndim))
        theta = np.clip(theta, lo, hi)
    _check_support(spec, lik.values(theta))
    return theta


def _check_support(spec: InferSpec, values: np.ndarray) -> None:
    for k, p in enumerate(spec.params):
        v = values[:, k]
        bad = ~(np.isfinite(v) & (v >= p.prior.low) & (v <= p.prior.high))
        if bad.any():
            i = int(np.flatnonzero(bad)[0])
            raise InputError(f"initial[{i}].{p.name}", float(v[i]), "initial walker outside the "
                             f"prior support [{p.prior.low:g}, {p.prior.high:g}]")


def run_inference(spec, out, *, resume: bool = False, progress: bool = True,
                  max_steps: int | None = None, initial=None, observed=None,
                  plots: bool = True, echo=None) -> InferenceResult:
    """Sample the posterior of ``spec`` (a path, dict or :class:`InferSpec`) into ``out``.

    Everything is validated before the first step; ``observed`` (an
    :class:`~warp_ep.infer.data.Observed`) replaces the spec's data file.
    """
    import emcee

    t_start = time.perf_counter()
    spec = as_spec(spec)
    opts = spec.sampler
    if max_steps is not None:
        if not (isinstance(max_steps, int) and max_steps >= 1):
            raise InputError("max_steps", max_steps, "must be an integer >= 1")
    max_steps = opts.max_steps if max_steps is None else max_steps
    out = Path(out)
    chain = out / CHAIN
    if chain.exists() and not resume:
        raise InputError("out", str(out), f"already holds a chain ({chain}); pass --resume "
                         "(resume=True) to continue it, or choose another folder")
    if out.exists() and not out.is_dir():
        raise InputError("out", str(out), "exists and is not a folder")
    lik = ReachLikelihood(spec, observed)
    fingerprint = chain_fingerprint(spec, lik)
    fresh = not chain.exists() or _steps_in(chain) == 0  # (a chain killed before step 1)
    if not fresh:
        _check_chain(chain, spec, fingerprint)
    theta0 = initial_positions(spec, lik, initial) if fresh else None
    out.mkdir(parents=True, exist_ok=True)
    backend = emcee.backends.HDFBackend(str(chain))
    if fresh:
        backend.reset(opts.walkers, spec.ndim)
        with backend.open("a") as f:
            g = f[backend.name]
            g.attrs["warp_ep_spec"] = fingerprint
            g.attrs["param_names"] = json.dumps(spec.names)
            g.attrs["total_wall_time_s"] = 0.0
    sampler = emcee.EnsembleSampler(opts.walkers, spec.ndim, lik, vectorize=True,
                                    backend=backend, moves=make_moves(opts.moves))
    if fresh:
        sampler.random_state = np.random.RandomState(opts.seed).get_state()
    previous = _attr(backend, "last_tau")
    t_setup = time.perf_counter()
    converged, t_conv = False, None
    if not fresh and backend.iteration > 0 and previous is not None:
        converged = diag.is_converged(diag.autocorr_time(backend), backend.iteration,
                                      opts.tau_factor, np.asarray(previous), opts.tau_rtol)
    bar = _bar(progress, max_steps, backend.iteration, spec.name)
    state = theta0
    try:
        while not converged and backend.iteration < max_steps:
            k = min(opts.check_every - backend.iteration % opts.check_every,
                    max_steps - backend.iteration)
            start = state if state is not None else sampler.get_last_sample()
            for state in sampler.sample(start, iterations=k):
                if bar is not None:
                    bar.update(1)
            tau = diag.autocorr_time(backend)
            converged = diag.is_converged(tau, backend.iteration, opts.tau_factor,
                                          None if previous is None else np.asarray(previous),
                                          opts.tau_rtol)
            previous = tau
            _set_attr(backend, "last_tau", tau.tolist())
            if converged:
                t_conv = time.perf_counter() - t_start
            if bar is not None:
                acc = np.mean(backend.accepted) / max(1, backend.iteration)
                bar.set_postfix_str(f"tau max {tau.max():.1f}, steps/tau "
                                    f"{backend.iteration / tau.max():.0f}, accept {acc:.2f}")
    finally:
        if bar is not None:
            bar.close()
        wall = time.perf_counter() - t_start
        total = float(_attr(backend, "total_wall_time_s") or 0.0) + wall
        _set_attr(backend, "total_wall_time_s", total)
    t_sampled = time.perf_counter()
    if backend.iteration == 0:
        raise InputError("max_steps", max_steps, "no step was taken")
    summary = diag.summarize(backend, spec.names, lik.values, walkers=opts.walkers,
                             tau_factor=opts.tau_factor, converged=converged, truth=spec.truth,
                             units={p.name: p.unit for p in spec.params})
    summary.update(
        name=spec.name, spec=spec.source, data=str(lik.observed.path), chain=str(chain),
        resumed=not fresh, max_steps=max_steps, moves=opts.moves, ramp=spec.ramp,
        precision=spec.precision, integrator=spec.integrator, sigma=spec.sigma,
        observations=lik.n_obs, likelihood_calls=lik.calls, simulated_instances=lik.instances,
        simulation_s=round(lik.sim_seconds, 3), setup_s=round(t_setup - t_start, 3),
        sampling_s=round(t_sampled - t_setup, 3),
        time_to_converged_s=None if t_conv is None else round(t_conv, 3),
        wall_time_s=round(wall, 3), total_wall_time_s=round(total, 3), cpu_count=os.cpu_count())
    result = InferenceResult(spec, lik, backend, summary, out)
    _write_summary(out, summary)
    if plots:
        from . import plots as plotting

        summary["plots"] = plotting.make_plots(result)
        _write_summary(out, summary)
    if echo is not None:
        echo(diag.summary_markdown(summary))
    return result


def chain_fingerprint(spec: InferSpec, lik: ReachLikelihood) -> str:
    """What a chain depends on: the spec less sampler and output options, and the data's
    content (not its path, so a moved folder still resumes)."""
    digest = hashlib.sha256(np.ascontiguousarray(lik.observed.t).tobytes()
                            + np.ascontiguousarray(lik.observed.values).tobytes()).hexdigest()
    keep = json.loads(spec.fingerprint())
    keep.pop("data_file")
    return json.dumps({"spec": keep, "data_sha256": digest}, sort_keys=True)


def _steps_in(chain: Path) -> int:
    import h5py

    try:
        with h5py.File(chain, "r") as f:
            return int(f["mcmc"].attrs["iteration"])
    except (OSError, KeyError):
        return -1  # unreadable: _check_chain says so


def _check_chain(chain: Path, spec: InferSpec, fingerprint: str) -> None:
    import h5py

    try:
        with h5py.File(chain, "r") as f:
            g = f["mcmc"]
            stored = g.attrs.get("warp_ep_spec")
            shape = (int(g.attrs["nwalkers"]), int(g.attrs["ndim"]))
    except (OSError, KeyError) as err:
        raise InputError("out", str(chain), f"is not a readable warp_ep chain ({err})") from None
    if stored is not None and stored != fingerprint:
        raise InputError("resume", str(chain), "the chain was made from another spec (data, "
                         "model, fixed values or priors differ); use another --out")
    if shape != (spec.sampler.walkers, spec.ndim):
        raise InputError("sampler.walkers", spec.sampler.walkers, f"the chain has "
                         f"{shape[0]} walkers x {shape[1]} params; resume with the same")


def _attr(backend, key):
    with backend.open("r") as f:
        value = f[backend.name].attrs.get(key)
    if isinstance(value, (str, bytes)):
        try:
            return json.loads(value)
        except ValueError:
            return value
    return value


def _set_attr(backend, key, value) -> None:
    with backend.open("a") as f:
        f[backend.name].attrs[key] = json.dumps(value) if isinstance(value, list) else value


def _bar(enabled: bool, total: int, done: int, name: str):
    if not enabled:
        return None
    from tqdm.auto import tqdm

    return tqdm(total=total, initial=min(done, total), desc=f"infer {name}", unit="step")


def _json_default(value):
    if isinstance(value, (np.floating, np.integer)):
        return value.item()
    if isinstance(value, np.ndarray):
        return value.tolist()
    return str(value)


def _write_summary(out: Path, summary: dict) -> None:
    _write_text(out / "summary.json", json.dumps(summary, indent=2, default=_json_default))
    _write_text(out / "summary.md", diag.summary_markdown(summary))


def _write_text(path: Path, text: str) -> None:
    fd, tmp = tempfile.mkstemp(dir=path.parent, suffix=".tmp")
    with os.fdopen(fd, "w") as fh:
        fh.write(text)
    os.chmod(tmp, 0o644)
    os.replace(tmp, path)
