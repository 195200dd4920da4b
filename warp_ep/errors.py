"""Exceptions raised for bad input. Each message names the field and the offending value."""

from __future__ import annotations


class WarpEPError(ValueError):
    """Base class of every error warp_ep raises for bad input."""


class ModelError(WarpEPError):
    """A model (builder call, model name, model file) is malformed."""


class InputError(WarpEPError):
    """A run parameter is invalid. ``field`` names it; ``value`` is what was given."""

    def __init__(self, field: str, value, why: str):
        self.field, self.value, self.why = field, value, why
        super().__init__(f"{field}={_short(value)}: {why}")


def _short(value, limit: int = 80) -> str:
    text = repr(value)
    return text if len(text) <= limit else text[: limit - 3] + "..."
