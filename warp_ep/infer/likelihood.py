"""The log posterior of a reach: all walkers of the ensemble in one batched simulation.

:class:`ReachLikelihood` plans the reach ONCE (the minimum-energy EP of the target; Eq. 3), and
each call builds one :class:`~warp_ep.batch.Batch` of the walkers inside the prior support with
their K, B, T and EP offsets, simulates it, and compares the recorded hand (or joint angles)
with the observations on the model frames::

    log L = -1/2 sum_{f,d} (y_fd - m_fd)^2 / sigma^2 - n ln sigma - n/2 ln(2 pi),   n = F D

Walkers outside the prior support are not simulated and get -inf; walkers whose simulation
diverged (status 2) or produced non-finite values get -inf too, so the result is never NaN and
one walker never changes another's value (instances do not interact). Only ``target.*``
parameters re-plan, once per call for the whole batch.

Ramp duration. The kernel's ramp is an integer number of steps. ``ramp = "round"`` uses
``max(1, round(T / dt))``: the likelihood is then piecewise constant in T with 1-step (1 ms)
plateaus and jumps between them -- as wide as the posterior sd of T itself at 2 mm noise (about
1.3 ms). ``ramp = "interpolate"`` (the default) simulates floor and ceil of ``T / dt`` and
blends the two trajectories linearly by the fraction: continuous in T, exact at whole steps, at
twice the simulated instances per call (and it mixes better, so it costs about the same time).
"""

from __future__ import annotations

import math
import time

import numpy as np

from .. import plan as planning
from ..batch import DIVERGED, Batch, simulate
from ..errors import InputError
from ..models import get_model
from .data import Observed, load_observed
from .spec import InferSpec


