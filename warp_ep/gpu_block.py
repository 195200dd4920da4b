"""Experimental: one block per instance (one lane per body, scratch in shared memory).

:func:`simulate_block` runs the kernel of ``kernels/block_step.py`` on a :class:`Batch` and
returns the final state; it exists to answer issue 7's GPU question (thread-per-instance with
global scratch versus block-per-instance with shared scratch, see docs/performance.md), so it
covers only what ``warp-ep bench --model humanoid`` exercises and refuses everything else with
an :class:`InputError`: a fixed-base tree whose spring ``b`` joins body ``parent(b)`` (or the
world) to body ``b``, muscle springs, no ground, semi-implicit Euler, the default (non-gait)
EP schedule.

On CUDA each block has ``block_dim`` lanes (the smallest multiple of 32 that holds one lane per
body). On the CPU Warp runs a block's lanes as cooperative fibers when
``warp.config.enable_cpu_blocks`` is on; :func:`simulate_block` switches it on for its own
launch only, so CPU runs (tests, CI) execute the same kernel source, slowly.
"""

from __future__ import annotations

from contextlib import contextmanager
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from . import simulator as sim
from .batch import DIVERGED, RUNNING, SETTLED, Batch, rest_lengths
from .errors import InputError
from .models import Model


@dataclass
class BlockResult:
    """Final state of every instance after ``steps`` steps (N instances, n dofs, E EPs)."""

    q: np.ndarray  # (N, n)
    qd: np.ndarray  # (N, n)
    status: np.ndarray  # (N,) int8, as Trajectory.status
    ep_index: np.ndarray  # (N,) the EP in force at the end
    ep_start_step: np.ndarray  # (N, E) step at which each EP was set, -1 if never
    steps: int


def tree_levels(parent) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per body its depth in the tree (0 for a root), and the children of every body as CSR
    (``child_start`` (n + 1,), ``child_list``), each body's children highest-numbered first,
    the order in which the thread kernel's leaves-to-root pass sums them."""
    parent = np.asarray(parent, dtype=np.int64)
    n = len(parent)
    if np.any(parent >= np.arange(n)):
        raise InputError("model.parent", parent.tolist(),
                         "bodies must be numbered parents first (parent[b] < b)")
    depth = np.zeros(n, dtype=np.int32)
    for b, p in enumerate(parent):
        depth[b] = 0 if p < 0 else depth[p] + 1
    children = [sorted(np.flatnonzero(parent == b).tolist(), reverse=True) for b in range(n)]
    child_start = np.zeros(n + 1, dtype=np.int32)
    child_start[1:] = np.cumsum([len(c) for c in children])
    child_list = np.array([c for cs in children for c in cs] or [0], dtype=np.int32)
    return depth, child_start, child_list


def check_block_model(model: Model) -> None:
    """Raise :class:`InputError` unless the block kernel can run ``model`` (see module doc)."""
    n = model.n_dof
    if model.meta.get("base") == "planar":
        raise InputError("model", model.name, "the block kernel covers fixed-base models only")
    if model.n_springs != n:
        raise InputError("model.n_springs", model.n_springs,
                         f"the block kernel needs one spring per body ({n})")
    if not np.array_equal(model.spring_body_b, np.arange(n)):
        raise InputError("model.spring_body_b", np.asarray(model.spring_body_b).tolist(),
                         "the block kernel needs spring b to end on body b")
    if not np.array_equal(model.spring_body_a, model.parent):
        raise InputError("model.spring_body_a", np.asarray(model.spring_body_a).tolist(),
                         "the block kernel needs spring b to start on the parent of body b")
    if n > 1024:
        raise InputError("model.n_dof", n, "more bodies than lanes in a block (1024)")


