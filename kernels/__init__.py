"""Warp kernels and ``@wp.func`` helpers of warp_ep: device-agnostic, no I/O, no warp_ep imports.

Installed as ``warp_ep.kernels`` (the source lives in the top-level ``kernels/`` folder).

The engine (:func:`get_simd_kernels`): one Warp thread advances a group of W instances held in
lanes (8 float32 lanes on the CPU, one lane per thread on CUDA, one float64 lane on either),
every stage written once over the lane algebra and generated per (width, precision, frame,
integrator, scene) by the factories: ``lanes`` (lane algebra), ``simd`` (kinematics, springs
Eq. 4-6, world-frame ABA Eq. 7), ``simd_link`` (the one-lane ABA in link coordinates),
``simd_contacts`` (ground), ``simd_objects`` (the free cylinder and static boxes, per lane),
``simd_gait`` (the walking balance rule), ``simd_step`` (EP schedule and ramp Eq. 8,
semi-implicit Euler, RK4 and Euler with implicit damping, divergence, recorder),
``simd_frames`` (recorded frames' energy and hand).

Posture-level kernels and the scalar laws the engine calls (:func:`get_kernels`, one namespace
per precision): ``spatial`` (6-D algebra), ``structs`` (the model struct), ``kinematics`` and
``springs`` (the pose and spring lengths of a posture), ``statics`` (rest lengths, gravity),
``planning`` (Eq. 1-3), ``free_body`` (the cylinder's Newton-Euler step), ``object_contacts``
and ``box_contacts`` (their contact laws). ``status`` holds the status words.
"""


from functools import lru_cache
from types import SimpleNamespace

import warp as wp

from .box_contacts import make_box_contacts
from .free_body import make_free_body
from .object_contacts import make_object_contacts
from .kinematics import make_kinematics
from .lanes import make_lanes
from .planning import make_planning
from .simd import make_simd
from .simd_frames import make_simd_frames
from .simd_step import make_simd_step
from .spatial import make_spatial, make_types
from .springs import JOINT, MUSCLE, make_springs
from .statics import make_statics
from .status import DIVERGED, FALLEN, RUNNING, SETTLED, STATUS_NAMES
from .structs import make_structs

PRECISIONS = {"float32": wp.float32, "float64": wp.float64}


@lru_cache(maxsize=None)
def get_kernels(precision: str = "float32") -> SimpleNamespace:
    """All kernels, funcs, structs and types for ``precision`` ("float32" or "float64")."""
    scalar = PRECISIONS[precision]
    types = make_types(scalar, precision)
    spatial = make_spatial(types)
    structs = make_structs(types)
    kin = make_kinematics(types, spatial, structs)
    springs = make_springs(types, spatial, structs, kin)
    free_body = make_free_body(types, spatial)
    object_contacts = make_object_contacts(types, spatial, free_body)
    box_contacts = make_box_contacts(types, spatial, object_contacts)
    statics = make_statics(types, spatial, structs, kin, springs)
    planning = make_planning(types, spatial, structs, kin, statics)
    return SimpleNamespace(precision=precision, types=types, spatial=spatial, structs=structs,
                           kinematics=kin, springs=springs, free_body=free_body,
                           object_contacts=object_contacts, box_contacts=box_contacts,
                           statics=statics, planning=planning)


#: lanes per thread: 8 float32 on the CPU (AVX2 / AVX-512 registers; 16 spilled them), 1 on
#: CUDA and in float64 (warp_ep/simd.py default_width)
SIMD_WIDTHS = (1, 8)


@lru_cache(maxsize=None)
def _lanes(width: int, precision: str) -> SimpleNamespace:
    """The lane algebra of one (width, precision), shared by every variant's kernels."""
    return make_lanes(width, precision)


@lru_cache(maxsize=None)
def get_simd_kernels(width: int = 8, precision: str = "float32", objects: bool = False,
                     integrator: str = "euler") -> SimpleNamespace:
    """The engine's algebra, structs and kernels for ``width`` lanes of ``precision``; the same
    modules compile for the CPU and for CUDA. ``objects``: the kernels that also carry the free
    cylinder and static boxes (simd_objects.py); ``integrator``: "euler", "eulerdamp" or
    "rk4", whose scratch arrays only its own kernels carry. Each variant is its own set of
    Warp modules, compiled on first use."""
    if width not in SIMD_WIDTHS:
        raise ValueError(f"SIMD width must be one of {SIMD_WIDTHS}, got {width!r}")
    if precision not in PRECISIONS:
        raise ValueError(f"precision must be one of {list(PRECISIONS)}, got {precision!r}")
    lanes = _lanes(width, precision)
    scalar_kernels = get_kernels(precision)
    structs = scalar_kernels.structs
    simd = make_simd(lanes, scalar_kernels, objects, integrator)
    frames = make_simd_frames(lanes, structs, simd)

    @lru_cache(maxsize=None)
    def build_time_step(link_frame: bool, integrator: str) -> SimpleNamespace:
        return make_simd_step(lanes, structs, simd, link_frame=link_frame, integrator=integrator)

    def time_step(link_frame: bool = False) -> SimpleNamespace:
        """The time step's kernels: at one lane per thread (CUDA) over the link-frame ABA where
        the model allows it (warp_ep/simd.py decides), else the world-frame one; each
        (frame, integrator) its own Warp module, compiled on first use. Built once per
        (frame, integrator) however the call names them: a second build would register a
        second set of the same kernels in the module."""
        link_frame = bool(link_frame) and width == 1 and not objects  # (objects: world poses)
        return build_time_step(link_frame, integrator)  # (the integrator K was built for)

    return SimpleNamespace(width=width, precision=precision, objects=objects,
                           integrator=integrator, lanes=lanes,
                           simd=simd, gait=simd.gait, step=time_step(width == 1),
                           step_world=time_step(False), time_step=time_step, frames=frames)


__all__ = ["get_kernels", "get_simd_kernels", "SIMD_WIDTHS", "PRECISIONS", "RUNNING", "SETTLED",
           "DIVERGED", "FALLEN",
           "STATUS_NAMES", "MUSCLE", "JOINT"]
