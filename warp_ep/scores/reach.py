"""Scores of point-to-point reaches: stability and human-likeness (pure NumPy).

``score_reach`` takes a batch of hand trajectories and returns one array per score. The batch is
scored with array operations over the instance axis (``reach_batch.py``), each instance over its
own movement window; an instance's numbers depend on that instance alone, so a diverged instance
gets NaN and can never change another instance's numbers. The definitions are those of the
single-trajectory functions of ``smoothness.py`` and :func:`movement_window_indices`; the
per-instance reference (``tests/reach_reference.py``) checks that the two agree.

Movement window
---------------
Shape measures are computed over a movement window found from the speed ``v`` (central
differences). Let ``v_peak`` be the peak speed. The threshold crossings are the first and the last
samples with ``v >= onset_threshold * v_peak`` (default 5 %). From each crossing we walk outward
along the step speeds ``s_j = |x_{j+1} - x_j| / dt`` to the first local minimum of ``s`` that is
below ``rest_fraction * v_peak`` (default 1 %; shallower minima, e.g. from numerical noise, do not
stop the walk). That is where the hand comes to rest: the onset is the sample that ENDS that
slowest step before the movement and the offset the sample that STARTS the slowest step after it.
A hand that rests exactly still before and after therefore gets exactly the frames of the
movement, and a minimum-jerk reach scores its textbook values (a bare 5 % threshold cuts the slow
ends and gives peak/mean 1.69 instead of 1.875, minjerk_rmse and LDLJ change by a lot per sample
cut). A walk that reaches the first (last) sample stops there -- so a speed that creeps down
monotonically to the end of the recording puts the offset at the last sample.

``movement_window="threshold"`` uses the bare threshold crossings instead (as many lab studies
do), and ``movement_window=(t_on, t_off)`` (or an (N, 2) array) gives the window explicitly.

Human reference values are in ``REFERENCES.md`` (Flash & Hogan 1985; Morasso 1981; Abend et al.
1982; Atkeson & Hollerbach 1985).
"""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np

from ..errors import InputError
from .reach_batch import MIN_PEAK_SPEED, score_batch
from .smoothness import check_time, speed

REACH_SCORE_DOCS = {
    "final_error": "distance from the hand to the target at the last frame (m)",
    "settling_time": "time from t[0] after which the hand stays within settle_tol of the target "
    "(s; NaN if it is outside at the last frame)",
    "overshoot": "largest travel past the target along the start-to-target direction (m, >= 0)",
    "speed_peaks": "local speed maxima in the movement window above 10 % of the peak speed "
    "(count; -1 if diverged)",
    "path_length_ratio": "hand path length over the chord of the movement window (1 = straight)",
    "linearity_index": "largest perpendicular distance from the chord over the chord length (-)",
    "peak_mean_speed_ratio": "peak speed over mean speed in the movement window (1.875 min jerk)",
    "peak_time_fraction": "time of peak speed from onset over movement time (0.5 min jerk)",
    "minjerk_rmse": "RMSE of the speed against the minimum-jerk speed of the same displacement "
    "and duration, over that profile's peak speed (-)",
    "ldlj": "log dimensionless jerk, -ln(T^5/|D|^2 int|x'''|^2 dt) (-6.58 min jerk)",
    "ldlj_speed": "speed-based log dimensionless jerk, -ln(T^3/v_peak^2 int v''^2 dt) (-5.32)",
    "sparc": "spectral arc length of the speed in the movement window (about -1.40 min jerk)",
    "movement_time": "offset time minus onset time of the movement window (s)",
    "onset_time": "movement onset time on the clock of t (s)",
    "peak_speed": "peak hand speed over the whole trajectory (m/s)",
}
_INT_SCORES = ("speed_peaks",)
#: instances scored together: a few dozen (F, CHUNK) arrays live at a time, small enough for the
#: caches
CHUNK = 128


