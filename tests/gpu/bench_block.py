"""Thread-per-instance against block-per-instance (issue 7), side by side in one process.

On the GPU machine:   python tests/gpu/bench_block.py
CPU smoke test:       python tests/gpu/bench_block.py --device cpu --batch 16 --steps 20 \
                          --parity-batch 8

One JSON line per (batch, kernel): model, device, kernel ("thread": kernels/step.py with the
device's default layout, "block": kernels/block_step.py, one per --min-blocks, "warp":
kernels/warp_step.py), batch, steps, seconds, instance_steps_per_s. All are timed the same way as
``warp-ep bench`` (warp_ep.bench): the whole simulate call (rest lengths, uploads, the launch,
the read-back), after a 10-step warm-up that excludes compilation, median of --repeats runs; the
kernels of one batch run back to back. On CUDA a "kernel_info" line: registers per thread and
spilled bytes of each kernel. Then one "parity" line: after 1 s (float32), max |q_block -
q_thread|, max |q_warp - q_thread| and, for scale, max |q_thread(float32) - q_thread(float64)|,
over --parity-batch instances.
"""

import argparse
import json
import statistics
import time

import numpy as np

from warp_ep.batch import simulate
from warp_ep.bench import bench_batch
from warp_ep.gpu_block import default_block_dim, simulate_block
from warp_ep.models import get_model


def timed(run, repeats):
    run(10)  # compile and warm up
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        run(None)
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def kernel_info(device, n_bodies, block_dim, min_blocks, warp_min_blocks):
    """Registers per thread and local (spill) memory of the two compiled CUDA kernels."""
    from warp._src.context import get_cuda_kernel_properties  # not public API, hence guarded

    from warp_ep import simulator as sim
    from warp_ep.gpu_block import block_kernels, warp_kernels

    info = {"kernel_info": True, "device": device}
    kernels = {"thread": (sim.kernels("float32").step.simulate, None)}
    for k in min_blocks:
        kernels[f"block_min_blocks_{k}"] = (
            block_kernels("float32", n_bodies, block_dim, k).simulate_block, block_dim)
    for k in warp_min_blocks:
        kernels[f"warp_min_blocks_{k}"] = (warp_kernels("float32", n_bodies, k).simulate_warp,
                                           32)
    for name, (kernel, dim) in kernels.items():
        try:
            info[name] = get_cuda_kernel_properties(kernel, device, dim)
        except Exception as err:  # the figures are informative only
            info[name] = repr(err)
    return info


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--device", default="cuda")
    parser.add_argument("--model", default="humanoid")
    parser.add_argument("--batch", type=int, action="append",
                        help="repeatable; default 8192, 32768, 131072")
    parser.add_argument("--steps", type=int, default=500)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--block-dim", type=int, default=None)
    parser.add_argument("--min-blocks", type=int, action="append",
                        help="repeatable: block kernel variants with __launch_bounds__(block_dim,"
                             " MIN_BLOCKS); default 0 (the compiler's register count)")
    parser.add_argument("--warp-min-blocks", type=int, action="append",
                        help="repeatable: warp kernel variants, __launch_bounds__(32, N); "
                             "default 0")
    parser.add_argument("--parity-batch", type=int, default=8192)
    parser.add_argument("--kernel", action="append", choices=["thread", "block", "warp"],
                        help="repeatable; default all three")
    args = parser.parse_args(argv)
    model = get_model(args.model)
    dt = 1e-3
    block_dim = args.block_dim or default_block_dim(model.n_dof)
    min_blocks = args.min_blocks or [0]
    variants = [("thread", 0)] if "thread" in (args.kernel or ["thread"]) else []
    if "block" in (args.kernel or ["block"]):
        variants += [("block", k) for k in min_blocks]
    if "warp" in (args.kernel or ["warp"]):
        variants += [("warp", k) for k in args.warp_min_blocks or [0]]
    for n in args.batch or [8192, 32768, 131072]:
        batch = bench_batch(model, n)
        for kernel, k in variants:
            def run(steps, kernel=kernel, k=k):
                duration = (steps or args.steps) * dt
                if kernel == "thread":
                    simulate(batch, duration=duration, dt=dt, record_every=steps or args.steps,
                             device=args.device)
                else:
                    simulate_block(batch, duration=duration, dt=dt, device=args.device,
                                   block_dim=block_dim, min_blocks=k, kernel=kernel)
            seconds = timed(run, args.repeats)
            print(json.dumps({"model": args.model, "device": args.device, "kernel": kernel,
                              "block_dim": {"block": block_dim, "warp": 32}.get(kernel),
                              "min_blocks": k if kernel != "thread" else None,
                              "batch": n, "steps": args.steps, "precision": "float32",
                              "seconds": seconds,
                              "instance_steps_per_s": n * args.steps / seconds}), flush=True)
    if args.device.startswith("cuda"):
        print(json.dumps(kernel_info(args.device, model.n_dof, block_dim, min_blocks,
                                     args.warp_min_blocks or [0])), flush=True)
    if args.parity_batch:
        batch = bench_batch(model, args.parity_batch, seed=7)
        block = simulate_block(batch, duration=1.0, device=args.device, block_dim=block_dim)
        warp = simulate_block(batch, duration=1.0, device=args.device, kernel="warp")
        thread = simulate(batch, duration=1.0, record_every=1000, device=args.device)
        exact = simulate(batch, duration=1.0, record_every=1000, device=args.device,
                         precision="float64")
        print(json.dumps({
            "parity": True, "model": args.model, "device": args.device,
            "batch": args.parity_batch, "seconds_simulated": 1.0,
            "max_abs_dq_block_vs_thread": float(np.abs(block.q - thread.q[:, -1]).max()),
            "max_abs_dq_thread_f32_vs_f64": float(np.abs(thread.q[:, -1]
                                                         - exact.q[:, -1]).max()),
            "max_abs_dq_warp_vs_thread": float(np.abs(warp.q - thread.q[:, -1]).max()),
            "median_abs_dq_block_vs_thread": float(np.median(np.abs(block.q
                                                                   - thread.q[:, -1]))),
            "status_equal": bool(np.array_equal(block.status, thread.status)
                                 and np.array_equal(warp.status, thread.status)),
            "max_abs_q_moved": float(np.abs(thread.q[:, -1] - batch.q_initial).max())}),
            flush=True)


if __name__ == "__main__":
    main()
