"""Where one shard of the humanoid-reach sweep task spends its time (cProfile, cumulative).

    python benchmarks/reach_shard_profile.py [N] [ROWS] [DEVICE]

N instances (default 8192) with random stiffness and damping scales and 100 random targets, as
a shard of sweeps/humanoid_reach_1m.toml; a 64-instance run first compiles the kernels. Prints
the wall time of the shard and the ROWS (default 25) most expensive calls. DEVICE: cpu (default)
or cuda (the GPU sweep's shard, sweeps/humanoid_reach_1m.toml: 65536).
"""

import cProfile
import pstats
import sys
import time

import numpy as np

from warp_ep.tasks_humanoid_reach import run_humanoid_reach_task


def shard_params(N: int, seed: int = 0) -> dict:
    rng = np.random.default_rng(seed)
    targets = rng.uniform([0.30, -0.45, 0.95], [0.55, -0.05, 1.35], (100, 3))
    return {"K_scale": np.exp(rng.uniform(np.log(0.5), np.log(4.0), N)),
            "B_scale": np.exp(rng.uniform(np.log(0.25), np.log(2.5), N)),
            "T": np.full(N, 0.5), "target": targets[rng.integers(0, 100, N)],
            "duration": np.full(N, 1.0), "dt": np.full(N, 1e-3),
            "integrator": np.array(["euler"] * N)}


if __name__ == "__main__":
    N = int(sys.argv[1]) if len(sys.argv) > 1 else 8192
    rows = int(sys.argv[2]) if len(sys.argv) > 2 else 25
    device = sys.argv[3] if len(sys.argv) > 3 else "cpu"
    params = shard_params(N)
    run_humanoid_reach_task({k: v[:64] for k, v in shard_params(64, seed=1).items()},
                            device=device)
    profiler = cProfile.Profile()
    start = time.perf_counter()
    profiler.runcall(run_humanoid_reach_task, params, device=device)
    print(f"shard of {N} on {device}: {time.perf_counter() - start:.2f} s")
    pstats.Stats(profiler).sort_stats("cumulative").print_stats(rows)