def score_reach(
    t,
    hand,
    target,
    *,
    movement_window=None,
    settle_tol: float = 0.01,
    onset_threshold: float = 0.05,
    peak_fraction: float = 0.1,
    peak_prominence: float = 0.02,
    rest_fraction: float = 0.01,
) -> dict[str, np.ndarray]:
    """Score a batch of reaches. Returns ``{name: array of shape (N,)}`` (see ``REACH_SCORE_DOCS``).

    Parameters
    ----------
    t : (F,) sample times in seconds, uniformly spaced.
    hand : (N, F, D) hand positions in metres, D = 2 or 3.
    target : (N, D) or (D,) target positions in metres.
    movement_window : None (detect, see the module docstring), ``"threshold"`` (bare threshold
        crossings), ``(t_on, t_off)`` in seconds for every instance, or an (N, 2) array of them.
    settle_tol : radius (m) around the target for ``settling_time``.
    onset_threshold : fraction of the peak speed that marks the movement (default 0.05).
    rest_fraction : fraction of the peak speed below which a speed minimum ends the window.
    peak_fraction, peak_prominence : fractions of the peak speed for ``speed_peaks``.

    Definitions (over the movement window ``[on, off]``, ``T = t_off - t_on``,
    ``D = x_off - x_on``):

    * ``final_error = |x(t_end) - target|``
    * ``settling_time = t_s - t[0]`` with ``t_s`` the first sample after which
      ``|x - target| <= settle_tol`` at every later sample (target based; NaN if never settled)
    * ``overshoot = max(0, max_t (x - target) . u)``, ``u`` the unit vector from ``x(t[0])`` to
      the target (NaN when the hand starts on the target)
    * ``path_length_ratio = sum |x_{i+1} - x_i| / |D|``
    * ``linearity_index = max_i |(x_i - x_on) - ((x_i - x_on) . e) e| / |D|``, ``e = D / |D|``
    * ``peak_mean_speed_ratio = v_peak / (int v dt / T)``
    * ``peak_time_fraction = (t_peak - t_on) / T``
    * ``minjerk_rmse = sqrt(mean_i (v_i - v_mj(t_i))^2) / (1.875 |D| / T)``, ``v_mj`` the
      minimum-jerk speed of amplitude ``|D|`` and duration ``T`` starting at ``t_on``
    * ``ldlj``, ``ldlj_speed``, ``sparc``: see ``smoothness.py``

    Instances with any non-finite position or target get NaN in every float score and -1 in
    ``speed_peaks``. A hand that never moves (peak speed below ``MIN_PEAK_SPEED`` = 1 um/s) gets
    NaN shape measures and 0 speed peaks.
    """
    hand = np.asarray(hand, dtype=float)
    if hand.ndim != 3 or hand.shape[2] not in (2, 3):
        raise InputError("hand", hand.shape, "must have shape (N, F, D) with D = 2 or 3")
    n, frames, dims = hand.shape
    t = check_time(t, frames)
    target = np.broadcast_to(np.asarray(target, dtype=float), (n, dims)) if np.ndim(target) == 1 \
        else np.asarray(target, dtype=float)
    if target.shape != (n, dims):
        raise InputError("target", target.shape, f"must have shape ({n}, {dims}) or ({dims},)")
    windows = _window_spec(movement_window, n)

    out = {name: np.full(n, np.nan) for name in REACH_SCORE_DOCS}
    for name in _INT_SCORES:
        out[name] = np.full(n, -1, dtype=np.int64)
    finite = np.flatnonzero(np.isfinite(hand).all(axis=(1, 2)) & np.isfinite(target).all(axis=1))
    _reuse_freed_memory()
    for begin in range(0, finite.size, CHUNK):  # diverged instances keep the NaN / -1 fill
        rows = finite[begin : begin + CHUNK]
        if rows[-1] - rows[0] == rows.size - 1:  # consecutive: a view instead of a copy
            rows = slice(rows[0], rows[-1] + 1)
        scores = score_batch(
            t, hand[rows], target[rows], windows if isinstance(windows, str) else windows[rows],
            settle_tol=settle_tol, onset_threshold=onset_threshold, rest_fraction=rest_fraction,
            peak_fraction=peak_fraction, peak_prominence=peak_prominence,
        )
        for name, values in scores.items():
            out[name][rows] = values
    return out


