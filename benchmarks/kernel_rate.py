"""Instance-steps per CPU-second of the simulate kernel alone, for comparing kernel versions on a
shared machine.

    python benchmarks/kernel_rate.py MODEL BATCH STEPS [REPEATS] [PRECISION]

Prints one JSON line. Unlike ``warp-ep bench`` (wall clock of a whole ``simulate`` call, set-up
included), this times only the ``simulate`` kernel launches and uses the calling thread's CPU
time (Warp runs CPU kernels in the calling thread), so other processes competing for the cores
distort it much less. Median of REPEATS (default 5) runs after a compile-and-warm-up run.
To compare two versions of the code, run it in a checkout of each, alternately. PRECISION is ``float32``
(default: 8 lanes per thread) or ``float64`` (one lane).
"""

import json
import statistics
import sys
import time

import warp_ep.batch as batch_module
from warp_ep import simulator as sim
from warp_ep.bench import bench_batch, bench_scene
from warp_ep.models import get_model


def main(model_name: str, batch_size: int, steps: int, repeats: int = 5,
         precision: str = "float32") -> dict:
    model = get_model(model_name)
    batch = bench_batch(model, batch_size)
    launch, times = sim.launch, []

    def timed_launch(kernel, dim, inputs, device):
        start = time.thread_time()
        launch(kernel, dim, inputs, device)
        if "simulate" in kernel.key:
            times.append(time.thread_time() - start)

    sim.launch = timed_launch
    run = dict(scene=bench_scene(model), record_every=steps, precision=precision)
    batch_module.simulate(batch, duration=0.01, **run)  # compile and warm up
    times.clear()
    for _ in range(repeats):
        batch_module.simulate(batch, duration=steps * 1e-3, **run)
    sim.launch = launch
    seconds = statistics.median(times)
    return {"model": model_name, "batch": batch_size, "steps": steps, "precision": precision,
            "cpu_seconds": seconds, "instance_steps_per_cpu_s": batch_size * steps / seconds}


if __name__ == "__main__":
    args = sys.argv[1:]
    print(json.dumps(main(args[0], int(args[1]), int(args[2]),
                          *(int(a) for a in args[3:4]), *args[4:5])), flush=True)
