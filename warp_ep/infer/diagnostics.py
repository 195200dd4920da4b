"""Convergence diagnostics and posterior summaries of an ensemble chain.

* ``tau``: emcee's integrated autocorrelation time per parameter, in steps, estimated on the
  whole chain with ``get_autocorr_time(tol=0)`` (no error for short chains; the estimate is
  then too small, which is what the stability check below guards against).
* Converged when the chain is longer than ``tau_factor`` (50) x the largest tau AND, if
  ``tau_rtol`` is set, every tau changed by less than ``tau_rtol`` (relative) since the previous
  check (emcee's recommended rule; the chain length counts every step in the backend).
* ``ess``: effective sample size, ``walkers x (steps - discard) / tau`` per parameter.
* Summaries drop a burn-in of ``discard = ceil(5 max tau)`` steps (the walkers start in a small
  ball that need not lie on the posterior: the traces show ~3 tau of travel) and thin by
  ``max(1, floor(min tau / 2))``; quantiles are of the natural values (K in N/m, ...).
"""

from __future__ import annotations

import math

import numpy as np

BURN_IN_TAUS = 5.0  # burn-in dropped from summaries, in units of the largest tau


def autocorr_time(sampler_or_backend) -> np.ndarray:
    """tau per parameter (steps); NaN-free (a degenerate chain gives tau = chain length)."""
    tau = np.asarray(sampler_or_backend.get_autocorr_time(tol=0), dtype=float)
    n = max(1, int(sampler_or_backend.iteration))
    return np.where(np.isfinite(tau) & (tau > 0), tau, float(n))


def is_converged(tau: np.ndarray, iteration: int, tau_factor: float, previous=None,
                 tau_rtol: float | None = None) -> bool:
    ok = bool(np.all(tau_factor * tau < iteration))
    if tau_rtol is not None:
        if previous is None:
            return False
        ok &= bool(np.all(np.abs(previous - tau) / tau < tau_rtol))
    return ok


def burn_thin(tau: np.ndarray, iteration: int) -> tuple[int, int]:
    discard = min(int(math.ceil(BURN_IN_TAUS * float(np.max(tau)))), max(0, iteration - 1))
    thin = max(1, int(float(np.min(tau)) // 2))
    return discard, thin


def effective_sample_size(tau: np.ndarray, walkers: int, iteration: int, discard: int):
    return walkers * max(0, iteration - discard) / tau


def summarize(backend, names, to_values, *, walkers: int, tau_factor: float,
              converged: bool, truth: dict | None = None, units=None) -> dict:
    """The summary dict of ``summary.json``: per-parameter quantiles, tau and ESS, acceptance."""
    iteration = int(backend.iteration)
    tau = autocorr_time(backend)
    discard, thin = burn_thin(tau, iteration)
    flat = backend.get_chain(discard=discard, thin=thin, flat=True)
    values = to_values(flat)
    ess = effective_sample_size(tau, walkers, iteration, discard)
    acc = np.asarray(backend.accepted, dtype=float) / max(1, iteration)
    truth = truth or {}
    params = {}
    for k, name in enumerate(names):
        v = values[:, k]
        q05, q50, q95 = np.percentile(v, [5, 50, 95])
        entry = {"unit": (units or {}).get(name, ""), "median": float(q50), "q05": float(q05),
                 "q95": float(q95), "mean": float(v.mean()), "sd": float(v.std(ddof=1))
                 if v.size > 1 else 0.0, "tau": float(tau[k]), "ess": float(ess[k])}
        if name in truth:
            entry["truth"] = float(truth[name])
            entry["truth_in_90"] = bool(q05 <= truth[name] <= q95)
        params[name] = entry
    return {
        "params": params,
        "iterations": iteration, "walkers": int(walkers), "discard": discard, "thin": thin,
        "samples": int(values.shape[0]),
        "acceptance": {"mean": float(acc.mean()), "min": float(acc.min()),
                       "max": float(acc.max())},
        "tau_max": float(tau.max()), "tau_factor": float(tau_factor),
        "steps_over_tau": float(iteration / tau.max()),
        "converged": bool(converged),
    }


def summary_markdown(summary: dict) -> str:
    """summary.md: the same numbers as summary.json, as tables."""
    lines = [f"# Inference summary: {summary.get('name', '')}", ""]
    lines += [f"- data: `{summary.get('data', '')}`",
              f"- chain: `{summary.get('chain', '')}` ({summary['iterations']} steps x "
              f"{summary['walkers']} walkers; burn-in {summary['discard']}, thin "
              f"{summary['thin']}, {summary['samples']} samples kept)",
              f"- converged (steps > {summary['tau_factor']:g} tau, tau stable): "
              f"**{summary['converged']}** (steps / max tau = {summary['steps_over_tau']:.1f})",
              f"- acceptance fraction: mean {summary['acceptance']['mean']:.3f} (min "
              f"{summary['acceptance']['min']:.3f}, max {summary['acceptance']['max']:.3f})",
              f"- wall time: {summary.get('wall_time_s', float('nan')):.1f} s this run, "
              f"{summary.get('total_wall_time_s', float('nan')):.1f} s in all runs of this chain",
              ""]
    has_truth = any("truth" in p for p in summary["params"].values())
    head = "| parameter | unit | median | 5 % | 95 % | tau | ESS |" + \
        (" truth | in 90 % |" if has_truth else "")
    lines += [head, "|" + "---|" * (head.count("|") - 1)]
    for name, p in summary["params"].items():
        row = (f"| {name} | {p['unit']} | {p['median']:.6g} | {p['q05']:.6g} | {p['q95']:.6g} "
               f"| {p['tau']:.1f} | {p['ess']:.0f} |")
        if has_truth:
            row += (f" {p['truth']:.6g} | {p['truth_in_90']} |" if "truth" in p else " | |")
        lines.append(row)
    lines.append("")
    return "\n".join(lines)