def _reuse_freed_memory() -> None:
    """Let the allocator keep the chunks' temporaries for reuse instead of fresh pages.

    glibc's malloc returns blocks above its mmap threshold (128 kB at first) to the system on
    free and trims the heap above twice that, so each chunk's arrays (0.1-2 MB each) would be
    new, zero-filled pages: about 11 page faults per instance and 40 % more time. Freeing one
    block of 24 MB raises the thresholds for good (malloc sets them from the largest freed
    block below 32 MB: 24 MB, and 48 MB for the trim); the block itself is never touched, so it
    costs no memory. Harmless with other allocators.
    """
    np.empty(24 << 20, dtype=np.uint8)


def _window_spec(movement_window, n: int):
    """``"detect"``, ``"threshold"`` or an (n, 2) array of ``(t_on, t_off)``."""
    if movement_window is None:
        return "detect"
    if isinstance(movement_window, str):
        if movement_window == "threshold":
            return movement_window
        raise InputError("movement_window", movement_window,
                         "must be None, 'threshold', (t_on, t_off) or an (N, 2) array")
    w = np.asarray(movement_window, dtype=float)
    if w.shape == (2,):
        w = np.broadcast_to(w, (n, 2))
    if w.shape != (n, 2) or np.any(w[:, 1] <= w[:, 0]):
        raise InputError("movement_window", movement_window,
                         f"must be (t_on, t_off) or an ({n}, 2) array with t_off > t_on")
    return w


def movement_window_indices(
    t, position, onset_threshold: float = 0.05, rest_fraction: float | None = 0.01
) -> tuple[int, int]:
    """Onset and offset sample indices (inclusive) of the movement (see the module docstring).

    ``rest_fraction=None`` returns the bare threshold crossings. ``(-1, -1)`` if the hand never
    moves (peak speed below ``MIN_PEAK_SPEED``).
    """
    position = np.asarray(position, dtype=float)
    position = position[:, None] if position.ndim == 1 else position
    v = speed(t, position)
    peak = float(np.max(v))
    if not peak >= MIN_PEAK_SPEED:
        return -1, -1
    moving = np.nonzero(v >= onset_threshold * peak)[0]
    if rest_fraction is None:
        return int(moving[0]), int(moving[-1])
    steps = np.sqrt(np.sum(np.diff(position, axis=0) ** 2, axis=1)) / np.diff(t)
    rest, last_step = rest_fraction * peak, steps.size - 1

    def at_rest(j: int, outward: int) -> bool:  # step j is a local minimum below the rest level
        return steps[j] <= rest and steps[j + outward] >= steps[j]

    j = max(moving[0] - 1, 0)  # the step that ends at the first crossing
    while j > 0 and not at_rest(j, -1):
        j -= 1
    onset = j + 1 if j > 0 else 0
    j = min(moving[-1], last_step)  # the step that starts at the last crossing
    while j < last_step and not at_rest(j, +1):
        j += 1
    offset = j if j < last_step else last_step + 1
    return int(onset), int(offset)


# ----------------------------------------------------------------------------------------------
# fit to a user-supplied reference trajectory


def reference_rmse(t, hand, ref_t, ref_hand) -> np.ndarray:
    """RMSE (m) of each hand trajectory against a reference trajectory, shape (N,).

    The reference ``(ref_t (R,), ref_hand (R, D))`` is resampled onto ``t`` by linear
    interpolation, per coordinate; frames of ``t`` outside ``[ref_t[0], ref_t[-1]]`` are left out
    (no extrapolation). ``RMSE = sqrt( mean_i |x_i - x_ref(t_i)|^2 )``. Diverged instances get NaN.
    """
    hand = np.asarray(hand, dtype=float)
    if hand.ndim != 3:
        raise InputError("hand", hand.shape, "must have shape (N, F, D)")
    t = np.asarray(t, dtype=float)
    if t.shape != (hand.shape[1],):
        raise InputError("t", t.shape, f"must have shape ({hand.shape[1]},)")
    ref_t, ref_hand = _check_reference(ref_t, ref_hand, "ref_t", "ref_hand")
    if ref_hand.shape[1] != hand.shape[2]:
        raise InputError("ref_hand", ref_hand.shape,
                         f"has {ref_hand.shape[1]} coordinates but hand has {hand.shape[2]}")
    inside = (t >= ref_t[0]) & (t <= ref_t[-1])
    if not np.any(inside):
        raise InputError("ref_t", (ref_t[0], ref_t[-1]), "does not overlap the times t")
    resampled = np.stack([np.interp(t[inside], ref_t, ref_hand[:, k])
                          for k in range(ref_hand.shape[1])], axis=1)
    out = np.full(hand.shape[0], np.nan)
    for i in range(hand.shape[0]):
        error = hand[i, inside] - resampled
        if np.all(np.isfinite(error)):
            out[i] = np.sqrt(np.mean(np.sum(error**2, axis=1)))
    return out


