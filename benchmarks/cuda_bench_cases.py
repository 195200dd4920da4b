"""The standard CUDA cases of ``warp-ep bench``: three models at two batch sizes, one JSON line each.

    python benchmarks/cuda_bench_cases.py [--vs-mujoco] [--steps 1000] [--repeats 3]
    python benchmarks/cuda_bench_cases.py --device cpu --scale 0.01 --steps 10 --repeats 1
        (CPU smoke test)

The cases are humanoid and humanoid-walk at 32768 and 65536 instances, arm3 at 65536, float32,
semi-implicit Euler, dt = 1 ms; each line is ``warp_ep.bench.bench_case``'s (the whole
``simulate`` call and its time-stepping launches; with --vs-mujoco MuJoCo Warp on the exported
model in the same process). --scale multiplies every batch size (for a quick run).
"""

import argparse
import json

from warp_ep.bench import bench_case

CASES = (("humanoid", 32768), ("humanoid", 65536), ("humanoid-walk", 32768),
         ("humanoid-walk", 65536), ("arm3", 65536))


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--device", default="cuda")
    ap.add_argument("--steps", type=int, default=1000)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--scale", type=float, default=1.0, help="multiplies every batch size")
    ap.add_argument("--vs-mujoco", action="store_true",
                    help="also time MuJoCo Warp (CUDA) or mujoco.rollout (CPU)")
    args = ap.parse_args(argv)
    for model, batch in CASES:
        n = max(1, int(round(batch * args.scale)))
        print(json.dumps(bench_case(model, n, args.steps, device=args.device,
                                    repeats=args.repeats, vs_mujoco=args.vs_mujoco)), flush=True)


if __name__ == "__main__":
    main()
