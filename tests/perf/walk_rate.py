"""Walking on the scalar kernel against the SIMD fast path: one walk-search generation.

    python tests/perf/walk_rate.py [WALKERS] [SECONDS] [REPEATS]

A population of WALKERS (default 256) sampled as warp_ep.walk_search samples one (around the
shipped walking parameters, spread 0.06 of each search box, 3 significant digits), walked
SECONDS (default 5) at dt = 0.5 ms by :func:`warp_ep.walk.run_walk` (simulation with ground
contact, the balance rule and push-offs, then the gait scores), once per kernel after a
compile-and-warm-up run. Prints one JSON line per kernel: the wall clock of the whole
``run_walk`` (median of REPEATS, default 3), the thread CPU time of its ``simulate`` launches,
the instance-steps per second of those, the walkers still up; then a line comparing the two
kernels' outcomes (status and step counts per walker).
"""

import json
import statistics
import sys
import time

import numpy as np

from warp_ep import simulator as sim
from warp_ep.walk import WALK_PARAMS, run_walk
from warp_ep.walk_search import SEARCH_BOX, round_significant


def population(n: int, seed: int = 0, spread: float = 0.06) -> dict:
    rng = np.random.default_rng(seed)
    params = {}
    for name, (low, high) in SEARCH_BOX.items():
        mean = np.clip((WALK_PARAMS[name][0] - low) / (high - low), 0.0, 1.0)
        u = np.clip(mean + spread * rng.standard_normal(n), 0.0, 1.0)
        params[name] = round_significant(low + u * (high - low))
    return params


def measure(params: dict, seconds: float, kernel: str, repeats: int):
    launch, launch_times = sim.launch, []

    def timed_launch(kern, dim, inputs, device):
        start = time.thread_time()
        launch(kern, dim, inputs, device)
        if kern.key.endswith("__simulate"):
            launch_times.append(time.thread_time() - start)

    run = dict(dt=5e-4, record_every=20, kernel=kernel)
    sim.launch = timed_launch
    try:
        run_walk({k: v[:8] for k, v in params.items()}, duration=0.05, **run)  # compile
        walls, cpus, result = [], [], None
        for _ in range(repeats):
            launch_times.clear()
            start = time.perf_counter()
            result = run_walk(params, duration=seconds, **run)
            walls.append(time.perf_counter() - start)
            cpus.append(sum(launch_times))
    finally:
        sim.launch = launch
    n = len(params["push"])
    steps = int(round(seconds / 5e-4))
    cpu = statistics.median(cpus)
    line = {"kernel": kernel, "walkers": n, "seconds_walked": seconds, "steps": steps,
            "run_walk_wall_s": round(statistics.median(walls), 3),
            "simulate_cpu_s": round(cpu, 3),
            "M_instance_steps_per_cpu_s": round(n * steps / cpu / 1e6, 4),
            "still_up": int((result.scores["status"] < 2).sum())}
    return line, result


def main():
    n = int(sys.argv[1]) if len(sys.argv) > 1 else 256
    seconds = float(sys.argv[2]) if len(sys.argv) > 2 else 5.0
    repeats = int(sys.argv[3]) if len(sys.argv) > 3 else 3
    params = population(n)
    results = {}
    for kernel in ("scalar", "simd"):
        line, results[kernel] = measure(params, seconds, kernel, repeats)
        print(json.dumps(line), flush=True)
    a, b = results["scalar"].scores, results["simd"].scores
    print(json.dumps({
        "same_status": float(np.mean(a["status"] == b["status"])),
        "same_steps": float(np.mean(a["steps"] == b["steps"])),
        "mean_abs_step_difference": float(np.mean(np.abs(a["steps"] - b["steps"])))}))


if __name__ == "__main__":
    main()
