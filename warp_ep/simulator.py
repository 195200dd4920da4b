"""Host glue between NumPy and the Warp kernels: devices, uploads, struct allocation.

Nothing here knows about tasks; :mod:`warp_ep.batch` and :mod:`warp_ep.plan` call these.
"""

from __future__ import annotations

from contextlib import contextmanager
from functools import lru_cache

import numpy as np

from .errors import InputError
from .models import Model

PRECISIONS = ("float32", "float64")

#: whether Warp prints its start-up banner and a line per module loaded, "(cached)" or
#: "(compiled)" (warnings and errors show either way); off, because a batch run loads a dozen
#: modules. Set by :func:`set_warp_verbose` (``warp-ep --verbose``), e.g. to see whether a GPU
#: run compiled its kernels or loaded them from the kernel cache.
_warp_verbose = False


def set_warp_verbose(verbose: bool = True) -> None:
    """Turn Warp's start-up and module-load messages on or off in this process (worker
    processes start with them off). Before Warp is initialised this includes the banner."""
    global _warp_verbose
    _warp_verbose = bool(verbose)
    if _warp.cache_info().currsize:  # already initialised: takes effect from the next message
        _configure_messages(_warp())


def _configure_messages(wp) -> None:
    wp.config.quiet = not _warp_verbose  # the switch of older Warp releases; newer read log_level
    wp.config.log_level = wp.LOG_INFO if _warp_verbose else wp.LOG_WARNING


@lru_cache(maxsize=None)
def _warp():
    import warp as wp

    _configure_messages(wp)
    wp.init()
    return wp


def warp():
    """The initialised ``warp`` module."""
    return _warp()


def kernels(precision: str):
    check_precision(precision)
    warp()
    from warp_ep.kernels import get_kernels

    return get_kernels(precision)


def check_precision(precision: str) -> str:
    if precision not in PRECISIONS:
        raise InputError("precision", precision, f"must be one of {list(PRECISIONS)}")
    return precision


def check_device(device: str) -> str:
    """Validate a Warp device name: "cpu", "cuda" or "cuda:N"."""
    if not isinstance(device, str) or not (device == "cpu" or device == "cuda"
                                           or (device.startswith("cuda:")
                                               and device[5:].isdigit())):
        raise InputError("device", device, 'must be "cpu", "cuda" or "cuda:N"')
    wp = warp()
    if device.startswith("cuda"):
        if wp.get_cuda_device_count() == 0:
            raise InputError("device", device, "no CUDA device is available on this machine")
        if device != "cuda" and int(device[5:]) >= wp.get_cuda_device_count():
            raise InputError("device", device,
                             f"only {wp.get_cuda_device_count()} CUDA device(s) present")
    return device


def to_device(values, dtype, device: str):
    """NumPy -> Warp array (contiguous copy). Where the trailing axes are the components of a
    vector or matrix ``dtype``, the array's shape is the leading ones (stated, because Warp
    would otherwise also swallow leading axes of length 1 into a 1-component dtype)."""
    wp = warp()
    values = np.ascontiguousarray(values)
    components = tuple(getattr(dtype, "_shape_", ()))
    if components and values.shape[values.ndim - len(components):] == components:
        return wp.array(values, dtype=dtype, shape=values.shape[:values.ndim - len(components)],
                        device=device)
    return wp.array(values, dtype=dtype, device=device)


# ---- memory layout of per-instance arrays -----------------------------------------------------
# Kernels index per-instance arrays as [instance, body, ...] with one thread per instance. On a
# GPU, neighbouring threads (instances) should touch neighbouring addresses, so there the instance
# axis is the innermost (fastest-varying) one in memory: "body-major". On the CPU one thread walks
# its own instance's rows, so the instance axis stays outermost: "instance-major". Warp arrays
# carry strides, so a body-major array is an ordinary contiguous allocation of shape
# (body, ..., instance) seen through a transposed view of shape (instance, body, ...): the
# kernel source is the same for both layouts.
LAYOUTS = ("instance-major", "body-major")
_forced_layout: str | None = None


