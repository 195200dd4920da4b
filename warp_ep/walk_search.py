"""Batched search for walking parameters: a cross-entropy loop over :func:`warp_ep.walk.run_walk`.

Each generation simulates a population of walkers in one batch, scores each with
:func:`gait_cost` (falling costs most; then the distance of speed, cadence and stance fraction
from the human ranges (docs/walking.md), and the joint-angle RMSE against the normative curves),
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
#: where the first search stage starts: hand-set values (swing knee and thigh angles from the
#: normative curves, SIMBICON-like feedback gains), before any search
INITIAL_GUESS = {
    "stiffness_scale": 2.0, "damping_scale": 1.0, "lift_time": 0.25, "min_swing_time": 0.1,
    "push": 0.01, "push_time": 0.1, "swing_hip": 30.0, "swing_hip_late": 20.0, "c_d": 0.5,
    "c_v": 0.2, "swing_knee": 60.0, "swing_knee_late": 5.0, "swing_ankle": 0.0,
    "stance_knee": 5.0, "stance_ankle": 5.0, "torso_lean": 5.0, "pelvis_pitch": 5.0,
    "pelvis_gain": 1.0, "pelvis_damping": 0.0, "speed0": 0.8, "lean": 3.0,
}
#: human ranges (speed 0.8-1.6 m/s, cadence 90-130 steps/min, stance fraction
#: 0.55-0.68), narrowed by a margin so that the found gait lies inside rather than on an edge;
#: (low, high, scale of the penalty outside)
TARGET_RANGES = {"speed": (0.95, 1.4, 0.2), "cadence": (95.0, 125.0, 20.0),
                 "stance_fraction": (0.57, 0.66, 0.05)}
RMSE_TARGET_DEG = 9.0
FLIGHT_WEIGHT = 5.0  # per unit flight fraction: walking has none


def round_significant(x, digits: int = 3) -> np.ndarray:
    """x rounded to ``digits`` significant digits (0 stays 0)."""
    x = np.asarray(x, dtype=float)
    scale = 10.0 ** (digits - 1 - np.floor(np.log10(np.where(x == 0, 1.0, np.abs(x)))))
    return np.round(x * scale) / scale


def _outside(x, low, high, scale):
    x = np.asarray(x, dtype=float)
    d = np.maximum(np.maximum(low - x, x - high), 0.0) / scale
    return np.where(np.isfinite(d), np.minimum(d, 3.0), 3.0)


RMSE_SLOPE = 0.2  # cost per degree of joint RMSE above RMSE_TARGET_DEG


def gait_cost(scores: dict, duration: float, rmse_slope: float = RMSE_SLOPE,
              ranges: dict | None = None) -> np.ndarray:
    """Lower is better: 10-20 for a fall (earlier is worse), plus the gait terms: the
    distance outside each of TARGET_RANGES (entries of ``ranges`` replace them), the joint
    RMSE (mostly above RMSE_TARGET_DEG) and any flight phase."""
    walked = np.nan_to_num(np.asarray(scores["time_walked"], dtype=float)) / duration
    fell = np.asarray(scores["status"]) >= 2
    cost = np.where(fell, 10.0 + 10.0 * (1.0 - walked), 0.0)
    for name, (low, high, scale) in {**TARGET_RANGES, **(ranges or {})}.items():
        cost = cost + _outside(scores[name], low, high, scale)
    rmse = np.nan_to_num(np.asarray(scores["joint_rmse"], dtype=float), nan=60.0)
    flight = np.nan_to_num(np.asarray(scores["flight_fraction"], dtype=float), nan=0.0)
    return cost + rmse_slope * np.maximum(rmse - RMSE_TARGET_DEG, 0.0) + 0.02 * rmse \
        + FLIGHT_WEIGHT * flight


#: running: the push goes up to the top of its range (the rest of the box as for walking)
RUN_BOX = {**SEARCH_BOX, "push": (0.01, 0.1), "push_time": (0.05, 0.4), "speed0": (0.8, 3.0),
           "lift_time": (0.05, 0.5)}


def running_cost(scores: dict, duration: float) -> np.ndarray:
    """Lower is better: 10-20 for a fall, then the strides without a flight phase (both feet
    off the ground for at least walk.MIN_FLIGHT), a shortfall from 10 strides with flight, and
    a run's stance fraction (below 0.45) and speed (above 1.2 m/s)."""
    walked = np.nan_to_num(np.asarray(scores["time_walked"], dtype=float)) / duration
    fell = np.asarray(scores["status"]) >= 2
    strides = np.maximum(np.asarray(scores["strides"], dtype=float), 0.0)
    flights = np.asarray(scores["flight_strides"], dtype=float)
    missing = strides - flights
    return np.where(fell, 10.0 + 10.0 * (1.0 - walked), 0.0) + 0.5 * missing \
        + 0.5 * np.maximum(10.0 - flights, 0.0) \
        + _outside(scores["stance_fraction"], 0.0, 0.45, 0.1) \
        + _outside(scores["speed"], 1.2, 10.0, 0.4) \
        + 0.01 * np.nan_to_num(np.asarray(scores["joint_rmse"], dtype=float), nan=60.0)


