"""Pictures of an inference, written into its output folder (PNG, matplotlib Agg).

* ``corner.png``: the posterior (corner package), natural units, 5/50/95 % quantiles marked,
  the truth (spec ``[truth]``) as lines.
* ``trace.png``: every walker's value against the step, burn-in shaded, truth dashed.
* ``predictive.png``: the posterior predictive. ``predictive_draws`` posterior samples are
  simulated in one batch (exactly as the likelihood does, on the compared frames): the observed
  hand path against the simulated paths; each observed coordinate against time with the 90 %
  credible band of the simulated trajectory (dark) and the 90 % predictive band with the
  Gaussian noise added (light); the speed profile (central differences) of the observations
  against the 90 % band of the simulated speed.
"""

from __future__ import annotations

import numpy as np


def _pyplot():
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    return plt


def make_plots(result) -> list[str]:
    """All three PNGs of a finished :class:`~warp_ep.infer.sampler.InferenceResult`."""
    out, summary = result.out, result.summary
    lik, spec = result.likelihood, result.spec
    labels = [p.label for p in spec.params]
    truths = [spec.truth.get(n) for n in spec.names]
    samples = result.samples()
    chain = result.backend.get_chain()  # (steps, walkers, ndim), sampled coordinates
    chain = lik.values(chain.reshape(-1, chain.shape[-1])).reshape(chain.shape)
    written = [corner_plot(samples, labels, truths, out / "corner.png"),
               trace_plot(chain, labels, truths, summary["discard"], out / "trace.png")]
    if spec.sampler.predictive_draws > 0:
        rng = np.random.default_rng(spec.sampler.seed + 1)
        pick = rng.choice(samples.shape[0], min(spec.sampler.predictive_draws,
                                                samples.shape[0]), replace=False)
        written.append(predictive_plot(lik, samples[pick], out / "predictive.png", rng))
    return [str(w) for w in written]


def corner_plot(samples: np.ndarray, labels, truths, path) -> str:
    import corner

    plt = _pyplot()
    t = truths if any(v is not None for v in truths) else None
    fig = corner.corner(samples, labels=labels, truths=t, quantiles=[0.05, 0.5, 0.95],
                        show_titles=True, title_fmt=".4g", title_kwargs={"fontsize": 9})
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return str(path)


def trace_plot(chain: np.ndarray, labels, truths, discard: int, path) -> str:
    """``chain`` (steps, walkers, ndim) in natural units."""
    plt = _pyplot()
    steps, _, ndim = chain.shape
    fig, axes = plt.subplots(ndim, 1, figsize=(8, 1.8 * ndim + 0.6), sharex=True, squeeze=False)
    x = np.arange(steps)
    for k in range(ndim):
        ax = axes[k, 0]
        ax.plot(x, chain[:, :, k], color="k", alpha=0.15, lw=0.6)
        ax.axvspan(0, discard, color="tab:orange", alpha=0.12, lw=0)
        if truths[k] is not None:
            ax.axhline(truths[k], color="tab:blue", ls="--", lw=1)
        ax.set_ylabel(labels[k], fontsize=9)
    axes[-1, 0].set_xlabel(f"step (burn-in of {discard} shaded)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return str(path)


def predictive_plot(lik, values: np.ndarray, path, rng=None) -> str:
    """Observed vs simulated for posterior draws ``values`` (M, ndim) in natural units."""
    from ..scores import speed

    plt = _pyplot()
    rng = rng or np.random.default_rng(0)
    inp = lik.instance_inputs(values)
    pred, ok = lik.simulate_inputs(inp)
    pred, sigma = pred[ok], inp["sigma"][ok]
    t = lik.t_frames[lik.mask]
    y = lik.y
    obs = lik.observed
    names = [f"{c} (m)" for c in obs.columns] if obs.kind == "hand" else \
        [f"{lik.model.body_names[j]} (rad)" for j in range(y.shape[1])]
    D = y.shape[1]
    planar = obs.kind == "hand" and D == 2
    ncols = D + 1 + int(planar)
    fig, axes = plt.subplots(1, ncols, figsize=(4 * ncols, 3.6))
    col = 0
    if planar and pred.shape[0]:
        ax = axes[0]
        for p in pred[: min(30, len(pred))]:
            ax.plot(p[:, 0], p[:, 1], color="tab:blue", alpha=0.2, lw=0.8)
        ax.plot(y[:, 0], y[:, 1], ".", color="k", ms=2.5, label="observed")
        ax.plot(np.median(pred[:, :, 0], 0), np.median(pred[:, :, 1], 0), color="tab:red",
                lw=1.2, label="posterior median")
        ax.set_xlabel(names[0])
        ax.set_ylabel(names[1])
        ax.set_aspect("equal", adjustable="datalim")
        ax.set_title("hand path")
        ax.legend(fontsize=7)
        col = 1
    noisy = pred + rng.normal(size=pred.shape) * sigma[:, None, None] if pred.size else pred
    for d in range(D):
        ax = axes[col + d]
        if pred.shape[0]:
            lo, hi = np.percentile(noisy[:, :, d], [5, 95], axis=0)
            ax.fill_between(t, lo, hi, color="tab:blue", alpha=0.15, lw=0,
                            label="90 % predictive (with noise)")
            lo, hi = np.percentile(pred[:, :, d], [5, 95], axis=0)
            ax.fill_between(t, lo, hi, color="tab:blue", alpha=0.5, lw=0,
                            label="90 % credible (model)")
            ax.plot(t, np.median(pred[:, :, d], 0), color="tab:red", lw=1)
        ax.plot(t, y[:, d], ".", color="k", ms=2.5, label="observed")
        ax.set_xlabel("t (s)")
        ax.set_ylabel(names[d])
        if d == 0:
            ax.legend(fontsize=7)
    ax = axes[-1]
    if pred.shape[0]:
        v = speed(t, pred)
        lo, hi = np.percentile(v, [5, 95], axis=0)
        ax.fill_between(t, lo, hi, color="tab:blue", alpha=0.5, lw=0, label="90 % credible")
        ax.plot(t, np.median(v, 0), color="tab:red", lw=1, label="posterior median")
    ax.plot(t, speed(t, y), ".-", color="k", ms=2.5, lw=0.4, alpha=0.7, label="observed")
    ax.set_xlabel("t (s)")
    ax.set_ylabel("speed (m/s)" if obs.kind == "hand" else "joint speed (rad/s)")
    ax.set_title("speed profile")
    ax.legend(fontsize=7)
    fig.suptitle(f"posterior predictive: {len(pred)} draws ({int((~ok).sum())} diverged)",
                 fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return str(path)
