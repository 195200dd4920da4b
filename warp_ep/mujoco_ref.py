"""MuJoCo as a reference simulator and CPU baseline for warp_ep (optional: needs ``mujoco``).

The model is exported by :func:`warp_ep.models.mjcf.to_mjcf`; see that module for the mapping.
MuJoCo numbers its bodies depth-first, which can differ from warp_ep's order, so every array
here is converted through the joint names: ``qpos_index[i]`` is MuJoCo's qpos address of warp_ep
dof ``i`` (and, the joints all being 1-DOF hinges/slides, also its qvel/dof address).

* :func:`load` - compile a model, return ``(mj_model, mj_data, qpos_index)``.
* :func:`simulate` - a batch of instances with the paper's rest-length ramp (Eq. 8), one
  instance at a time with ``mj_step`` (slow, exact reference).
* :func:`rollout_states` / :func:`rollout_benchmark` - ``mujoco.rollout`` over a batch with a
  thread pool, the multithreaded CPU baseline.
"""

from __future__ import annotations

import time

import numpy as np

from .errors import InputError
from .models.mjcf import to_mjcf
from .models.model import Model


def _mujoco():
    try:
        import mujoco
    except ImportError as exc:  # pragma: no cover - depends on the environment
        raise ImportError(
            "warp_ep.mujoco_ref needs the optional 'mujoco' package (>= 3.2); install it with "
            "`pip install 'warp-ep[dev]'` or `pip install mujoco`") from exc
    return mujoco


# ---- name-based index maps ----------------------------------------------------------------
def qpos_addresses(mj_model, model: Model) -> np.ndarray:
    """MuJoCo qpos address of every warp_ep dof (looked up by joint name)."""
    mujoco = _mujoco()
    out = np.empty(model.n_dof, dtype=np.int64)
    for i, name in enumerate(model.body_names):
        j = mujoco.mj_name2id(mj_model, mujoco.mjtObj.mjOBJ_JOINT, name)
        if j < 0:
            raise KeyError(f"MuJoCo model has no joint named {name!r}")
        out[i] = mj_model.jnt_qposadr[j]
    return out


def dof_addresses(mj_model, model: Model) -> np.ndarray:
    """MuJoCo qvel (dof) address of every warp_ep dof (looked up by joint name)."""
    mujoco = _mujoco()
    return np.array([mj_model.jnt_dofadr[mujoco.mj_name2id(mj_model, mujoco.mjtObj.mjOBJ_JOINT,
                                                           name)]
                     for name in model.body_names], dtype=np.int64)


def tendon_ids(mj_model, model: Model) -> np.ndarray:
    """MuJoCo tendon id of every warp_ep spring (looked up by spring name)."""
    mujoco = _mujoco()
    ids = np.array([mujoco.mj_name2id(mj_model, mujoco.mjtObj.mjOBJ_TENDON, name)
                    for name in model.spring_names], dtype=np.int64)
    if np.any(ids < 0):
        raise KeyError(f"MuJoCo model lacks some tendons of {list(model.spring_names)}")
    return ids


def body_ids(mj_model, model: Model) -> np.ndarray:
    """MuJoCo body id of every warp_ep body (looked up by name)."""
    mujoco = _mujoco()
    return np.array([mujoco.mj_name2id(mj_model, mujoco.mjtObj.mjOBJ_BODY, name)
                     for name in model.body_names], dtype=np.int64)


def tendon_jacobian(mj_model, mj_data) -> np.ndarray:
    """Dense (ntendon, nv) tendon Jacobian ``d ten_length / d qpos`` after ``mj_forward``.

    MuJoCo 4 stores ``ten_J`` sparse (``ten_J_rownnz/rowadr/colind`` in the model); MuJoCo 3
    stored it dense."""
    mujoco = _mujoco()
    nt, nv = mj_model.ntendon, mj_model.nv
    if mj_data.ten_J.size == nt * nv and not hasattr(mj_model, "ten_J_rownnz"):
        return np.array(mj_data.ten_J, dtype=float).reshape(nt, nv)
    dense = np.zeros((nt, nv))
    if nt:
        mujoco.mju_sparse2dense(dense, mj_data.ten_J, mj_model.ten_J_rownnz,
                                mj_model.ten_J_rowadr, mj_model.ten_J_colind)
    return dense