def _check_reference(ref_t, ref_hand, t_field: str, hand_field: str):
    ref_t, ref_hand = np.asarray(ref_t, dtype=float), np.asarray(ref_hand, dtype=float)
    if ref_t.ndim != 1 or ref_t.size < 2:
        raise InputError(t_field, ref_t.shape, "must be a 1-D array of at least 2 times")
    if ref_hand.ndim != 2 or ref_hand.shape[0] != ref_t.size or ref_hand.shape[1] not in (2, 3):
        raise InputError(hand_field, ref_hand.shape, f"must have shape ({ref_t.size}, 2 or 3)")
    if not np.all(np.isfinite(ref_t)):
        raise InputError(t_field, ref_t, "contains NaN or infinity")
    for k, axis in enumerate("xyz"[: ref_hand.shape[1]]):
        bad = np.nonzero(~np.isfinite(ref_hand[:, k]))[0]
        if bad.size:
            raise InputError(axis, ref_hand[bad[0], k], f"is not finite at sample {bad[0]} (0-based)")
    if np.any(np.diff(ref_t) <= 0):
        raise InputError(t_field, ref_t, "must be strictly increasing")
    return ref_t, ref_hand


def load_reference_trajectory(path) -> tuple[np.ndarray, np.ndarray]:
    """Read a reference hand trajectory; returns ``(t (R,), hand (R, D))``.

    Formats (units: seconds and metres):

    * ``.csv`` -- a header row naming the columns ``t, x, y`` or ``t, x, y, z`` in that order,
      then one row per sample.
    * ``.npz`` -- arrays ``t`` (R,) and ``hand`` (R, 2 or 3).

    Raises :class:`InputError` naming the field: ``path`` (missing file, unknown suffix),
    ``columns`` (wrong header), ``t`` / ``x`` / ``y`` / ``z`` (not a number, NaN, time not
    strictly increasing), ``hand`` (wrong shape, missing key).
    """
    path = Path(path)
    if not path.is_file():
        raise InputError("path", str(path), "no such file")
    suffix = path.suffix.lower()
    if suffix == ".npz":
        with np.load(path) as data:
            for key in ("t", "hand"):
                if key not in data:
                    raise InputError(key, sorted(data.keys()), f"missing array '{key}' in {path}")
            t, hand = data["t"], data["hand"]
        return _check_reference(t, hand, "t", "hand")
    if suffix != ".csv":
        raise InputError("path", str(path), "must end in .csv or .npz")

    with open(path, newline="") as f:
        rows = [row for row in csv.reader(f) if row and any(cell.strip() for cell in row)]
    if not rows:
        raise InputError("path", str(path), "is empty")
    header = [cell.strip().lower() for cell in rows[0]]
    if header not in (["t", "x", "y"], ["t", "x", "y", "z"]):
        raise InputError("columns", rows[0], "the header must be t,x,y or t,x,y,z")
    values = np.empty((len(rows) - 1, len(header)))
    for r, row in enumerate(rows[1:]):
        if len(row) != len(header):
            raise InputError("columns", row, f"row {r + 1} has {len(row)} values, "
                             f"expected {len(header)}")
        for c, cell in enumerate(row):
            try:
                values[r, c] = float(cell)
            except ValueError:
                raise InputError(header[c], cell, f"is not a number at row {r + 1}") from None
    return _check_reference(values[:, 0], values[:, 1:], "t", "hand")
