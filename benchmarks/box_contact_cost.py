"""What the box contacts cost: simulate-kernel CPU time of reaches without boxes, with a box far
away (every capsule rejected by the bounding test) and with a box they press into.

    python benchmarks/box_contact_cost.py MODEL BATCH STEPS [REPEATS]

MODEL is arm3 (targets in front of the shoulder, inside a desk) or humanoid (targets 1 cm
inside a table top). Prints one JSON line per case: median of REPEATS (default 3) runs after a
warm-up, CPU time of the calling thread (Warp runs CPU kernels there), dt = 0.5 ms.
"""

import json
import statistics
import sys
import time

import numpy as np

import warp_ep.batch as batch_module
from warp_ep import plan
from warp_ep import simulator as sim
from warp_ep.boxes import SolidBox
from warp_ep.models import get_model
from warp_ep.scene import Scene

SCENES = {  # targets (task plane) and the box they lie in
    "arm3": (lambda rng, n: np.c_[rng.uniform(0.42, 0.5, n), rng.uniform(-0.3, -0.2, n)],
             SolidBox((0.55, 0.0, -0.25), (0.15, 0.5, 0.1))),
    "humanoid": (lambda rng, n: np.c_[rng.uniform(0.35, 0.5, n), rng.uniform(-0.25, -0.15, n),
                                      np.full(n, 0.86)],
                 SolidBox((0.42, -0.2, 0.85), (0.15, 0.25, 0.02))),
}


def main(model_name: str, batch_size: int, steps: int, repeats: int = 3) -> list[dict]:
    model = get_model(model_name)
    targets, box = SCENES[model_name]
    world = plan.targets_to_world(model, targets(np.random.default_rng(0), batch_size))
    eps = plan.minimum_energy_posture(model, world)
    batch = batch_module.Batch.build(model, eps.q, ramp_steps=steps // 2)
    far = SolidBox((10.0, 10.0, 10.0), box.half_extents)
    launch, times = sim.launch, []

    def timed_launch(kernel, dim, inputs, device):
        start = time.thread_time()
        launch(kernel, dim, inputs, device)
        if "simulate" in kernel.key:
            times.append(time.thread_time() - start)

    sim.launch = timed_launch
    rows = []
    for name, boxes in (("no boxes", None), ("box far away", [far]), ("pressing on box", [box])):
        run = dict(scene=Scene(boxes=boxes), record_every=steps, dt=5e-4)
        batch_module.simulate(batch, duration=0.005, **run)  # compile and warm up
        times.clear()
        for _ in range(repeats):
            traj = batch_module.simulate(batch, duration=steps * 5e-4, **run)
        seconds = statistics.median(times)
        touching = 0 if boxes is None else int((np.nan_to_num(traj.box_force[:, -1]) > 0).sum())
        rows.append({"model": model_name, "case": name, "batch": batch_size, "steps": steps,
                     "instances_touching_at_end": touching, "cpu_seconds": seconds,
                     "instance_steps_per_cpu_s": batch_size * steps / seconds})
    sim.launch = launch
    return rows


if __name__ == "__main__":
    args = sys.argv[1:]
    for row in main(args[0], int(args[1]), int(args[2]), *(int(a) for a in args[3:4])):
        print(json.dumps(row), flush=True)
