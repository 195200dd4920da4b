"""Host side of the walking balance rule of ``kernels/simd_gait.py``: the model's indices, the
spring-length fits, and the per-instance targets and gains, as a :class:`GaitRule` that a
:class:`warp_ep.batch.Batch` carries into the kernel."""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from . import simulator as sim
from .errors import InputError
from .models import Model

SLOT_DOFS = ("r_hip", "r_knee", "r_ankle", "l_hip", "l_knee", "l_ankle", "torso")
TARGETS = ("swing_thigh", "knee_swing", "ankle_swing", "knee_stance", "ankle_stance", "trunk",
           "pelvis")
GAINS = ("c_d", "c_v", "k_p", "k_d")


@dataclass
class GaitRule:
    """Shapes: E phases (EPs) per cycle, N instances. Angles in radians."""

    dof: np.ndarray  # (8,) joint coordinates of SLOT_DOFS, then the pelvis pitch
    spring: np.ndarray  # (7,) the springs of SLOT_DOFS
    fit: np.ndarray  # (7, 3) l^2 = fit0 + fit1 cos q + fit2 sin q per slot spring
    foot_body: np.ndarray  # (2,) right, left foot body
    foot_contact: np.ndarray  # (2, 2) heel, toe contact sphere of each foot
    stance: np.ndarray  # (N, E) 0: right stance, 1: left stance
    switch_foot: np.ndarray  # (N, E) foot whose touchdown ends the phase, -1: time only
    target: np.ndarray  # (N, E, 7) per TARGETS
    gain: np.ndarray  # (N, 4) per GAINS

    def select(self, index) -> "GaitRule":
        return replace(self, stance=self.stance[index], switch_foot=self.switch_foot[index],
                       target=self.target[index], gain=self.gain[index])

    def validate(self, N: int, E: int) -> None:
        for name, shape in (("stance", (N, E)), ("switch_foot", (N, E)),
                            ("target", (N, E, len(TARGETS))), ("gain", (N, len(GAINS)))):
            arr = getattr(self, name)
            if arr.shape != shape:
                raise InputError(f"gait.{name}", arr.shape, f"must have shape {shape}")
        for name in ("target", "gain", "fit"):
            arr = getattr(self, name)
            if not np.all(np.isfinite(arr)):
                idx = tuple(np.argwhere(~np.isfinite(arr))[0])
                raise InputError(f"gait.{name}[{', '.join(map(str, idx))}]", arr[idx],
                                 "must be finite")


def spring_length_fit(model: Model, dof_names=SLOT_DOFS, samples: int = 7) -> np.ndarray:
    """(len(dof_names), 3): least-squares ``l^2 = a + b cos q + c sin q`` of each named joint's
    spring over its limits (exact for a spring fixed to the two bodies of one hinge)."""
    out = np.zeros((len(dof_names), 3))
    for slot, name in enumerate(dof_names):
        j = model.dof_index(name)
        k = list(model.spring_names).index(name)
        angles = np.linspace(model.joint_lower[j], model.joint_upper[j], samples)
        q = np.repeat(model.q_initial[None], samples, axis=0)
        q[:, j] = angles
        lengths = sim.postures_kernel_call(model, "spring_lengths", q, device="cpu",
                                           precision="float64",
                                           out_shape=lambda r: (r, model.n_springs))[:, k]
        basis = np.stack([np.ones(samples), np.cos(angles), np.sin(angles)], axis=1)
        out[slot] = np.linalg.lstsq(basis, lengths ** 2, rcond=None)[0]
    return out


def build_gait_rule(model: Model, stance, switch_foot, target, gain) -> GaitRule:
    """A :class:`GaitRule` for ``model`` (which needs the SLOT_DOFS joints, a ``pelvis`` pitch
    and ``r_heel r_toe l_heel l_toe`` contact spheres) with the given per-instance arrays."""
    contact = list(model.contact_names)
    return GaitRule(
        dof=np.array([model.dof_index(n) for n in SLOT_DOFS + ("pelvis",)], dtype=np.int32),
        spring=np.array([list(model.spring_names).index(n) for n in SLOT_DOFS], dtype=np.int32),
        fit=spring_length_fit(model),
        foot_body=np.array([model.dof_index("r_ankle"), model.dof_index("l_ankle")],
                           dtype=np.int32),
        foot_contact=np.array([[contact.index(f"{s}_{p}") for p in ("heel", "toe")]
                               for s in ("r", "l")], dtype=np.int32),
        stance=np.asarray(stance, dtype=np.int32), switch_foot=np.asarray(switch_foot,
                                                                          dtype=np.int32),
        target=np.asarray(target, dtype=float), gain=np.asarray(gain, dtype=float))
