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

__all__ = ["Model", "ModelBuilder", "REVOLUTE", "PRISMATIC", "get_model", "model_names",
           "register_model", "check_spring_monotone"]
