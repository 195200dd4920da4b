"""Bayesian inference of EP-model parameters from an observed reach (emcee, one batched
simulation of the whole ensemble per step). Guide: ``docs/inference.md``.

API::

    from warp_ep.infer import load_spec, run_inference
    result = run_inference("sweeps/infer_arm3.toml", "outputs/infer/arm3")
    result.summary["params"]["K"]["median"], result.converged, result.samples()

* :func:`load_spec` / :func:`parse_spec` -- TOML file / dict -> validated :class:`InferSpec`
* :func:`load_observed` -- CSV (``t,x,z`` or ``t,x,y,z``) or NPZ (``t`` + ``hand`` or ``q``)
* :class:`ReachLikelihood` -- ``theta (M, ndim) -> log posterior (M,)``, one simulation per call
* :func:`run_inference` -- sample into ``OUT/chain.h5`` (resumable), summarise, plot
* ``infer`` -- the click command (``warp-ep infer``, ``python -m warp_ep.infer``)
"""

from .data import Observed, load_observed
from .likelihood import ReachLikelihood
from .sampler import InferenceResult, initial_positions, run_inference
from .spec import InferSpec, Param, Prior, load_spec, parse_spec

__all__ = ["InferSpec", "Param", "Prior", "load_spec", "parse_spec", "Observed",
           "load_observed", "ReachLikelihood", "InferenceResult", "initial_positions",
           "run_inference"]
