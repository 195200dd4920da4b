"""``warp-ep bench``: instance-steps per second of the simulator, optionally beside MuJoCo.

Each case simulates ``batch`` instances of a model for ``steps`` steps (springs ramping to random
EPs, no recording but the final frame), after a warm-up run that excludes kernel compilation;
the figure is the median of ``repeats`` runs. ``workers > 1`` (CPU) uses a persistent process
pool (every worker warmed up by its initializer), each worker holding a contiguous slice of the
batch; a run's time is the slowest worker's ``simulate`` call, so that, as with one process,
building the model and the batch is not timed (``pool_seconds``: the whole hand-off, for
reference; it includes building the model in every worker, about 0.26 s for the humanoid).
With ``vs_mujoco`` the same model, exported to MJCF, runs in ``mujoco.rollout`` (CPU) with
``nthread = workers``, or in MuJoCo Warp with CUDA-graph capture on a CUDA device
(:mod:`warp_ep.mjwarp_ref`), at the same dt, steps, batch and integrator (our semi-implicit Euler
against MuJoCo's semi-implicit "Euler", RK4 against RK4, our "eulerdamp" against MuJoCo's
"implicitfast", which solves the same (M + h B J^T J) qacc = f: MuJoCo's Euler makes tendon
damping not implicit, tests/test_mujoco_parity.py), in the same process run. MuJoCo's
rollout records the state of every step; warp_ep records only the final frame here.
The result names the engine's configuration that ran (``kernel``: ``lanes8`` for 8 instances
per thread in SIMD lanes, ``lanes1`` for one per thread). Besides the whole call, ``kernel_seconds`` times only the time-stepping
launches (device synchronised before and after each), so that ``kernel_instance_steps_per_s``
separates the kernel's rate from the set-up (rest lengths, uploads, read-back, energy of the
recorded frames), which dominates short GPU runs. With ``vs_mujoco``, ``ratio`` sets the whole
call against MuJoCo and ``kernel_ratio`` the time-stepping launches, the like-for-like figure:
MuJoCo's rate times its steps alone (rollout's or MuJoCo Warp's set-up is not in its timed loop).
"""

from __future__ import annotations

import json
import multiprocessing
import statistics
import time
from concurrent.futures import ProcessPoolExecutor
from contextlib import contextmanager

import numpy as np

from . import simulator as sim
from .batch import Batch, simulate
from .models import get_model
from .scene import Ground, Scene
from .simd import default_width

#: the engine's integrator -> MuJoCo's with the same update (module docstring)
MUJOCO_INTEGRATORS = {"euler": "Euler", "rk4": "RK4", "eulerdamp": "implicitfast"}


def bench_batch(model, batch: int, seed: int = 0) -> Batch:
    rng = np.random.default_rng(seed)
    ep = rng.uniform(model.joint_lower, model.joint_upper, size=(batch, model.n_dof))
    ep = model.q_initial + 0.5 * (ep - model.q_initial)
    return Batch.build(model, ep, ramp_steps=200)


def bench_scene(model) -> Scene:
    """Floating-base models run with ground contact (their contact spheres on the floor);
    the others in free space."""
    return Scene(ground=Ground()) if model.meta.get("base") == "planar" else Scene()


def _timed_run(args) -> tuple[float, float]:
    """(seconds of the whole simulate call, seconds of its time-stepping launches)."""
    model_name, batch_slice, steps, dt, precision, integrator, device = args
    model = get_model(model_name)
    batch = bench_batch(model, batch_slice[1] - batch_slice[0], seed=batch_slice[0])
    with _kernel_timer(device) as kernel_times:
        t0 = time.perf_counter()
        simulate(batch, bench_scene(model), duration=steps * dt, dt=dt, record_every=steps,
                 precision=precision, integrator=integrator, device=device)
        seconds = time.perf_counter() - t0
    return seconds, sum(kernel_times)