class ReachLikelihood:
    """Callable ``theta (M, ndim) -> log posterior (M,)`` for ``emcee`` with ``vectorize=True``.

    ``theta`` holds the sampled coordinates: ln(value) for log-uniform and log-normal priors,
    the value itself for uniform and normal ones (see :class:`~warp_ep.infer.spec.Prior`).
    """

    def __init__(self, spec: InferSpec, observed: Observed | None = None, model=None):
        self.spec = spec
        self.model = model or get_model(spec.model)
        self.observed = observed if observed is not None else load_observed(spec.data_file)
        m, obs = self.model, self.observed
        self.axes = obs.axes(m)
        self.q_start = None if spec.q_start is None else np.asarray(spec.q_start, dtype=float)
        if spec.target == "observed":
            if obs.kind == "q":
                from ..models import kinematics

                point = kinematics.end_effector(m, obs.final_point(spec.target_window))
            else:
                point = np.zeros(3)
                point[self.axes] = obs.final_point(spec.target_window)
        else:
            point = planning.targets_to_world(m, np.asarray(spec.target)[None], "model.target")[0]
        self.target = point
        duration = spec.duration if spec.duration is not None else float(obs.t[-1])
        if duration < 2 * spec.dt:
            raise InputError("model.duration", duration, "the observed trajectory is shorter "
                             f"than two steps of {spec.dt} s")
        self.duration = duration
        steps = int(round(duration / spec.dt))
        self.t_frames = np.arange(steps // spec.record_every + 1) * spec.dt * spec.record_every
        self.mask, self.y = obs.on_frames(self.t_frames)
        self.n_obs = int(self.y.size)
        self.kinds = [p.kind for p in spec.params]
        self.replans = any(k == "target" for k in self.kinds)
        self.ep_q = self._plan(point[None])[0] if not self.replans else None
        self.calls = self.instances = 0
        self.sim_seconds = 0.0

    # ---- parameters --------------------------------------------------------------------------
    def values(self, theta) -> np.ndarray:
        """Natural values (M, ndim) of sampled coordinates ``theta``."""
        theta = np.atleast_2d(np.asarray(theta, dtype=float))
        return np.stack([p.prior.from_u(theta[:, k]) for k, p in enumerate(self.spec.params)],
                        axis=1)

    def to_theta(self, values) -> np.ndarray:
        values = np.atleast_2d(np.asarray(values, dtype=float))
        return np.stack([p.prior.to_u(values[:, k]) for k, p in enumerate(self.spec.params)],
                        axis=1)

    def log_prior(self, theta) -> np.ndarray:
        theta = np.atleast_2d(np.asarray(theta, dtype=float))
        out = np.zeros(theta.shape[0])
        for k, p in enumerate(self.spec.params):
            out += p.prior.log_prob(theta[:, k])
        return np.where(np.isnan(out), -np.inf, out)

    # ---- simulation --------------------------------------------------------------------------
    def _plan(self, world: np.ndarray) -> np.ndarray:
        sched = planning.plan_reach(self.model, world, self.q_start, device=self.spec.device)
        if not self.replans and not sched.reachable.all():
            raise InputError("model.target", np.round(world[0], 4).tolist(),
                             f"unreachable for {self.model.name!r} (misses by "
                             f"{sched.residual[0] * 100:.1f} cm)")
        self._reachable = sched.reachable
        return sched.ep_q

    def instance_inputs(self, values: np.ndarray) -> dict:
        """K, B (M, S), ramp steps (float, M), EP postures (M, E, n), sigma (M,) and the
        reachable mask of M walkers' natural parameter values."""
        spec = self.spec
        M = values.shape[0]
        K = np.tile(np.asarray(spec.fixed["K"]), (M, 1))
        B = np.tile(np.asarray(spec.fixed["B"]), (M, 1))
        T = np.full(M, spec.fixed["T"])
        ep_off = np.tile(np.asarray(spec.fixed["ep"]), (M, 1))
        sigma = np.full(M, spec.sigma if spec.sigma is not None else np.nan)
        target = np.tile(self.target, (M, 1))
        for k, p in enumerate(spec.params):
            v = values[:, k]
            if p.kind in ("K", "B"):
                arr = K if p.kind == "K" else B
                if p.index is None:
                    arr[:] = v[:, None]
                else:
                    arr[:, p.index] = v
            elif p.kind in ("K_scale", "B_scale"):
                (K if p.kind == "K_scale" else B)[:] *= v[:, None]
            elif p.kind == "T":
                T = v
            elif p.kind == "ep":
                ep_off[:, p.index] = v
            elif p.kind == "target":
                target[:, p.index] = v
            elif p.kind == "sigma":
                sigma = v
        reachable = np.ones(M, dtype=bool)
        if self.replans:
            ep_q = self._plan(target)
            reachable = self._reachable.copy()
        else:
            ep_q = np.repeat(self.ep_q[None], M, axis=0)
        ep_q = ep_q.copy()
        ep_q[:, -1, :] += ep_off
        return dict(K=K, B=B, ramp=T / spec.dt, ep_q=ep_q, sigma=sigma, reachable=reachable)

    def simulate_inputs(self, inp: dict) -> tuple[np.ndarray, np.ndarray]:
        """Predictions (M, F_used, D) (float64) on the observed frames and an ok mask (M,)."""
        spec = self.spec
        M = inp["K"].shape[0]
        ramp = np.maximum(inp["ramp"], 1.0)
        if spec.ramp == "round":
            steps, weight = [np.rint(ramp)], None
        else:
            lo = np.floor(ramp)
            steps, weight = [lo, lo + 1], ramp - lo
        reps = len(steps)
        batch = Batch.build(self.model, np.tile(inp["ep_q"], (reps, 1, 1)),
                            stiffness=np.tile(inp["K"], (reps, 1)),
                            damping=np.tile(inp["B"], (reps, 1)),
                            ramp_steps=np.concatenate(steps).astype(np.int64),
                            q_initial=self.q_start, rest_mode=spec.rest_mode,
                            spring_mode=spec.spring_mode)
        t0 = time.perf_counter()
        traj = simulate(batch, duration=self.duration, dt=spec.dt, integrator=spec.integrator,
                        record_every=spec.record_every, device=spec.device,
                        precision=spec.precision)
        self.sim_seconds += time.perf_counter() - t0
        self.instances += len(batch)
        source = traj.q if self.observed.kind == "q" else traj.hand
        pred = source[:, self.mask][:, :, self.axes].astype(np.float64)
        ok = traj.status != DIVERGED
        pred, ok = pred.reshape(reps, M, *pred.shape[1:]), ok.reshape(reps, M).all(axis=0)
        if weight is None:
            pred = pred[0]
        else:
            w = weight[:, None, None]
            pred = (1.0 - w) * pred[0] + w * pred[1]
        ok &= np.isfinite(pred).all(axis=(1, 2)) & inp["reachable"]
        return pred, ok

    def predict(self, theta) -> tuple[np.ndarray, np.ndarray]:
        """Simulated observations (M, F_used, D) of sampled coordinates, and the ok mask."""
        return self.simulate_inputs(self.instance_inputs(self.values(theta)))

    def full_trajectories(self, theta):
        """The whole recorded trajectory (all frames, 3-D hand) of each walker: a Trajectory."""
        inp = self.instance_inputs(self.values(theta))
        batch = Batch.build(self.model, inp["ep_q"], stiffness=inp["K"], damping=inp["B"],
                            ramp_steps=np.rint(np.maximum(inp["ramp"], 1)).astype(np.int64),
                            q_initial=self.q_start, rest_mode=self.spec.rest_mode,
                            spring_mode=self.spec.spring_mode)
        return simulate(batch, duration=self.duration, dt=self.spec.dt,
                        integrator=self.spec.integrator, record_every=self.spec.record_every,
                        device=self.spec.device, precision=self.spec.precision)

    # ---- probabilities -----------------------------------------------------------------------
    def gaussian(self, pred: np.ndarray, sigma: np.ndarray) -> np.ndarray:
        chi2 = np.sum((pred - self.y[None]) ** 2, axis=(1, 2))
        n = self.n_obs
        return -0.5 * chi2 / sigma**2 - n * np.log(sigma) - 0.5 * n * math.log(2 * math.pi)

    def log_likelihood(self, theta) -> np.ndarray:
        """Gaussian log-likelihood (M,) of every walker; -inf where diverged or unreachable."""
        theta = np.atleast_2d(np.asarray(theta, dtype=float))
        inp = self.instance_inputs(self.values(theta))
        pred, ok = self.simulate_inputs(inp)
        with np.errstate(invalid="ignore", over="ignore"):
            ll = self.gaussian(np.where(ok[:, None, None], pred, 0.0), inp["sigma"])
        return np.where(ok & np.isfinite(ll), ll, -np.inf)

    def __call__(self, theta) -> np.ndarray:
        """Log posterior (M,): log prior + log likelihood; -inf (never NaN) when out of the
        prior support, diverged, or unreachable. One batched simulation per call."""
        theta = np.atleast_2d(np.asarray(theta, dtype=float))
        self.calls += 1
        lp = self.log_prior(theta)
        inside = np.isfinite(lp) & np.isfinite(theta).all(axis=1)
        out = np.full(theta.shape[0], -np.inf)
        if inside.any():
            out[inside] = lp[inside] + self.log_likelihood(theta[inside])
        return np.where(np.isnan(out), -np.inf, out)
