"""Instance-steps per CPU-second of the scalar kernel and of the SIMD fast path at lane widths
4, 8 and 16, on the same batch and steps (the probe behind the SIMD design, docs/performance.md).

    python tests/perf/simd_rate.py MODEL BATCH STEPS [REPEATS]

Prints one JSON line per kernel. As tests/perf/kernel_rate.py: only the ``simulate`` launches
are timed, in the calling thread's CPU time (Warp runs CPU kernels in the calling thread), median
of REPEATS (default 3) runs after a compile-and-warm-up run.
"""

import json
import statistics
import sys
import time

import warp_ep.batch as batch_module
import warp_ep.simd as simd_module
from warp_ep import simulator as sim
from warp_ep.bench import bench_batch, bench_scene
from warp_ep.models import get_model


def rate(model_name: str, batch_size: int, steps: int, kernel: str, width: int,
         repeats: int) -> dict:
    model = get_model(model_name)
    batch = bench_batch(model, batch_size)
    launch, times = sim.launch, []

    def timed_launch(kern, dim, inputs, device):
        start = time.thread_time()
        launch(kern, dim, inputs, device)
        if kern.key.endswith("__simulate"):
            times.append(time.thread_time() - start)

    simd_module.DEFAULT_WIDTH = width
    sim.launch = timed_launch
    try:
        run = dict(scene=bench_scene(model), record_every=steps, kernel=kernel)
        batch_module.simulate(batch, duration=0.01, **run)  # compile and warm up
        times.clear()
        for _ in range(repeats):
            batch_module.simulate(batch, duration=steps * 1e-3, **run)
    finally:
        sim.launch = launch
    seconds = statistics.median(times)
    return {"model": model_name, "batch": batch_size, "steps": steps, "kernel": kernel,
            "width": width if kernel == "simd" else 1, "cpu_seconds": seconds,
            "instance_steps_per_cpu_s": batch_size * steps / seconds}


def main(model_name: str, batch_size: int, steps: int, repeats: int = 3) -> list:
    results = [rate(model_name, batch_size, steps, "scalar", 1, repeats)]
    for width in (4, 8, 16):
        results.append(rate(model_name, batch_size, steps, "simd", width, repeats))
    return results


if __name__ == "__main__":
    args = sys.argv[1:]
    for res in main(args[0], int(args[1]), int(args[2]), *(int(a) for a in args[3:4])):
        print(json.dumps(res), flush=True)
