"""Bounded priors of inferred parameters, and the small validators of spec entries.

Log kinds (``log-uniform``, ``log-normal``) are sampled in ``u = ln(value)``, the others in the
value itself; :meth:`Prior.log_prob` is the log density of ``u`` up to a constant:

=============  =====================================  ===========================================
kind           keys (natural units)                   log density of u inside [low, high]
=============  =====================================  ===========================================
uniform        low, high                              0
log-uniform    low, high (> 0)                        0  (uniform in ln value)
normal         mean, sd, low, high                    -(u - mean)^2 / (2 sd^2)
log-normal     median, sd_log, low, high (> 0)        -(u - ln median)^2 / (2 sd_log^2)
=============  =====================================  ===========================================

Outside [low, high] the density is zero (-inf).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import InputError

PRIOR_KINDS = ("log-uniform", "log-normal", "normal", "uniform")


@dataclass(frozen=True)
class Prior:
    """A bounded prior. Log kinds are sampled in ``u = ln(value)``, the others in the value."""

    kind: str
    low: float
    high: float
    mean: float | None = None  # normal
    sd: float | None = None
    median: float | None = None  # log-normal
    sd_log: float | None = None

    @property
    def log(self) -> bool:
        return self.kind in ("log-uniform", "log-normal")

    def to_u(self, x):
        x = np.asarray(x, dtype=float)
        return np.log(x) if self.log else x

    def from_u(self, u):
        u = np.asarray(u, dtype=float)
        return np.exp(u) if self.log else u

    @property
    def u_bounds(self) -> tuple[float, float]:
        return float(self.to_u(self.low)), float(self.to_u(self.high))

    def log_prob(self, u) -> np.ndarray:
        """Log density of the sampled coordinate ``u`` (up to a constant); -inf outside."""
        u = np.asarray(u, dtype=float)
        lo, hi = self.u_bounds
        inside = (u >= lo) & (u <= hi)
        if self.kind == "normal":
            val = -0.5 * ((u - self.mean) / self.sd) ** 2
        elif self.kind == "log-normal":
            val = -0.5 * ((u - math.log(self.median)) / self.sd_log) ** 2
        else:
            val = np.zeros_like(u)
        return np.where(inside, val, -np.inf)

    @property
    def centre_scale(self) -> tuple[float, float] | None:
        """(centre, sd) of the normal in the sampled coordinate; None for flat kinds."""
        if self.kind == "normal":
            return self.mean, self.sd
        if self.kind == "log-normal":
            return math.log(self.median), self.sd_log
        return None

    def mass_inside(self) -> float:
        """Probability of the untruncated normal within the bounds (1 for flat kinds)."""
        if self.centre_scale is None:
            return 1.0
        (c, s), (lo, hi) = self.centre_scale, self.u_bounds
        cdf = [0.5 * (1 + math.erf((b - c) / (s * math.sqrt(2)))) for b in (lo, hi)]
        return cdf[1] - cdf[0]

    def sample_u(self, rng: np.random.Generator, n: int) -> np.ndarray:
        lo, hi = self.u_bounds
        if self.kind in ("uniform", "log-uniform"):
            return rng.uniform(lo, hi, n)
        centre, scale = self.centre_scale
        out = np.empty(0)
        while out.size < n:  # truncated normal by rejection (mass inside checked >= 1e-3)
            draw = rng.normal(centre, scale, 4 * n + 16)
            out = np.concatenate([out, draw[(draw >= lo) & (draw <= hi)]])
        return out[:n]


# ---- small validators of spec entries (each raises InputError naming the field) ----------
def _known(prefix: str, table: dict, allowed) -> None:
    for k in table:
        if k not in allowed:
            where = f"{prefix}.{k}" if prefix else k
            raise InputError(where, table[k], f"unknown key; allowed here: {list(allowed)}")


def _table(raw: dict, key: str, allowed) -> dict:
    t = raw.get(key, {})
    if not isinstance(t, dict):
        raise InputError(key, t, "must be a table")
    _known(key, t, allowed)
    return t


def _str(v, f: str) -> str:
    if not isinstance(v, str) or not v:
        raise InputError(f, v, "must be a non-empty string")
    return v


def _choice(v, f: str, options) -> str:
    if v not in options:
        raise InputError(f, v, f"must be one of {list(options)}")
    return v


def _finite(v, f: str) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
        raise InputError(f, v, "must be a finite number")
    return float(v)


def _positive(v, f: str) -> float:
    x = _finite(v, f)
    if x <= 0:
        raise InputError(f, v, "must be > 0")
    return x


def _nonneg(v, f: str) -> float:
    x = _finite(v, f)
    if x < 0:
        raise InputError(f, v, "must be >= 0")
    return x


def _int(v, f: str, low: int) -> int:
    if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < low:
        raise InputError(f, v, f"must be an integer >= {low}")
    return int(v)


def _vector(v, f: str, sizes) -> np.ndarray:
    try:
        arr = np.asarray(v, dtype=float)
    except (TypeError, ValueError):
        raise InputError(f, v, "must be a list of numbers") from None
    if arr.ndim != 1 or arr.size not in sizes:
        raise InputError(f, v, f"must be a list of {' or '.join(map(str, sizes))} numbers")
    if not np.all(np.isfinite(arr)):
        raise InputError(f, v, "must be finite")
    return arr


def _per(v, f: str, count: int, positive) -> tuple:
    arr = np.asarray(v, dtype=float)
    if arr.ndim == 0:
        arr = np.full(count, float(arr))
    arr = _vector(arr, f, (count,))
    if positive is True and np.any(arr <= 0):
        raise InputError(f, v, "must be > 0")
    if positive is False and np.any(arr < 0):
        raise InputError(f, v, "must be >= 0")
    return tuple(float(x) for x in arr)