def layout_for(device: str) -> str:
    """The layout of per-instance arrays on ``device`` (unless forced by :func:`forced_layout`)."""
    if _forced_layout is not None:
        return _forced_layout
    return "body-major" if str(device).startswith("cuda") else "instance-major"


@contextmanager
def forced_layout(layout: str):
    """Use ``layout`` on every device inside the block (tests, benchmarks)."""
    global _forced_layout
    if layout not in LAYOUTS:
        raise InputError("layout", layout, f"must be one of {list(LAYOUTS)}")
    previous, _forced_layout = _forced_layout, layout
    try:
        yield
    finally:
        _forced_layout = previous


def _instance_view(base, ndim: int):
    """The (instance, ...) view of a body-major allocation of shape (..., instance)."""
    return base.transpose(axes=(ndim - 1, *range(ndim - 1)))


def _instance_alloc(shape: tuple, device: str, allocate):
    """``allocate(alloc_shape)`` in the device's layout, seen as (instance, ...) = ``shape``."""
    shape = tuple(int(k) for k in shape)
    body_major = len(shape) > 1 and layout_for(device) == "body-major"
    base = allocate((*shape[1:], shape[0]) if body_major else shape)
    return _instance_view(base, len(shape)) if body_major else base


def instance_zeros(shape: tuple, dtype, device: str, fill=None):
    """A per-instance array of ``shape`` = (instance, ...) in the device's layout, zeroed (or
    filled with ``fill``)."""
    wp = warp()
    if fill is None:
        return _instance_alloc(shape, device, lambda a: wp.zeros(a, dtype=dtype, device=device))
    return _instance_alloc(shape, device, lambda a: wp.full(a, fill, dtype=dtype, device=device))


def instance_empty(shape: tuple, dtype, device: str, fill=None):
    """As :func:`instance_zeros`, but left as allocated (not zeroed) unless ``fill`` is given:
    for scratch that the kernels write before they read it."""
    if fill is not None:
        return instance_zeros(shape, dtype, device, fill=fill)
    wp = warp()
    return _instance_alloc(shape, device, lambda a: wp.empty(a, dtype=dtype, device=device))


def instance_copy(array, device: str):
    """A copy, made on ``device``, of a per-instance Warp array (any layout) in the device's
    layout: no second upload from the host, and no transposition on it."""
    out = instance_empty(tuple(array.shape), array.dtype, device)
    warp().copy(out, array)
    return out


def instance_array(values, dtype, device: str):
    """NumPy (instance, ..., [components of dtype]) -> a per-instance Warp array in the device's
    layout (a copy)."""
    values = np.asarray(values)
    ndim = values.ndim - len(getattr(dtype, "_shape_", ()))
    if ndim < 2 or layout_for(device) != "body-major":
        return to_device(values, dtype, device)
    # uploaded as it is, then moved to the instance-innermost layout by the device (a GPU
    # transposes at its memory bandwidth; the host would at a fraction of it)
    return instance_copy(to_device(values, dtype, device), device)


def to_numpy(array) -> np.ndarray:
    """A Warp array as a C-contiguous NumPy array, whatever its layout (from a GPU, Warp makes
    a strided array contiguous on the device before the copy; on the CPU NumPy does it)."""
    return np.ascontiguousarray(array.numpy())


