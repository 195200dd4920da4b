"""Observed trajectories: read, validate, resample onto the model's recorded frames.

Files (SI units: seconds, metres, radians):

* CSV: lines starting with ``#`` are comments (skipped anywhere); the first other line is the
  header, ``t,x,z`` (hand in the task plane of a planar model such as ``arm3``) or ``t,x,y,z``
  (hand in the world frame). ``t`` in s from the moment the (first) EP is set -- the simulation
  starts at t = 0 -- and the hand (end-effector) position in m, world frame with the shoulder at
  the origin (x forward, y left, z up).
* NPZ: ``t`` (F,) and either ``hand`` (F, 2|3), as the CSV columns, or ``q`` (F, n) joint
  angles in rad, one column per joint of the model.

Time must be finite, strictly increasing (no duplicates); values finite. The observations are
linearly interpolated onto the model frames ``k * dt * record_every`` that lie inside the
observed time range; frames outside it are not compared. With observations sampled exactly at
the frames (the bundled file: 100 Hz, frames every 10 ms) the interpolation is the identity, so
the noise stays independent; coarser or offset sampling smooths and correlates it, which the
i.i.d. Gaussian likelihood ignores.
"""

from __future__ import annotations

import csv
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

import numpy as np

from ..errors import InputError

HAND_HEADERS = (("t", "x", "z"), ("t", "x", "y", "z"))
PACKAGE_PREFIX = "package:"


