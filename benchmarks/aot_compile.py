"""Compile the engine's CUDA kernels for an H100/H200 (sm_90) ahead of time, on any machine.

A GPU run then loads cubins instead of spending its time compiling (NVRTC takes ~45 s per lane
module on one core; Warp's NVRTC needs no GPU and no driver).

    python benchmarks/aot_compile.py CACHE_DIR [--max-registers N] [--block-dim N] [--check]

writes Warp's kernel cache layout under CACHE_DIR/<warp version>/; on the GPU machine copy it
into ~/.cache/warp (or set WARP_CACHE_PATH=CACHE_DIR), and Warp loads the cubins instead of
compiling, as long as the module hashes match (same sources, same options). The register caps
of the one-lane time steps (CUDA_MAX_REGISTERS and CUDA_MAX_REGISTERS_WORLD, kernels/simd_step.py)
are part of the hash: --max-registers N compiles both at cap N (lane_variants.py --max-registers
N), once per cap to be timed. So is the block size (Warp compiles a module per block
size): --block-dim N for launches with N threads per block (lane_variants.py --block-dim N; the
default is Warp's 256). The modules are those of the float32 Euler runs without objects
(the benchmarks); the others (float64, RK4, the cylinder and boxes) compile on first use.
"""

import argparse
import time

import warp as wp


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("cache_dir")
    ap.add_argument("--block-dim", type=int, default=256)
    ap.add_argument("--max-registers", type=int, default=None,
                    help="register cap of both one-lane time steps (0: none; default: "
                         "kernels/simd_step.py's)")
    ap.add_argument("--cuda-tests", action="store_true",
                    help="also the modules the CUDA tests load (float64, the cylinder and boxes)")
    ap.add_argument("--check", action="store_true",
                    help="compile nothing: say which of these cubins CACHE_DIR lacks (exit 1 if any)")
    args = ap.parse_args()
    wp.config.kernel_cache_dir = args.cache_dir
    wp.config.quiet = True
    wp.init()
    from warp_ep.kernels import get_kernels, get_simd_kernels, simd_step
    from warp_ep.kernels.simd_step import cuda_register_cap

    if args.max_registers is not None:  # read when get_simd_kernels builds the time steps
        simd_step.CUDA_MAX_REGISTERS = simd_step.CUDA_MAX_REGISTERS_WORLD = args.max_registers

    from warp._src.context import user_modules  # not public API; a tool, not the package

    get_simd_kernels(1)  # builds (registers) the modules named below
    get_kernels("float32")
    names = ["warp_ep_simd1", "warp_ep_simd1_world", "warp_ep_simd1_frames",
             "warp_ep_statics_float32", "warp_ep_planning_float32"]
    if args.cuda_tests:  # also float64 and the cylinder's and boxes' kernels
        for precision in ("float32", "float64"):
            get_kernels(precision)
            for objects in (False, True):
                K = get_simd_kernels(1, precision, objects)
                names += [K.simd.module, K.simd.module + "_world", K.simd.module + "_frames"]
        names += ["warp_ep_statics_float64", "warp_ep_planning_float64"]
    names = [n for n in dict.fromkeys(names) if n in user_modules]  # (link frame: not objects)
    if args.check:
        import os
        import sys

        wanted = [user_modules[n].get_module_identifier(block_dim=args.block_dim) for n in names]
        root = os.path.join(args.cache_dir, wp.config.version)

        def has_cubin(identifier):
            folder = os.path.join(root, identifier)
            return os.path.isdir(folder) and any(f.endswith(".sm90.cubin")
                                                 for f in os.listdir(folder))

        missing = [w for w in wanted if not has_cubin(w)]
        print(f"register caps {cuda_register_cap()} / {cuda_register_cap(True)} (world frame), "
              f"block {args.block_dim}: {len(wanted) - len(missing)} of {len(wanted)} cubins "
              f"present" + (f"; missing {missing}" if missing else ""))
        sys.exit(1 if missing else 0)
    for name in names:
        module = user_modules[name]
        module.options["block_dim"] = args.block_dim
        module.mark_modified()
        start = time.perf_counter()
        paths = wp.compile_aot_module(module, arch=90, use_ptx=False)
        # the name a launch with this block size looks for in the cache
        expected = module.get_module_identifier(block_dim=args.block_dim)
        if paths[0].parent.name != expected:
            raise SystemExit(f"{name}: compiled {paths[0].parent.name}, a launch looks for {expected}")
        cap = cuda_register_cap(name.endswith("_world"))
        print(f"{name} (register cap {cap}, block {args.block_dim}): "
              f"{expected}, {time.perf_counter() - start:.0f} s", flush=True)


if __name__ == "__main__":
    main()
