"""The engine's time step in its variants (lanes, block size, register cap, frame), one process.

Lanes per thread, threads per block, register caps, link- or world-frame ABA, timed back to
back on one device.

    python benchmarks/lane_variants.py [--model humanoid] [--batch 131072] [--steps 4000]
        [--width 1] [--block-dim N] [--max-registers N] [--world-frame] [--repeats 1]
    python benchmarks/lane_variants.py --device cpu --model arm3 --batch 16 --steps 20 --width 8
        (CPU smoke test)

One JSON line per (model, batch, variant): "lanes_W" is kernels/simd_step.py with W instances
per thread (W = 1: one instance per thread, the CUDA default; W = 8: the CPU's). Timed as
``warp-ep bench`` times its whole call (warp_ep.bench: rest lengths, uploads, the launches,
read-back, energy of the two recorded frames) after a 10-step warm-up that excludes
compilation, median of --repeats; long runs (131072 x 4000 steps) amortise the set-up, so
their rate is the time step's own. On CUDA a final "kernel_info" line gives each time step's
registers per thread and spilled (local) bytes. --max-registers N builds both one-lane time
steps at register cap N instead of kernels/simd_step.py's; --world-frame runs every model on
the world-frame one-lane kernel, also those that warp_ep.simd.uses_link_frame sends to the
link frame.
"""

import argparse
import json
import statistics
import time

import warp_ep.simd as simd_module
from warp_ep import simulator as sim
from warp_ep.kernels import simd_step
from warp_ep.batch import simulate
from warp_ep.bench import bench_batch, bench_scene
from warp_ep.models import get_model


default_launch = sim.launch


def timed(run, repeats):
    """Median seconds of ``repeats`` calls of ``run(None)`` (the full run), after ``run(10)``:
    ten steps that compile the kernels and warm up, so no compilation is timed."""
    run(10)
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        run(None)
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def launcher(block_dim):
    """simulator.launch with ``block_dim`` threads per block."""
    def launch(kernel, dim, inputs, device):
        sim.warp().launch(kernel, dim=dim, inputs=inputs, device=device, block_dim=block_dim)
    return launch


def kernel_info(device, widths, block_dims=(None,)):
    """Registers and spilled bytes of each kernel as compiled for the block sizes that ran
    (None: the module's default, 256). Asking for another block size would compile the whole
    module again for it (~45 s for a lane module)."""
    from warp._src.context import get_cuda_kernel_properties  # not public API, hence guarded

    from warp_ep.kernels import get_simd_kernels

    info = {"kernel_info": True, "device": device}
    kernels = {}
    for w in widths:
        K = get_simd_kernels(w)
        kernels[f"lanes_{w}"] = K.step.simulate
        if K.step_world is not K.step:  # one lane: the world-frame kernel (contact models)
            kernels[f"lanes_{w}_world"] = K.step_world.simulate
    for name, kernel in kernels.items():
        for block_dim in block_dims:
            label = name if block_dim is None else f"{name}_block_{block_dim}"
            try:
                info[label] = get_cuda_kernel_properties(kernel, device, block_dim)
            except Exception as err:  # informative only
                info[label] = repr(err)
    return info


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--model", action="append")
    ap.add_argument("--batch", type=int, action="append")
    ap.add_argument("--width", type=int, action="append")
    ap.add_argument("--steps", type=int, default=300)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--device", default="cuda")
    ap.add_argument("--block-dim", type=int, action="append",
                    help="threads per CUDA block of the simulate launches (default: Warp's 256)")
    ap.add_argument("--max-registers", type=int, default=None,
                    help="register cap of both one-lane time steps (0: none)")
    ap.add_argument("--world-frame", action="store_true",
                    help="the world-frame one-lane kernel for every model")
    args = ap.parse_args()
    if args.max_registers is not None:  # read when the kernels are built, below
        simd_step.CUDA_MAX_REGISTERS = simd_step.CUDA_MAX_REGISTERS_WORLD = args.max_registers
    if args.world_frame:  # simulate_simd asks this which one-lane kernel to launch
        simd_module.uses_link_frame = lambda *args, **kwargs: False
    models = args.model or ["humanoid", "humanoid-walk"]
    batches = args.batch or [8192, 32768, 131072]
    widths = args.width or [1]
    dt = 1e-3
    for name in models:
        model = get_model(name)
        scene = bench_scene(model)
        for N in batches:
            batch = bench_batch(model, N, seed=0)
            cases = [(f"lanes_{w}", w, b) for w in widths for b in (args.block_dim or [None])]
            for label, width, block_dim in cases:
                if block_dim is not None:
                    label = f"{label}_block_{block_dim}"
                    sim.launch = launcher(block_dim)
                else:
                    sim.launch = default_launch
                if width is not None:  # the CPU path reads DEFAULT_WIDTH, CUDA CUDA_WIDTH
                    simd_module.CUDA_WIDTH = simd_module.DEFAULT_WIDTH = width

                def run(steps, batch=batch, scene=scene):
                    steps = steps or args.steps
                    simulate(batch, scene, duration=steps * dt, dt=dt, record_every=steps,
                             device=args.device)

                seconds = timed(run, args.repeats)
                print(json.dumps({"model": name, "device": args.device, "batch": N,
                                  "steps": args.steps, "kernel": label, "seconds": seconds,
                                  "instance_steps_per_s": N * args.steps / seconds}),
                      flush=True)
    if args.device.startswith("cuda"):
        print(json.dumps(kernel_info(args.device, widths, tuple(args.block_dim or [None]))),
              flush=True)


if __name__ == "__main__":
    main()
