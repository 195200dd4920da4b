"""Small argument checks shared by the writers (pictures, USD): each raises
:class:`~warp_ep.errors.InputError` naming the field and the value."""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from .errors import InputError


def finite_float(field: str, value) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise InputError(field, value, "must be a number") from None
    if not np.isfinite(v):
        raise InputError(field, value, "must be finite")
    return v


def positive_float(field: str, value) -> float:
    v = finite_float(field, value)
    if v <= 0:
        raise InputError(field, value, "must be > 0")
    return v


def vec3(field: str, value, positive: bool = False) -> np.ndarray:
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise InputError(field, value, "must be 3 numbers") from None
    if arr.shape != (3,) or not np.all(np.isfinite(arr)) or (positive and np.any(arr <= 0)):
        raise InputError(field, value, "must be 3 finite" + (" positive" if positive else "")
                         + " numbers")
    return arr


def dict_list(field: str, value) -> list:
    """None -> [], one dict -> [it], a sequence of dicts -> a list of them."""
    if value is None:
        return []
    if isinstance(value, Mapping):
        return [value]
    try:
        return list(value)
    except TypeError:
        raise InputError(field, value, "must be a dict or a sequence of dicts") from None


def parameter_table(prefix: str, table: dict, params: dict, n: int) -> dict:
    """Every parameter of ``table`` (name -> (default, low, high, doc)) as an (n,) float array:
    a given value broadcast to n instances, else the default; unknown names, values that do
    not broadcast, and non-finite or out-of-range values raise an error naming
    ``prefix.name[i]`` and the value."""
    unknown = sorted(set(params) - set(table))
    if unknown:
        raise InputError(f"{prefix}.{unknown[0]}", params[unknown[0]],
                         f"unknown {prefix} parameter; known: {sorted(table)}")
    out = {}
    for name, (default, low, high, _doc) in table.items():
        try:
            v = np.array(np.broadcast_to(np.asarray(params.get(name, default), dtype=float),
                                         (n,)))
        except ValueError:
            raise InputError(f"{prefix}.{name}", np.shape(params[name]),
                             f"must be one value or {n} values") from None
        bad = ~np.isfinite(v) | (v < low) | (v > high)
        if bad.any():
            i = int(np.flatnonzero(bad)[0])
            raise InputError(f"{prefix}.{name}[{i}]", float(v[i]),
                             f"must be within [{low}, {high}]")
        out[name] = v
    return out
