"""Compile and time the kernels on a CUDA device, step by step (run on the GPU machine)."""
import sys
import time


t0 = time.time()


def say(msg):
    print(f"[{time.time() - t0:7.1f} s] {msg}", flush=True)


from warp_ep import plan  # noqa: E402
from warp_ep.batch import Batch, simulate  # noqa: E402
from warp_ep.models import get_model  # noqa: E402

device = sys.argv[1] if len(sys.argv) > 1 else "cuda"
arm = get_model("arm3")
say("import done")
for precision in ("float32", "float64"):
    em = plan.minimum_energy_posture(arm, [[0.45, -0.2]], device=device, precision=precision)
    say(f"planning {precision} compiled, residual {em.residual[0]:.2e}")
    b = Batch.build(arm, em.q)
    for integ in ("euler", "rk4"):
        simulate(b, duration=0.01, device=device, precision=precision, integrator=integ)
        say(f"simulate {precision} {integ} compiled")
say("all compiled")