def upload_model(model: Model, device: str, precision: str):
    """The model as a ``ModelArrays`` struct on ``device`` (cached per model, device, precision)."""
    key = (id(model), device, precision)
    hit = _MODEL_CACHE.get(key)
    if hit is not None and hit[0] is model:
        return hit[1]
    wp, K = warp(), kernels(precision)
    T = K.types
    arrays = K.structs.ModelArrays()
    arrays.n_dof = model.n_dof
    arrays.n_springs = model.n_springs
    arrays.parent = to_device(model.parent, wp.int32, device)
    arrays.joint_type = to_device(model.joint_type, wp.int32, device)
    arrays.joint_axis = to_device(model.joint_axis, T.vec3, device)
    arrays.joint_pos = to_device(model.joint_pos, T.vec3, device)
    arrays.joint_rot = to_device(model.joint_rot, T.mat33, device)
    arrays.joint_lower = to_device(model.joint_lower, T.scalar, device)
    arrays.joint_upper = to_device(model.joint_upper, T.scalar, device)
    arrays.joint_armature = to_device(model.joint_armature, T.scalar, device)
    arrays.body_mass = to_device(model.body_mass, T.scalar, device)
    arrays.body_com = to_device(model.body_com, T.vec3, device)
    arrays.body_inertia = to_device(model.body_inertia, T.mat33, device)
    has_children, first_child = child_flags(model.parent)
    arrays.has_children = to_device(has_children, wp.int32, device)
    arrays.first_child = to_device(first_child, wp.int32, device)
    arrays.spring_body_a = to_device(model.spring_body_a, wp.int32, device)
    arrays.spring_point_a = to_device(model.spring_point_a, T.vec3, device)
    arrays.spring_body_b = to_device(model.spring_body_b, wp.int32, device)
    arrays.spring_point_b = to_device(model.spring_point_b, T.vec3, device)
    arrays.spring_dof = to_device(model.spring_dof, wp.int32, device)
    arrays.n_contacts = model.n_contacts
    arrays.contact_body = to_device(model.contact_body, wp.int32, device)
    arrays.contact_point = to_device(model.contact_point, T.vec3, device)
    arrays.contact_radius = to_device(model.contact_radius, T.scalar, device)
    arrays.ee_body = int(model.end_effector_body)
    arrays.ee_point = T.vec3(*model.end_effector_point)
    arrays.gravity = T.vec3(*model.gravity)
    _MODEL_CACHE[key] = (model, arrays)
    return arrays


_MODEL_CACHE: dict = {}


def child_flags(parent) -> tuple[np.ndarray, np.ndarray]:
    """Per body: whether any body has it as parent, and whether it is its parent's
    highest-numbered child (the first the ABA's leaves-to-root pass reaches, kernels/simd.py).
    Bodies are numbered parents first (parent[b] < b)."""
    parent = np.asarray(parent, dtype=np.int64)
    n = len(parent)
    if np.any(parent >= np.arange(n)):
        raise ValueError("bodies must be numbered parents first (parent[b] < b)")
    has_children = np.zeros(n, dtype=np.int32)
    first_child = np.zeros(n, dtype=np.int32)
    last = {}
    for b, p in enumerate(parent):
        if p >= 0:
            has_children[p] = 1
            last[p] = b
    first_child[list(last.values())] = 1
    return has_children, first_child


def make_scratch(precision: str, rows: int, n_dof: int, device: str):
    """A posture's kinematics (body rotations, origins, motion subspaces) for ``rows``
    instances, in the device's layout: the statics and planning kernels' working memory."""
    K = kernels(precision)
    T = K.types
    s = K.structs.Scratch()
    shape = (rows, n_dof)
    s.rot = instance_zeros(shape, T.mat33, device)
    s.pos = instance_zeros(shape, T.vec3, device)
    s.motion = instance_zeros(shape, T.vec6, device)
    return s


def numpy_dtype(precision: str):
    return np.float32 if precision == "float32" else np.float64


def launch(kernel, dim: int, inputs: list, device: str) -> None:
    warp().launch(kernel, dim=dim, inputs=inputs, device=device)


def postures_kernel_call(model: Model, kernel_name: str, q: np.ndarray, *, device: str,
                         precision: str, extra: tuple = (), out_shape=None, out_dtype=None):
    """Run one of the statics kernels over a (M, n) batch of postures; returns NumPy."""
    K = kernels(precision)
    q = np.asarray(q, dtype=numpy_dtype(precision)).reshape(-1, model.n_dof)
    rows = q.shape[0]
    m = upload_model(model, device, precision)
    s = make_scratch(precision, rows, model.n_dof, device)
    q_dev = instance_array(q, K.types.scalar, device)
    out = instance_zeros(out_shape(rows), out_dtype or K.types.scalar, device)
    launch(getattr(K.statics, kernel_name), rows, [m, q_dev, *extra, s, out], device)
    return to_numpy(out)
