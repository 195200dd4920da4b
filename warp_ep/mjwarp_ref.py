"""MuJoCo Warp on the project's own exported MJCF: the GPU side of ``warp-ep bench --vs-mujoco``.

The model is exported exactly as for ``mujoco.rollout`` (:func:`warp_ep.mujoco_ref.load`: the
same dt, integrator, springs at their default K, B and rest lengths, the floor and contact
spheres when ``ground``), moved to the device with ``mujoco_warp.put_model`` / ``put_data`` for
``batch`` worlds, and each world starts from ``q_initial`` with the same small perturbations as
the rollout benchmark. As in MuJoCo Warp's own ``mjwarp-testspeed``, one ``mjw.step`` is captured
in a CUDA graph and the graph is launched once per step; capture (JIT) and a warm-up are not
timed. On the CPU (no graphs) the steps are plain calls: that path exists for tests only.

``mujoco-warp`` is an optional dependency (``pip install -e ".[mjwarp]"``).
"""

from __future__ import annotations

import statistics
import time

import numpy as np

from .errors import InputError
from .models import Model
from .mujoco_ref import dof_addresses, initial_states, load


def _mujoco_warp():
    try:
        import mujoco_warp
    except ImportError as exc:  # pragma: no cover - depends on the environment
        raise InputError("vs_mujoco", "mujoco_warp",
                         "needs the optional package mujoco-warp "
                         "(pip install -e '.[mjwarp]')") from exc
    return mujoco_warp


def make_worlds(model: Model, batch: int, *, dt: float = 1e-3, integrator: str = "Euler",
                ground: bool = False, seed: int = 0, device: str = "cuda"):
    """``(mjw_model, mjw_data, mj_model)`` with ``batch`` worlds on ``device``."""
    import warp as wp

    mjw = _mujoco_warp()
    if not (isinstance(batch, (int, np.integer)) and batch >= 1):
        raise InputError("batch", batch, "must be an integer >= 1")
    mj_model, mj_data, qidx = load(model, dt=dt, integrator=integrator, ground=ground)
    didx = dof_addresses(mj_model, model)
    q0, qd0 = initial_states(model, batch, seed=seed)
    qpos = np.tile(np.asarray(mj_data.qpos, dtype=np.float32), (batch, 1))
    qvel = np.zeros((batch, mj_model.nv), dtype=np.float32)
    qpos[:, qidx] = q0
    qvel[:, didx] = qd0
    with wp.ScopedDevice(device):
        m = mjw.put_model(mj_model)
        d = mjw.put_data(mj_model, mj_data, nworld=int(batch))
        d.qpos.assign(wp.array(qpos, dtype=d.qpos.dtype))
        d.qvel.assign(wp.array(qvel, dtype=d.qvel.dtype))
    return m, d, mj_model


def joint_positions(model: Model, mj_model, d) -> np.ndarray:
    """The worlds' joint angles in warp_ep's DOF order, ``(batch, n_dof)``."""
    from .mujoco_ref import qpos_addresses

    return d.qpos.numpy()[:, qpos_addresses(mj_model, model)]


def mjwarp_benchmark(model: Model, batch: int, steps: int, *, dt: float = 1e-3,
                     integrator: str = "Euler", ground: bool = False, repeats: int = 3,
                     seed: int = 0, device: str = "cuda") -> float:
    """Instance-steps per second of MuJoCo Warp: ``batch * steps / median(wall time)``."""
    import warp as wp

    mjw = _mujoco_warp()
    if not (isinstance(steps, (int, np.integer)) and steps >= 1):
        raise InputError("steps", steps, "must be an integer >= 1")
    m, d, _ = make_worlds(model, batch, dt=dt, integrator=integrator, ground=ground, seed=seed,
                          device=device)
    with wp.ScopedDevice(device):
        use_graph = wp.get_device(device).is_cuda
        mjw.step(m, d)  # compile every kernel before capture
        if use_graph:
            with wp.ScopedCapture() as capture:
                mjw.step(m, d)

            def one_step():
                wp.capture_launch(capture.graph)
        else:
            def one_step():
                mjw.step(m, d)
        for _ in range(min(steps, 10)):  # warm-up
            one_step()
        wp.synchronize_device(device)
        times = []
        for _ in range(repeats):
            t0 = time.perf_counter()
            for _ in range(steps):
                one_step()
            wp.synchronize_device(device)
            times.append(time.perf_counter() - t0)
    return batch * steps / statistics.median(times)


__all__ = ["make_worlds", "joint_positions", "mjwarp_benchmark"]
