"""Seconds to plan N humanoid reaches (the minimum-energy EP of Eq. 3 with its Torres-Zipser warm
start, float64, one CPU core), as the humanoid-reach sweep task plans a shard's targets.

    python benchmarks/plan_rate.py [N ...]     (default: 1 8 100 400)
"""

import sys
import time

import numpy as np

from warp_ep.models import get_model
from warp_ep.plan import plan_reach

model = get_model("humanoid")
rng = np.random.default_rng(0)
plan_reach(model, rng.uniform([0.30, -0.45, 0.95], [0.55, -0.05, 1.35], (2, 3)))  # compile
for n in [int(a) for a in sys.argv[1:]] or [1, 8, 100, 400]:
    targets = rng.uniform([0.30, -0.45, 0.95], [0.55, -0.05, 1.35], (n, 3))
    start = time.perf_counter()
    plan_reach(model, targets)
    seconds = time.perf_counter() - start
    print(f"{n} targets: {seconds:.3f} s ({1e3 * seconds / n:.1f} ms per target)", flush=True)