@contextmanager
def _kernel_timer(device: str):
    """Collects the wall time of every ``simulate`` kernel launch (the engine's time step) made
    through simulator.launch inside the block; the device is synchronised around each."""
    wp = sim.warp()
    launch, times = sim.launch, []

    def timed_launch(kernel, dim, inputs, launch_device):
        if not kernel.key.endswith("__simulate"):
            return launch(kernel, dim, inputs, launch_device)
        wp.synchronize_device(launch_device)
        t0 = time.perf_counter()
        launch(kernel, dim, inputs, launch_device)
        wp.synchronize_device(launch_device)
        times.append(time.perf_counter() - t0)

    sim.launch = timed_launch
    try:
        yield times
    finally:
        sim.launch = launch


def bench_case(model_name: str = "arm3", batch: int = 1024, steps: int = 1000, *,
               device: str = "cpu", workers: int = 1, precision: str = "float32",
               integrator: str = "euler", dt: float = 1e-3, repeats: int = 3,
               vs_mujoco: bool = False) -> dict:
    """One benchmark case as a JSON-ready dict."""
    model = get_model(model_name)
    kernel = f"lanes{default_width(device, precision)}"
    if workers > 1 and device == "cpu":
        bounds = np.linspace(0, batch, workers + 1).astype(int)
        jobs = [(model_name, (int(bounds[k]), int(bounds[k + 1])), steps, dt, precision,
                 integrator, device) for k in range(workers)]
        ctx = multiprocessing.get_context("spawn")
        warm_up = (model_name, (0, 8), 10, dt, precision, integrator, device)
        with ProcessPoolExecutor(max_workers=workers, mp_context=ctx, initializer=_timed_run,
                                 initargs=(warm_up,)) as pool:  # every worker compiles / loads
            times, pool_times = [], []
            for _ in range(repeats):
                t0 = time.perf_counter()
                runs = list(pool.map(_timed_run, jobs))  # the workers run at once
                times.append(tuple(max(column) for column in zip(*runs)))  # the slowest
                pool_times.append(time.perf_counter() - t0)
    else:
        job = (model_name, (0, batch), steps, dt, precision, integrator, device)
        _timed_run((*job[:2], 10, *job[3:]))  # compile and warm up
        times = [_timed_run(job) for _ in range(repeats)]
    elapsed = statistics.median(t[0] for t in times)
    kernel_elapsed = statistics.median(t[1] for t in times)
    result = {"model": model_name, "device": device, "batch": batch, "steps": steps,
              "contacts": bench_scene(model).ground is not None,
              "workers": workers, "precision": precision, "integrator": integrator,
              "kernel": kernel, "dt": dt,
              "seconds": elapsed, "instance_steps_per_s": batch * steps / elapsed,
              "kernel_seconds": kernel_elapsed,
              "kernel_instance_steps_per_s": batch * steps / kernel_elapsed}
    if workers > 1 and device == "cpu":
        result["pool_seconds"] = statistics.median(pool_times)
    if vs_mujoco:
        mj_integrator = MUJOCO_INTEGRATORS[integrator]
        # with contacts, MuJoCo gets the same floor and contact spheres (its own contact model)
        if device.startswith("cuda"):
            from .mjwarp_ref import mjwarp_benchmark

            engine = "mujoco_warp"
            rate = mjwarp_benchmark(model, batch, steps, dt=dt, integrator=mj_integrator,
                                    ground=result["contacts"], repeats=repeats, device=device)
        else:
            from .mujoco_ref import rollout_benchmark

            engine = "rollout"
            rate = rollout_benchmark(model, batch, steps, workers, dt=dt,
                                     integrator=mj_integrator, ground=result["contacts"])
        result.update({"mujoco_engine": engine, "mujoco_integrator": mj_integrator,
                       "mujoco_instance_steps_per_s": rate,
                       "ratio": result["instance_steps_per_s"] / rate,
                       # like for like with MuJoCo's figure, which times only its steps
                       # (its model and state set-up are outside the timed loop)
                       "kernel_ratio": result["kernel_instance_steps_per_s"] / rate})
    return result


def run_bench(models, batches, steps, *, device, workers, precision, integrator, vs_mujoco,
              repeats, echo=print) -> list[dict]:
    results = []
    for model_name in models:
        for batch in batches:
            for w in workers:
                res = bench_case(model_name, batch, steps, device=device, workers=w,
                                 precision=precision, integrator=integrator, repeats=repeats,
                                 vs_mujoco=vs_mujoco)
                echo(json.dumps(res))
                results.append(res)
    return results
