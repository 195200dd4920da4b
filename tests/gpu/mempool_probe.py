"""Is the whole simulate call's fixed cost on CUDA (0.25 s at 65536 x 1000, session 5) the memory
pool handing its memory back to the driver between calls? Prints Warp's release threshold, then
times `warp-ep bench`'s humanoid case with it as it is and raised to half the GPU's memory.

    python tests/gpu/mempool_probe.py      (on the GPU machine)
"""

import json

import warp as wp

from warp_ep.bench import bench_case

wp.init()
device = "cuda:0"
print(json.dumps({"mempool_enabled": wp.is_mempool_enabled(device),
                  "release_threshold": wp.get_mempool_release_threshold(device)}), flush=True)
for label in ("as is", "threshold 0.5"):
    if label != "as is":
        wp.set_mempool_release_threshold(device, 0.5)
    r = bench_case("humanoid", batch=65536, steps=1000, device="cuda", repeats=3)
    print(json.dumps({"pool": label, "release_threshold": wp.get_mempool_release_threshold(device),
                      "seconds": r["seconds"], "kernel_seconds": r["kernel_seconds"],
                      "instance_steps_per_s": r["instance_steps_per_s"],
                      "kernel_instance_steps_per_s": r["kernel_instance_steps_per_s"]}), flush=True)