@dataclass
class Observed:
    """An observed trajectory: ``t`` (F,) s, ``values`` (F, D), ``kind`` "hand" (D columns named
    ``columns``, m) or "q" (joint angles, rad), and the file's ``#`` comment lines."""

    t: np.ndarray
    values: np.ndarray
    kind: str
    columns: tuple[str, ...]
    path: str = ""
    comments: tuple[str, ...] = ()

    def axes(self, model) -> list[int]:
        """The indices compared: world axes of the hand, or joint indices for ``q``."""
        if self.kind == "q":
            if self.values.shape[1] != model.n_dof:
                raise InputError("data.q", self.values.shape, f"needs {model.n_dof} columns, one "
                                 f"per joint of {model.name!r} ({list(model.body_names)})")
            return list(range(model.n_dof))
        if len(self.columns) == 2 and model.planar_axes is None:
            raise InputError("data.columns", list(self.columns), f"model {model.name!r} is not "
                             "planar: give t,x,y,z")
        return ["xyz".index(c) for c in self.columns]

    def final_point(self, window: float = 0.0) -> np.ndarray:
        """Mean of the samples within ``window`` s of the last one (the last sample if 0)."""
        keep = self.t >= self.t[-1] - window
        return self.values[keep].mean(axis=0)

    def on_frames(self, t_frames: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(mask over t_frames, observations (F_used, D)) interpolated at the frames inside
        the observed time range."""
        tol = 1e-9 * max(1.0, abs(float(self.t[-1])))
        mask = (t_frames >= self.t[0] - tol) & (t_frames <= self.t[-1] + tol)
        if mask.sum() < 2:
            raise InputError("data.t", [float(self.t[0]), float(self.t[-1])],
                             f"the observed time range covers {int(mask.sum())} model frame(s) "
                             f"of [0, {t_frames[-1]:.3g}] s; need at least 2")
        tf = np.clip(t_frames[mask], self.t[0], self.t[-1])
        vals = np.stack([np.interp(tf, self.t, self.values[:, k])
                         for k in range(self.values.shape[1])], axis=1)
        return mask, vals


def resolve(path: str) -> Path:
    """A path, or ``package:NAME`` for a file bundled in ``warp_ep/data``."""
    if str(path).startswith(PACKAGE_PREFIX):
        name = str(path)[len(PACKAGE_PREFIX):]
        return Path(str(resources.files("warp_ep") / "data" / name))
    return Path(path)


def load_observed(path) -> Observed:
    """Read a CSV or NPZ observed trajectory (see the module docstring) and validate it."""
    file = resolve(path)
    if not file.is_file():
        raise InputError("data.file", str(path), "file does not exist")
    if file.suffix.lower() == ".npz":
        return _load_npz(file)
    if file.suffix.lower() in (".csv", ".txt"):
        return _load_csv(file)
    raise InputError("data.file", str(path), "must be a .csv or .npz file")


def _load_csv(file: Path) -> Observed:
    comments, rows, header = [], [], None
    with open(file, newline="") as fh:
        for lineno, line in enumerate(fh, start=1):
            text = line.strip()
            if not text:
                continue
            if text.startswith("#"):
                comments.append(text)
                continue
            cells = [c.strip() for c in next(csv.reader([text]))]
            if header is None:
                header = tuple(c.lower() for c in cells)
                if header not in HAND_HEADERS:
                    raise InputError("data.columns", list(cells), "the CSV header must be "
                                     "t,x,z (planar hand) or t,x,y,z (m); joint angles go in "
                                     "an NPZ with keys t and q")
                continue
            if len(cells) != len(header):
                raise InputError(f"data line {lineno}", text, f"has {len(cells)} values; the "
                                 f"header has {len(header)}")
            try:
                rows.append([float(c) for c in cells])
            except ValueError:
                raise InputError(f"data line {lineno}", text, "is not a row of numbers") from None
    if header is None:
        raise InputError("data.file", str(file), "has no header line (t,x,z or t,x,y,z)")
    arr = np.array(rows, dtype=float).reshape(-1, len(header))
    return _checked(arr[:, 0], arr[:, 1:], "hand", header[1:], str(file), tuple(comments))


def _load_npz(file: Path) -> Observed:
    try:
        data = np.load(file, allow_pickle=False)
    except (OSError, ValueError) as err:
        raise InputError("data.file", str(file), f"is not a readable NPZ ({err})") from None
    with data:
        keys = set(data.files)
        if "t" not in keys or len(keys & {"hand", "q"}) != 1:
            raise InputError("data.file", sorted(keys), "an NPZ needs the key t and exactly one "
                             "of hand (F, 2|3, m) or q (F, n, rad)")
        kind = "hand" if "hand" in keys else "q"
        t, values = np.asarray(data["t"], dtype=float), np.asarray(data[kind], dtype=float)
    if values.ndim == 1:
        values = values[:, None]
    if t.ndim != 1 or values.ndim != 2 or values.shape[0] != t.shape[0]:
        raise InputError(f"data.{kind}", values.shape, f"must be (F, D) with F = len(t) = "
                         f"{t.shape[0] if t.ndim == 1 else t.shape}")
    if kind == "hand":
        if values.shape[1] not in (2, 3):
            raise InputError("data.hand", values.shape, "must have 2 (x, z) or 3 (x, y, z) "
                             "columns")
        columns = ("x", "z") if values.shape[1] == 2 else ("x", "y", "z")
    else:
        columns = tuple(f"q{j}" for j in range(values.shape[1]))
    return _checked(t, values, kind, columns, str(file), ())


def _checked(t, values, kind, columns, path, comments) -> Observed:
    if t.shape[0] < 2:
        raise InputError("data.t", t.shape[0], "needs at least 2 samples")
    for name, arr in (("t", t[:, None]), *((c, values[:, [k]]) for k, c in enumerate(columns))):
        bad = ~np.isfinite(arr[:, 0])
        if bad.any():
            i = int(np.flatnonzero(bad)[0])
            raise InputError(f"data.{name}[{i}]", float(arr[i, 0]), "must be finite (no NaN "
                             "or infinity)")
    step = np.diff(t)
    if (step <= 0).any():
        i = int(np.flatnonzero(step <= 0)[0]) + 1
        why = "duplicate time" if step[i - 1] == 0 else "time goes backwards (unsorted)"
        raise InputError(f"data.t[{i}]", float(t[i]), f"{why}: t must be strictly increasing "
                         f"(t[{i - 1}] = {t[i - 1]})")
    return Observed(t, values, kind, tuple(columns), path, comments)
