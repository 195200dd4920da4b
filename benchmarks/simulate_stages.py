"""Where the whole ``simulate`` call's time goes besides its time-stepping launches.

    python benchmarks/simulate_stages.py [--model humanoid] [--batch 65536] [--steps 1000] [--device cuda]
    python benchmarks/simulate_stages.py --device cpu --cuda-like --batch 4096 --steps 2
        (the GPU path's host work, on the CPU)

Launches and copies are asynchronous, so cProfile cannot tell where a CUDA call's set-up goes.
Here each stage of the call (rest lengths, model upload, lane uploads, allocations, scratch,
the kernels by name, read-backs) is wrapped in a timer that synchronises the device before
and after it; times are exclusive (a stage called inside another is not counted twice).
Prints one JSON line per repeat: the whole call unsynchronised (as ``warp-ep bench`` times
it) and synchronised, each stage's seconds and call count, and the unaccounted rest (host work
between stages). Synchronising costs a little itself, so the sum can exceed the
unsynchronised whole call.
"""

import argparse
import json
import time
from collections import defaultdict

from warp_ep import batch as batch_module
from warp_ep import simd as simd_module
from warp_ep import simulator as sim
from warp_ep.batch import simulate
from warp_ep.bench import bench_batch, bench_scene
from warp_ep.models import get_model

totals = defaultdict(float)
counts = defaultdict(int)
stack = []  # the running stages' child time, for exclusive times
device_name = "cpu"


def timed(name, fn):
    def wrapper(*args, **kwargs):
        wp = sim.warp()
        wp.synchronize_device(device_name)
        stack.append(0.0)
        start = time.perf_counter()
        try:
            return fn(*args, **kwargs)
        finally:
            wp.synchronize_device(device_name)
            elapsed = time.perf_counter() - start
            children = stack.pop()
            label = name(args) if callable(name) else name
            totals[label] += elapsed - children
            counts[label] += 1
            if stack:
                stack[-1] += elapsed
    return wrapper


def install():
    """Wrap each stage where simulate looks it up (module globals)."""
    batch_module.rest_lengths = timed("rest_lengths", batch_module.rest_lengths)
    sim.upload_model = timed("upload_model", sim.upload_model)
    simd_module.lane_array = timed("lane uploads", simd_module.lane_array)
    simd_module.lane_gait = timed("lane_gait", simd_module.lane_gait)
    simd_module.lane_contact = timed("lane_contact", simd_module.lane_contact)
    simd_module._set_tree_arrays = timed("tree arrays", simd_module._set_tree_arrays)
    simd_module._lane_scratch = timed("scratch", simd_module._lane_scratch)
    sim.instance_zeros = timed("instance_zeros", sim.instance_zeros)
    sim.to_device = timed("to_device", sim.to_device)
    sim.to_numpy = timed("read-back", sim.to_numpy)
    sim.launch = timed(lambda args: "kernel " + args[0].key.split("__")[-1], sim.launch)


def main():
    global device_name
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--model", default="humanoid")
    ap.add_argument("--batch", type=int, default=65536)
    ap.add_argument("--steps", type=int, default=1000)
    ap.add_argument("--device", default="cuda")
    ap.add_argument("--repeats", type=int, default=2)
    ap.add_argument("--cuda-like", action="store_true",
                    help="on the CPU: one lane per thread in the GPU's memory layout, so that the "
                         "host-side stages (uploads, read-backs) do the GPU path's work")
    args = ap.parse_args()
    if args.cuda_like:
        from warp_ep.simulator import forced_layout

        simd_module.DEFAULT_WIDTH = 1
        forced_layout("body-major").__enter__()  # for the whole run
    device_name = args.device
    model = get_model(args.model)
    work = bench_batch(model, args.batch)

    def run(batch, steps):
        return simulate(batch, bench_scene(model), duration=steps * 1e-3, dt=1e-3,
                        record_every=steps, device=args.device)

    run(bench_batch(model, 64), 10)  # compile / load
    start = time.perf_counter()
    run(work, args.steps)
    plain = time.perf_counter() - start  # unsynchronised, as warp-ep bench times it
    install()
    for _ in range(args.repeats):
        totals.clear(), counts.clear()
        start = time.perf_counter()
        run(work, args.steps)
        whole = time.perf_counter() - start
        stages = {k: {"seconds": round(v, 4), "calls": counts[k]}
                  for k, v in sorted(totals.items(), key=lambda kv: -kv[1])}
        print(json.dumps({"model": args.model, "device": args.device, "batch": args.batch,
                          "steps": args.steps, "whole_unsynchronised": round(plain, 4),
                          "whole_synchronised": round(whole, 4),
                          "unaccounted": round(whole - sum(totals.values()), 4),
                          "stages": stages}), flush=True)


if __name__ == "__main__":
    main()
