"""Planes the body (the ground) or the free cylinder (a table) stands on, with their contact law.

:class:`Ground` lives in its own module so that both :mod:`warp_ep.objects` (the table of the
grasp task) and :mod:`warp_ep.scene` can use it without importing :mod:`warp_ep.batch`; it
is also importable as ``warp_ep.batch.Ground`` and ``warp_ep.scene.Ground``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .errors import InputError
from .models import Model


@dataclass(frozen=True)
class Ground:
    """The ground plane ``normal . x = offset`` and its contact law (see kernels/simd_contacts.py):
    Hunt-Crossley stiffness (N/m^1.5) and damping (s/m), Coulomb friction coefficient, and the
    stiction spring (N/m) and damper (N s/m) that hold a contact below the friction cone."""

    normal: tuple = (0.0, 0.0, 1.0)
    offset: float = 0.0
    stiffness: float = 2e6
    damping: float = 3.0
    friction: float = 0.9
    tangential_stiffness: float = 2e4
    tangential_damping: float = 200.0
    #: spheres on bodies lighter than this (kg) get stiffness, stiction spring and damper
    #: scaled by m_body / reference_mass: the constants above suit feet (about 1 kg) and
    #: launch a 4 g fingertip even at dt = 0.5 ms. 0 switches the scaling off.
    reference_mass: float = 0.5

    def sphere_scale(self, model: Model) -> np.ndarray:
        """Per contact sphere of ``model``: the factor on its contact constants."""
        mass = model.body_mass[model.contact_body] if model.n_contacts else np.zeros(0)
        if self.reference_mass <= 0:
            return np.ones(model.n_contacts)
        return np.minimum(1.0, np.maximum(mass, 1e-6) / self.reference_mass)

    def __post_init__(self):
        n = np.asarray(self.normal, dtype=float)
        if n.shape != (3,) or not np.all(np.isfinite(n)) or np.linalg.norm(n) < 1e-9:
            raise InputError("ground.normal", self.normal, "must be a non-zero 3-vector")
        for name in ("stiffness", "damping", "friction", "tangential_stiffness",
                     "tangential_damping", "reference_mass"):
            value = getattr(self, name)
            if not (np.isfinite(value) and value >= 0):
                raise InputError(f"ground.{name}", value, "must be finite and >= 0")

    @classmethod
    def slope(cls, angle_deg: float, **kw) -> "Ground":
        """A plane through the origin tilted by ``angle_deg`` about the y axis (rising in +x)."""
        a = np.radians(angle_deg)
        return cls(normal=(-np.sin(a), 0.0, np.cos(a)), **kw)
