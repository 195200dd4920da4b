"""How many of the random walker bench batch (humanoid-walk, 512 instances, seed 2, 1 s on the
ground) diverge on CUDA, on the lane kernel and the scalar kernel. Run from the project root
on the device machine, or from an older tree (.gpu/old) to see whether a change moved the count:
    python3 tests/gpu/walk_divergence.py
(H100/H200, 2026-12-13: lanes 29 of 512 at HEAD 46701b8 and at 7379dae; the CPU lane kernel 34.)
"""
import numpy as np

from warp_ep.batch import simulate
from warp_ep.bench import bench_batch
from warp_ep.models import get_model
from warp_ep.scene import Ground, Scene

model = get_model("humanoid-walk")
batch = bench_batch(model, 512, seed=2)
for kernel in ("simd", "scalar"):
    result = simulate(batch, Scene(ground=Ground()), device="cuda", kernel=kernel,
                      duration=1.0, record_every=100)
    print("cuda", kernel, "status counts (running, settled, diverged, fallen)",
          np.bincount(result.status, minlength=4).tolist(), flush=True)