def default_block_dim(n_bodies: int) -> int:
    """The smallest whole number of warps (32 lanes) that gives every body a lane."""
    return 32 * ((n_bodies + 31) // 32)


@lru_cache(maxsize=None)
def block_kernels(precision: str, n_bodies: int, block_dim: int, min_blocks: int = 0):
    K = sim.kernels(precision)
    from warp_ep.kernels.block_step import make_block_step

    return make_block_step(K.types, K.spatial, K.structs, n_bodies, block_dim, min_blocks)


KERNELS = ("block", "warp")


@lru_cache(maxsize=None)
def warp_kernels(precision: str, n_bodies: int, min_blocks: int = 0):
    K = sim.kernels(precision)
    from warp_ep.kernels.warp_step import make_warp_step

    B = block_kernels(precision, n_bodies, default_block_dim(n_bodies))
    return make_warp_step(K.types, K.spatial, K.structs, B, n_bodies, min_blocks)


@contextmanager
def _cpu_blocks(device: str):
    """On the CPU, run a block's lanes as fibers (warp.config.enable_cpu_blocks) for one launch."""
    wp = sim.warp()
    previous = wp.config.enable_cpu_blocks
    if device == "cpu":
        wp.config.enable_cpu_blocks = True
    try:
        yield
    finally:
        wp.config.enable_cpu_blocks = previous


def simulate_block(batch: Batch, *, duration: float = 1.0, dt: float = 1e-3,
                   device: str = "cuda", precision: str = "float32", max_speed: float = 1e3,
                   settle_speed: float = 1e-2, block_dim: int | None = None,
                   min_blocks: int = 0, kernel: str = "block", integrator: str = "euler",
                   ground=None) -> BlockResult:
    """Integrate every instance of ``batch`` for ``duration`` s with the block kernel; the
    physics, EP ramp (Eq. 8), switching and divergence rules are those of
    :func:`warp_ep.batch.simulate` (semi-implicit Euler). ``min_blocks``: see
    :func:`warp_ep.kernels.block_step.make_block_step` (CUDA only; 0 = the compiler's
    choice). ``kernel``: "block" (kernels/block_step.py: a lane per body, its state in
    registers) or "warp" (kernels/warp_step.py: one warp per instance, lanes loop over the
    bodies, all per-body state in shared memory; block_dim does not apply)."""
    from .batch import _check_run_options

    _check_run_options(duration, dt, integrator, 1, device, precision, 1, max_speed)
    model = batch.model
    check_block_model(model)
    if integrator != "euler":
        raise InputError("integrator", integrator, "the block kernel has semi-implicit Euler only")
    if ground is not None:
        raise InputError("ground", ground, "the block kernel has no contact")
    if batch.spring_mode != "muscle":
        raise InputError("spring_mode", batch.spring_mode, "the block kernel has muscle springs only")
    if kernel not in KERNELS:
        raise InputError("kernel", kernel, f"must be one of {list(KERNELS)}")
    gait = batch.gait_arrays()
    if batch.gait is not None or (gait["ep_hold_steps"] != 0).any() \
            or (gait["cycle_start"] >= 0).any() or (gait["push_contact"] >= 0).any():
        raise InputError("batch", "gait schedule",
                         "the block kernel has the plain EP schedule only (no holds, cycles, "
                         "pushes or gait rule)")
    n = model.n_dof
    block_dim = default_block_dim(n) if block_dim is None else int(block_dim)
    if block_dim < n or block_dim % 32 or block_dim > 1024:
        raise InputError("block_dim", block_dim,
                         f"must be a multiple of 32 in [{default_block_dim(n)}, 1024]")

    if not (isinstance(min_blocks, (int, np.integer)) and 0 <= min_blocks <= 32):
        raise InputError("min_blocks", min_blocks, "must be an integer in [0, 32]")
    wp, K = sim.warp(), sim.kernels(precision)
    B = block_kernels(precision, n, block_dim, int(min_blocks))
    T = K.types
    N, E, S = len(batch), batch.ep_q.shape[1], model.n_springs
    steps = int(round(duration / dt))
    ep_rest = rest_lengths(model, batch.ep_q.reshape(N * E, n),
                           np.repeat(batch.stiffness, E, axis=0), mode=batch.rest_mode,
                           device=device, precision=precision).reshape(N, E, S)
    rest0 = rest_lengths(model, batch.q_initial, batch.stiffness, mode=batch.rest_mode,
                         device=device, precision=precision)

    def arr(values, dtype=T.scalar):  # instance-major: a block reads one instance's row
        return sim.to_device(values, dtype, device)

    tree = B.Tree()
    depth, child_start, child_list = tree_levels(model.parent)
    tree.depth = arr(depth, wp.int32)
    tree.n_levels = int(depth.max()) + 1
    tree.child_start = arr(child_start, wp.int32)
    tree.child_list = arr(child_list, wp.int32)
    m = sim.upload_model(model, device, precision)  # shared by all instances, no layout

    p = B.BlockParams()
    p.stiffness, p.damping = arr(batch.stiffness), arr(batch.damping)
    p.ep_rest, p.ep_q = arr(ep_rest), arr(batch.ep_q)
    p.ramp_steps = arr(batch.ramp_steps, wp.int32)
    p.n_eps = arr(batch.n_eps, wp.int32)
    p.switch_tol = arr(batch.switch_tol)
    p.dt, p.max_speed = T.scalar(dt), T.scalar(max_speed)

    x = B.BlockState()
    x.q, x.qd = arr(batch.q_initial), arr(batch.qd_initial)
    x.rest, x.ramp_from = arr(rest0), arr(rest0)
    x.ep_index = wp.zeros(N, dtype=wp.int32, device=device)
    x.ramp_step = wp.zeros(N, dtype=wp.int32, device=device)
    start = np.full((N, E), -1, dtype=np.int32)
    start[:, 0] = 0
    x.ep_start_step = arr(start, wp.int32)
    x.step = wp.zeros(N, dtype=wp.int32, device=device)
    x.status = wp.zeros(N, dtype=wp.int32, device=device)

    launched, lanes = B.simulate_block, block_dim
    if kernel == "warp":
        W = warp_kernels(precision, n, int(min_blocks))
        launched, lanes = W.simulate_warp, W.block_dim
    with _cpu_blocks(device):
        wp.launch_tiled(launched, dim=[N], inputs=[m, tree, p, x, steps], block_dim=lanes,
                        device=device)
    status = x.status.numpy().astype(np.int8)
    qd = x.qd.numpy()
    ramp_done = (x.ep_index.numpy() == batch.n_eps - 1) & \
        (x.ramp_step.numpy() >= batch.ramp_steps[np.arange(N), batch.n_eps - 1])
    settled = (status == RUNNING) & ramp_done & (np.abs(qd).max(axis=1) < settle_speed)
    status[settled] = SETTLED
    return BlockResult(q=x.q.numpy(), qd=qd, status=status, ep_index=x.ep_index.numpy(),
                       ep_start_step=x.ep_start_step.numpy(), steps=steps)


__all__ = ["simulate_block", "BlockResult", "check_block_model", "tree_levels",
           "default_block_dim", "DIVERGED"]