def load(model: Model, **kw):
    """Export ``model`` (``kw`` go to :func:`~warp_ep.models.mjcf.to_mjcf`) and compile it.

    Returns ``(mj_model, mj_data, qpos_index)``; ``mj_data`` is reset to the ``initial``
    keyframe (``q_initial``, zero velocity) and forwarded.
    """
    mujoco = _mujoco()
    mj_model = mujoco.MjModel.from_xml_string(to_mjcf(model, **kw))
    mj_data = mujoco.MjData(mj_model)
    qpos_index = qpos_addresses(mj_model, model)
    if not np.array_equal(qpos_index, dof_addresses(mj_model, model)):  # pragma: no cover
        raise AssertionError("qpos and dof addresses differ; the export has a non-scalar joint")
    key = mujoco.mj_name2id(mj_model, mujoco.mjtObj.mjOBJ_KEY, "initial")
    mujoco.mj_resetDataKeyframe(mj_model, mj_data, key)
    mujoco.mj_forward(mj_model, mj_data)
    return mj_model, mj_data, qpos_index


# ---- reference simulation -----------------------------------------------------------------
def _batch_array(value, shape: tuple, field: str) -> np.ndarray:
    arr = np.asarray(value, dtype=float)
    if arr.shape != shape:
        raise InputError(field, value, f"must have shape {shape}, got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise InputError(field, value, "must be finite")
    return arr


def rest_length_ramp(l_init: np.ndarray, l_ep: np.ndarray, T: int, k: int) -> np.ndarray:
    """Rest lengths applied during step k (0-based): paper Eq. 8, reaching l_ep after T steps."""
    return l_init + (l_ep - l_init) * min((k + 1) / T, 1.0)


#: MuJoCo integrators :func:`simulate` runs: "Euler" (semi-implicit), "RK4", "implicitfast"
SIMULATE_INTEGRATORS = ("Euler", "RK4", "implicitfast")


def simulate(model: Model, q0, qd0, K, B, l_init, l_ep, T_steps, *, steps: int,
             dt: float = 1e-3, integrator: str = "RK4", record_every: int = 1,
             gravity: bool = True, eulerdamp: bool = False,
             damping_on_joints: bool = False) -> dict:
    """Simulate N instances in MuJoCo, one after another, with ``mj_step``.

    q0, qd0: (N, n) initial state (warp_ep dof order); K, B, l_init, l_ep: (N, S) per-spring
    stiffness, damping, and first/last rest length; T_steps: (N,) ramp length in steps (>= 1).
    Before step k (k = 0 .. steps-1) every tendon's rest length is set to
    ``l_init + (l_ep - l_init) * min((k + 1) / T, 1)``. Frames are the initial state and the
    state after every ``record_every``-th step. Returns ``dict(t=(F,), q=(N, F, n),
    qd=(N, F, n))`` in warp_ep dof order, ``F = steps // record_every + 1``,
    ``t = frame * record_every * dt``.

    ``integrator``: "RK4"; "Euler", semi-implicit, with MuJoCo's eulerdamp flag off (the
    engine's "euler") unless ``eulerdamp``; or "implicitfast" (velocity-implicit in the
    passive damping forces, tendon damping included: M + h B J^T J).

    MuJoCo's eulerdamp (its default, ``eulerdamp=True`` here) makes only the *joint* damping
    (``dof_damping``) implicit, (M + h diag(dof_damping)) qacc = f; tendon damping stays
    explicit under Euler with the flag on or off (measured on MuJoCo 4.2: one hinge, one damped
    tendon, the same qacc either way; tests/test_mujoco_parity.py). ``damping_on_joints``
    therefore moves the springs' damping onto the joints before every step: each tendon spans
    one joint j (the builder's rule, checked), so its damping force -B J^T J qd is
    -B J_j^2 qd_j, a joint damping of B J_j^2 at the step's start posture; the tendon keeps its
    stiffness, and with ``eulerdamp`` MuJoCo integrates that damping implicitly, which is the
    engine's "eulerdamp".
    """
    mujoco = _mujoco()
    n, S = model.n_dof, model.n_springs
    q0 = np.atleast_2d(np.asarray(q0, dtype=float))
    N = q0.shape[0]
    q0 = _batch_array(q0, (N, n), "q0")
    qd0 = _batch_array(qd0, (N, n), "qd0")
    K = _batch_array(K, (N, S), "K")
    B = _batch_array(B, (N, S), "B")
    l_init = _batch_array(l_init, (N, S), "l_init")
    l_ep = _batch_array(l_ep, (N, S), "l_ep")
    if np.any(K < 0):
        raise InputError("K", K, "stiffness must be >= 0")
    if np.any(B < 0):
        raise InputError("B", B, "damping must be >= 0")
    T_arr = np.asarray(T_steps)
    if T_arr.shape != (N,) or not np.issubdtype(T_arr.dtype, np.integer) or np.any(T_arr < 1):
        raise InputError("T_steps", T_steps, f"must be {N} integers >= 1")
    if not (isinstance(steps, (int, np.integer)) and steps >= 0):
        raise InputError("steps", steps, "must be an integer >= 0")
    if not (isinstance(record_every, (int, np.integer)) and record_every >= 1):
        raise InputError("record_every", record_every, "must be an integer >= 1")
    if integrator not in SIMULATE_INTEGRATORS:
        raise InputError("integrator", integrator, f"must be one of {list(SIMULATE_INTEGRATORS)}")
    if eulerdamp and integrator != "Euler":
        raise InputError("eulerdamp", eulerdamp, 'is a flag of integrator "Euler" only')
    if damping_on_joints:
        if S and not np.array_equal(model.spring_body_a,
                                    np.asarray(model.parent)[model.spring_body_b]):
            raise InputError("damping_on_joints", True,
                             f"needs every spring of {model.name!r} to join a body to its parent")

    mj_model, mj_data, qidx = load(model, dt=dt, integrator=integrator)
    didx = dof_addresses(mj_model, model)
    tids = tendon_ids(mj_model, model)
    if integrator == "Euler" and not eulerdamp:
        # the engine's Euler treats damping explicitly: MuJoCo's implicit damping off
        mj_model.opt.disableflags |= mujoco.mjtDisableBit.mjDSBL_EULERDAMP
    spring_dof = didx[np.asarray(model.spring_dof)]  # MuJoCo's dof of each spring
    if not gravity:
        mj_model.opt.gravity[:] = 0.0

    n_frames = steps // record_every + 1
    q_out = np.empty((N, n_frames, n))
    qd_out = np.empty((N, n_frames, n))
    for b in range(N):
        mujoco.mj_resetData(mj_model, mj_data)
        mj_model.tendon_stiffness[tids] = K[b]
        mj_model.tendon_damping[tids] = 0.0 if damping_on_joints else B[b]
        mj_data.qpos[qidx] = q0[b]
        mj_data.qvel[didx] = qd0[b]
        q_out[b, 0], qd_out[b, 0] = q0[b], qd0[b]
        T, frame = int(T_arr[b]), 1
        for k in range(steps):
            mj_model.tendon_lengthspring[tids] = \
                rest_length_ramp(l_init[b], l_ep[b], T, k)[:, None]
            if damping_on_joints:
                _damping_onto_joints(mj_model, mj_data, tids, spring_dof, B[b])
            mujoco.mj_step(mj_model, mj_data)
            if (k + 1) % record_every == 0:
                q_out[b, frame] = mj_data.qpos[qidx]
                qd_out[b, frame] = mj_data.qvel[didx]
                frame += 1
    t = np.arange(n_frames) * record_every * dt
    return {"t": t, "q": q_out, "qd": qd_out}


def _damping_onto_joints(mj_model, mj_data, tids, spring_dof, B) -> None:
    """dof_damping = sum of B_k J_k^2 over the springs k on each dof, J_k = d l_k / d q at the
    current posture (simulate's ``damping_on_joints``)."""
    mujoco = _mujoco()
    mujoco.mj_fwdPosition(mj_model, mj_data)  # the tendon Jacobian at this qpos
    J = tendon_jacobian(mj_model, mj_data)[tids, spring_dof]
    mj_model.dof_damping[:] = 0.0
    np.add.at(mj_model.dof_damping, spring_dof, B * J ** 2)


# ---- mujoco.rollout: batched, multithreaded ------------------------------------------------
def initial_states(model: Model, n: int, seed: int = 0, q_sigma: float = 0.02,
                   qd_sigma: float = 0.1) -> tuple[np.ndarray, np.ndarray]:
    """``n`` postures ``q_initial + N(0, q_sigma)`` (clipped to the joint limits) and
    velocities ``N(0, qd_sigma)``, seeded."""
    rng = np.random.default_rng(seed)
    q = model.q_initial + rng.normal(0.0, q_sigma, (n, model.n_dof))
    q = np.clip(q, model.joint_lower, model.joint_upper)
    qd = rng.normal(0.0, qd_sigma, (n, model.n_dof))
    return q, qd


def _full_states(mj_model, mj_data, qidx, didx, q0, qd0) -> np.ndarray:
    mujoco = _mujoco()
    spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
    out = np.empty((q0.shape[0], mujoco.mj_stateSize(mj_model, spec)))
    for b in range(q0.shape[0]):
        mujoco.mj_resetData(mj_model, mj_data)
        mj_data.qpos[qidx] = q0[b]
        mj_data.qvel[didx] = qd0[b]
        mujoco.mj_getState(mj_model, mj_data, out[b], spec)
    return out


def _check_rollout_args(nthread, steps) -> None:
    if not (isinstance(nthread, (int, np.integer)) and nthread >= 1):
        raise InputError("nthread", nthread, "must be an integer >= 1")
    if not (isinstance(steps, (int, np.integer)) and steps >= 1):
        raise InputError("steps", steps, "must be an integer >= 1")


def rollout_states(model: Model, q0, qd0, steps: int, *, nthread: int = 1,
                   dt: float = 1e-3, integrator: str = "RK4",
                   ground: bool = False) -> tuple[np.ndarray, np.ndarray]:
    """Roll a batch out with ``mujoco.rollout`` (default springs, no ramp; ``ground`` adds
    the floor and contact spheres).

    Returns ``(q, qd)`` of shape (N, steps, n) in warp_ep dof order: the states after steps
    1 .. steps. The same call as :func:`rollout_benchmark`, for checking it.
    """
    mujoco = _mujoco()
    from mujoco import rollout
    _check_rollout_args(nthread, steps)
    mj_model, mj_data, qidx = load(model, dt=dt, integrator=integrator, ground=ground)
    didx = dof_addresses(mj_model, model)
    q0 = np.atleast_2d(np.asarray(q0, dtype=float))
    q0 = _batch_array(q0, (q0.shape[0], model.n_dof), "q0")
    qd0 = _batch_array(qd0, q0.shape, "qd0")
    init = _full_states(mj_model, mj_data, qidx, didx, q0, qd0)
    datas = [mujoco.MjData(mj_model) for _ in range(nthread)]
    with rollout.Rollout(nthread=nthread if nthread > 1 else 0) as pool:
        state, _ = pool.rollout(mj_model, datas, init, nstep=steps)
    # mjSTATE_FULLPHYSICS layout: time, qpos, qvel, ...
    nq = mj_model.nq
    return state[:, :, 1 + qidx], state[:, :, 1 + nq + didx]


def rollout_benchmark(model: Model, batch: int, steps: int, nthread: int,
                      dt: float = 1e-3, *, repeats: int = 3, seed: int = 0,
                      integrator: str = "RK4", ground: bool = False) -> float:
    """Instance-steps per second of ``mujoco.rollout`` on ``batch`` instances of ``model``.

    One MjData per thread (``nthread`` = 1 runs on the calling thread), ``integrator`` ("RK4" or
    MuJoCo's semi-implicit "Euler") at ``dt``, springs
    at their default K, B and rest lengths (no ramp), initial states from ``q_initial`` with
    small random perturbations (:func:`initial_states`). A short warm-up (thread pool, caches)
    is excluded and the output buffer is preallocated and touched beforehand; the result is
    ``batch * steps / median(wall time of `repeats` rollouts)``.
    """
    mujoco = _mujoco()
    from mujoco import rollout
    _check_rollout_args(nthread, steps)
    if not (isinstance(batch, (int, np.integer)) and batch >= 1):
        raise InputError("batch", batch, "must be an integer >= 1")
    mj_model, mj_data, qidx = load(model, dt=dt, integrator=integrator, ground=ground)
    didx = dof_addresses(mj_model, model)
    q0, qd0 = initial_states(model, batch, seed=seed)
    init = _full_states(mj_model, mj_data, qidx, didx, q0, qd0)
    datas = [mujoco.MjData(mj_model) for _ in range(nthread)]
    state = np.empty((batch, steps, init.shape[1]))
    state.fill(0.0)  # fault the pages in before timing
    sensordata = np.empty((batch, steps, 0))
    warm_state = np.empty((batch, min(steps, 10), init.shape[1]))
    times = []
    with rollout.Rollout(nthread=nthread if nthread > 1 else 0) as pool:
        pool.rollout(mj_model, datas, init, nstep=warm_state.shape[1], state=warm_state,
                     sensordata=np.empty((batch, warm_state.shape[1], 0)))
        for _ in range(repeats):
            t0 = time.perf_counter()
            pool.rollout(mj_model, datas, init, nstep=steps, state=state,
                         sensordata=sensordata)
            times.append(time.perf_counter() - t0)
    return batch * steps / float(np.median(times))


__all__ = ["load", "simulate", "rollout_states", "rollout_benchmark", "initial_states",
           "qpos_addresses", "dof_addresses", "tendon_ids", "body_ids", "tendon_jacobian",
           "rest_length_ramp"]
