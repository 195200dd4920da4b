"""Models addressed by name: ``get_model("arm3")``."""

from __future__ import annotations

from typing import Callable

from ..errors import ModelError
from .builder import ModelBuilder, check_spring_monotone
from .model import PRISMATIC, REVOLUTE, Model

_BUILDERS: dict[str, Callable[..., Model]] = {}


def register_model(name: str, builder: Callable[..., Model]) -> None:
    _BUILDERS[name] = builder


def model_names() -> list[str]:
    return sorted(_BUILDERS)


def get_model(name: str, **options) -> Model:
    """Build the model called ``name`` (see :func:`model_names`) with builder ``options``."""
    if name not in _BUILDERS:
        raise ModelError(f"model={name!r}: unknown model; choose from {model_names()}")
    return _BUILDERS[name](**options)


from .arm3 import build_arm3  # noqa: E402

register_model("arm3", build_arm3)

# the 33-DOF humanoid of Fig. 4 (fixed base; planar floating base for walking) and the hand alone
from functools import partial  # noqa: E402

from .hand import build_hand  # noqa: E402
from .humanoid import build_humanoid  # noqa: E402

register_model("humanoid", partial(build_humanoid, base="fixed"))
register_model("humanoid-walk", partial(build_humanoid, base="planar"))
register_model("hand", build_hand)

from .grasp_hand import build_grasp_hand  # noqa: E402

register_model("hand-grasp", build_grasp_hand)

__all__ = ["Model", "ModelBuilder", "REVOLUTE", "PRISMATIC", "get_model", "model_names",
           "register_model", "check_spring_monotone"]
