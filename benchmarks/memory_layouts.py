"""Instance-major against body-major per-instance arrays, side by side in one process.

    python benchmarks/memory_layouts.py [--model M] [--batch N] [--steps 1000]   (CUDA)
    python benchmarks/memory_layouts.py --device cpu --model arm3 --batch 256 --steps 20

Body-major (the instance axis innermost, warp_ep.simulator.layout_for) is what CUDA runs;
instance-major is what the CPU runs.

One JSON line per (model, batch, layout): model, device, layout, batch, steps,
instance_steps_per_s (median of --repeats runs after a warm-up, see warp_ep.bench). The two
layouts of one (model, batch) run back to back so that clock and thermal drift affect both alike.
"""

import argparse
import json

from warp_ep import simulator as sim
from warp_ep.bench import bench_case


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--device", default="cuda")
    parser.add_argument("--model", action="append",
                        help="repeatable; default humanoid, humanoid-walk, arm3")
    parser.add_argument("--batch", type=int, action="append",
                        help="repeatable; default 8192, 32768, 131072")
    parser.add_argument("--steps", type=int, default=1000)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--precision", default="float32")
    args = parser.parse_args(argv)
    models = args.model or ["humanoid", "humanoid-walk", "arm3"]
    batches = args.batch or [8192, 32768, 131072]
    for model in models:
        for batch in batches:
            for layout in sim.LAYOUTS:
                with sim.forced_layout(layout):
                    res = bench_case(model, batch, args.steps, device=args.device,
                                     precision=args.precision, repeats=args.repeats)
                print(json.dumps({"model": model, "device": args.device, "layout": layout,
                                  "batch": batch, "steps": args.steps,
                                  "precision": args.precision, "seconds": res["seconds"],
                                  "instance_steps_per_s": res["instance_steps_per_s"]}),
                      flush=True)


if __name__ == "__main__":
    main()
