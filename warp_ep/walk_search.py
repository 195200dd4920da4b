"""Batched search for walking parameters: a cross-entropy loop over :func:`warp_ep.walk.run_walk`.

Each generation simulates a population of walkers in one batch, scores each with
:func:`gait_cost` (falling costs most; then the distance of speed, cadence and stance fraction
from the human ranges of the issue, and the joint-angle RMSE against the normative curves),
and refits a diagonal Gaussian (in coordinates normalised to the search box) to the elite.
Reproduce the shipped defaults: ``warp-ep walk-search`` (see docs/walking.md).
"""

from __future__ import annotations

import json
import time

import numpy as np

from .errors import InputError
from .walk import WALK_PARAMS, run_walk

#: searched parameters and their boxes (the rest keep their defaults)
SEARCH_BOX = {
    "stiffness_scale": (2.0, 5.0), "damping_scale": (0.5, 3.0),
    "lift_time": (0.1, 0.5), "min_swing_time": (0.05, 0.4),
    "push": (0.0, 0.03), "push_time": (0.05, 0.3),
    "swing_hip": (0.0, 45.0), "swing_hip_late": (-15.0, 30.0),
    "c_d": (-1.0, 3.0), "c_v": (-0.5, 1.5),
    "swing_knee": (20.0, 80.0), "swing_knee_late": (0.0, 30.0), "swing_ankle": (-15.0, 15.0),
    "stance_knee": (0.0, 25.0), "stance_ankle": (-10.0, 15.0),
    "torso_lean": (-5.0, 15.0), "pelvis_pitch": (-5.0, 20.0),
    "pelvis_gain": (0.3, 4.0), "pelvis_damping": (0.0, 0.3),
    "speed0": (0.5, 1.5), "lean": (3.0, 5.0),
}
#: the issue's human ranges: speed m/s, cadence steps/min, stance fraction
TARGET_RANGES = {"speed": (0.8, 1.6, 0.4), "cadence": (90.0, 130.0, 20.0),
                 "stance_fraction": (0.55, 0.68, 0.05)}
RMSE_TARGET_DEG = 10.0


def _outside(x, low, high, scale):
    x = np.asarray(x, dtype=float)
    d = np.maximum(np.maximum(low - x, x - high), 0.0) / scale
    return np.where(np.isfinite(d), np.minimum(d, 3.0), 3.0)


def gait_cost(scores: dict, duration: float) -> np.ndarray:
    """Lower is better: 10-20 for a fall (earlier is worse), plus the gait terms."""
    walked = np.nan_to_num(np.asarray(scores["time_walked"], dtype=float)) / duration
    fell = np.asarray(scores["status"]) >= 2
    cost = np.where(fell, 10.0 + 10.0 * (1.0 - walked), 0.0)
    for name, (low, high, scale) in TARGET_RANGES.items():
        cost = cost + _outside(scores[name], low, high, scale)
    rmse = np.nan_to_num(np.asarray(scores["joint_rmse"], dtype=float), nan=60.0)
    return cost + np.maximum(rmse - RMSE_TARGET_DEG, 0.0) / 10.0 + 0.02 * rmse


def cross_entropy_search(*, generations: int = 12, population: int = 128, elite: int = 16,
                         duration: float = 8.0, dt: float = 5e-4, seed: int = 0,
                         start: dict | None = None, spread: float = 0.25, workers: int = 1,
                         device: str = "cpu", fixed: dict | None = None,
                         log=print) -> dict:
    """Run the loop; returns the best parameters, their cost and scores, and the history."""
    if not (1 <= elite <= population):
        raise InputError("elite", elite, f"must be between 1 and population={population}")
    for name, value in (("generations", generations), ("population", population)):
        if value < 1:
            raise InputError(name, value, "must be >= 1")
    names = list(SEARCH_BOX)
    low = np.array([SEARCH_BOX[n][0] for n in names])
    high = np.array([SEARCH_BOX[n][1] for n in names])
    start = {**{n: WALK_PARAMS[n][0] for n in names}, **(start or {})}
    mean = np.clip((np.array([start[n] for n in names]) - low) / (high - low), 0.0, 1.0)
    std = np.full(len(names), spread)
    rng = np.random.default_rng(seed)
    best = {"cost": np.inf}
    history = []
    for g in range(generations):
        t0 = time.time()
        u = np.clip(mean + std * rng.standard_normal((population, len(names))), 0.0, 1.0)
        u[0] = mean  # the current mean is always evaluated
        values = low + u * (high - low)
        params = {n: values[:, k] for k, n in enumerate(names)}
        params.update({k: np.full(population, v) for k, v in (fixed or {}).items()})
        run = run_walk(params, duration=duration, dt=dt, record_every=20, workers=workers,
                       device=device)
        cost = gait_cost(run.scores, duration)
        order = np.argsort(cost)
        top = order[:elite]
        mean = u[top].mean(axis=0)
        std = np.maximum(u[top].std(axis=0), 0.02)
        i = int(order[0])
        if cost[i] < best["cost"]:
            best = {"cost": float(cost[i]),
                    "params": {n: float(values[i, k]) for k, n in enumerate(names)},
                    "scores": {k: float(np.asarray(v, dtype=float)[i])
                               for k, v in run.scores.items()}}
        standing = int((run.scores["status"] < 2).sum())
        history.append({"generation": g, "best_cost": float(cost[i]),
                        "median_cost": float(np.median(cost)), "standing": standing})
        s = best["scores"]
        log(f"gen {g}: best {cost[i]:.3f} median {np.median(cost):.2f}, {standing}/{population}"
            f" walked {duration:g} s; best so far {best['cost']:.3f}: speed {s['speed']:.2f}, "
            f"cadence {s['cadence']:.0f}, stance {s['stance_fraction']:.2f}, rmse "
            f"{s['joint_rmse']:.1f}, walked {s['time_walked']:.1f} s ({time.time() - t0:.0f} s)")
    best["history"] = history
    best["mean"] = {n: float(low[k] + mean[k] * (high[k] - low[k])) for k, n in enumerate(names)}
    best["settings"] = dict(generations=generations, population=population, elite=elite,
                            duration=duration, dt=dt, seed=seed, spread=spread, fixed=fixed)
    return best


def write_result(result: dict, path) -> None:
    with open(path, "w") as f:
        json.dump(result, f, indent=1)
