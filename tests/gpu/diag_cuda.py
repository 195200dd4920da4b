"""Diagnostics for CPU/GPU disagreements (prints, no asserts)."""
import sys
import numpy as np
sys.path.insert(0, "tests")
from test_batch import random_batch
from warp_ep.batch import simulate
from warp_ep.walk import run_walk

batch = random_batch(2048, seed=9)
cpu = simulate(batch, duration=1.0, record_every=50, device="cpu")
gpu = simulate(batch, duration=1.0, record_every=50, device="cuda")
ref = simulate(batch, duration=1.0, record_every=50, device="cpu", precision="float64")
print("diverged cpu/gpu", (cpu.status == 2).sum(), (gpu.status == 2).sum(),
      "mismatch", (np.logical_xor(cpu.status == 2, gpu.status == 2)).sum())
f32 = np.nan_to_num(np.abs(cpu.q - ref.q), nan=np.inf).max(axis=(1, 2))
well = f32 < 1e-3
gap = np.nan_to_num(np.abs(cpu.q - gpu.q), nan=np.inf).max(axis=(1, 2))
print("well frac", well.mean(), "gap(well) max", gap[well].max(), "median all", np.median(gap))
print("worst well instances", np.argsort(-np.where(well, gap, 0))[:5], np.sort(gap[well])[-5:])
kw = dict(duration=1.0, dt=5e-4, record_every=20, precision="float64")
c = run_walk({"speed0": [0.9, 1.0, 1.1]}, device="cpu", **kw).trajectory
g = run_walk({"speed0": [0.9, 1.0, 1.1]}, device="cuda", **kw).trajectory
d = np.abs(c.q - g.q).max(axis=2)
print("walk diff per frame (inst 0):", np.array2string(d[0, :40], precision=1))
first = [int(np.argmax(d[i] > 1e-9)) for i in range(3)]
print("first frame > 1e-9:", first, "contact forces cpu/gpu at it:",
      c.contact_force[0, first[0]], g.contact_force[0, first[0]])