GOALS = {"walk": (SEARCH_BOX, gait_cost), "run": (RUN_BOX, running_cost)}


def cross_entropy_search(*, generations: int = 12, population: int = 128, elite: int = 16,
                         duration: float = 8.0, dt: float = 5e-4, seed: int = 0,
                         start: dict | None = None, spread: float = 0.25, workers: int = 1,
                         device: str = "cpu", fixed: dict | None = None, goal: str = "walk",
                         scenarios: list | None = None, rmse_slope: float = RMSE_SLOPE,
                         ranges: dict | None = None, log=print) -> dict:
    """Run the loop; returns the best parameters, their cost and scores, and the history.

    ``scenarios``: perturbations every candidate must survive, each a dict of factors on its
    parameters (e.g. ``{"speed0": 1.3}``: a start 30 % faster); a candidate's cost is its worst
    over the nominal run and the scenarios (the scores kept are the nominal run's).
    ``ranges``: {score: (low, high, penalty scale)} replacing entries of TARGET_RANGES."""
    if not (1 <= elite <= population):
        raise InputError("elite", elite, f"must be between 1 and population={population}")
    for name, value in (("generations", generations), ("population", population)):
        if value < 1:
            raise InputError(name, value, "must be >= 1")
    if goal not in GOALS:
        raise InputError("goal", goal, f"must be one of {list(GOALS)}")
    box, cost_fn = GOALS[goal]
    for name, value in (ranges or {}).items():
        if name not in TARGET_RANGES:
            raise InputError(f"ranges.{name}", value, f"must be one of {list(TARGET_RANGES)}")
        if (len(value) != 3 or not all(np.isfinite(v) for v in value)
                or not value[0] < value[1] or not value[2] > 0):
            raise InputError(f"ranges.{name}", value, "must be [low, high, scale] with "
                             "low < high and scale > 0")
    names = [n for n in box if n not in (fixed or {})]
    low = np.array([box[n][0] for n in names])
    high = np.array([box[n][1] for n in names])
    start = {**INITIAL_GUESS, **(start or {})}
    mean = np.clip((np.array([start[n] for n in names]) - low) / (high - low), 0.0, 1.0)
    std = np.full(len(names), spread)
    rng = np.random.default_rng(seed)
    best = {"cost": np.inf}
    history = []
    for g in range(generations):
        t0 = time.time()
        u = np.clip(mean + std * rng.standard_normal((population, len(names))), 0.0, 1.0)
        u[0] = mean  # the current mean is always evaluated
        # candidates are rounded to 3 significant digits, so that the best one is exactly the
        # parameter set that can be written down (and shipped) and rerun
        values = round_significant(low + u * (high - low))
        params = {n: values[:, k] for k, n in enumerate(names)}
        params.update({k: np.full(population, v) for k, v in (fixed or {}).items()})
        cases = [{}] + list(scenarios or [])
        batch = {k: np.concatenate([np.clip(v * case.get(k, 1.0), *WALK_PARAMS[k][1:3])
                                    for case in cases]) for k, v in params.items()}
        run = run_walk(batch, duration=duration, dt=dt, record_every=20, workers=workers,
                       device=device)
        costed = cost_fn(run.scores, duration, rmse_slope, ranges) if goal == "walk" else \
            cost_fn(run.scores, duration)
        all_costs = costed.reshape(len(cases), population)
        cost = all_costs.max(axis=0)
        run.scores = {k: np.asarray(v)[:population] for k, v in run.scores.items()}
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
            f"{s['joint_rmse']:.1f}, flight strides {s['flight_strides']:.0f}/{s['strides']:.0f},"
            f" walked {s['time_walked']:.1f} s ({time.time() - t0:.0f} s)")
    best["history"] = history
    best["mean"] = {n: float(low[k] + mean[k] * (high[k] - low[k])) for k, n in enumerate(names)}
    best["settings"] = dict(generations=generations, population=population, elite=elite,
                            duration=duration, dt=dt, seed=seed, spread=spread, fixed=fixed,
                            goal=goal, scenarios=scenarios, rmse_slope=rmse_slope,
                            ranges=ranges)
    return best


def write_result(result: dict, path) -> None:
    with open(path, "w") as f:
        json.dump(result, f, indent=1)
