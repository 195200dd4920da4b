"""The reach scores of a whole batch at once: array operations over the instance axis.

:func:`score_batch` computes every score of :func:`warp_ep.scores.score_reach` for a chunk of
finite trajectories. There is no loop over instances: each instance's own movement window
``[on, off]`` (onset and offset sample) is a mask over the frame axis and sums over a window are
masked sums; the only loops are over time samples (the walks of the speed-peak test) and over
the few FFT lengths of SPARC. The definitions are those of the single-trajectory code
(``movement_window_indices`` and ``smoothness.py``, looped over instances in
``tests/reach_reference.py``); the equations are repeated below.

Exactness. Element-wise arithmetic is the single-trajectory code's, operation for operation and
in the same order (a sum over the coordinates is ``(x0 + x1) + x2`` as ``np.sum`` does it;
derivatives are ``np.gradient``'s formulas), so speeds, distances, derivatives and every
discrete decision -- window ends, settling sample, speed peaks -- are bit for bit the same. Sums
over a window (integrals, path length, mean) are sums over the whole frame axis with zeros
outside the window, and the distance from the chord is a cross product instead of a BLAS
projection: these differ from the single-trajectory numbers by rounding only (about 1e-16
relative). SPARC's spectrum is a chirp transform instead of one long FFT (:func:`sparc_batch`),
equal to about 1e-15, so its band edges are the same unless a spectral bin lies within 1e-15 of
the 5 % threshold. A row's numbers depend on that row alone, never on the rest of the batch:
sums over frames always add frame after frame (:func:`_sum_frames`), and no BLAS product (whose
rounding can depend on the matrix shape) is used.

Layout: time-major. Positions are one (D, F, n) array (coordinate, frame, instance) and per-frame
quantities (F, n), so differences along time are differences of contiguous rows and sums over
coordinates are sums of planes.
"""

from __future__ import annotations

import functools

import numpy as np

from .smoothness import MINJERK_PEAK_MEAN_RATIO, spacing

#: a peak speed below this (m/s) means the hand never moved
MIN_PEAK_SPEED = 1e-6


# ----------------------------------------------------------------------------------------------
# small helpers (arrays are time-major: frames on axis -2 of positions, axis 0 of the rest)


def _sum_sq(a) -> np.ndarray:
    """``sum_k a_k^2`` over the first axis (coordinates; or a list of planes), in the order of
    ``np.sum(a**2, axis=-1)``."""
    total = a[0] * a[0]
    for plane in a[1:]:
        total += plane * plane
    return total


def _norm(a: np.ndarray) -> np.ndarray:
    """Euclidean norm over the first axis, ``sqrt(sum_k a_k^2)``."""
    return np.sqrt(_sum_sq(a))


def _minus(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``a_k - b_k`` for positions ``a`` (D, F, n) and one point per column ``b`` (D, n), plane by
    plane (numpy broadcasts over a middle axis much more slowly)."""
    out = np.empty_like(a)
    for k in range(a.shape[0]):
        np.subtract(a[k], b[k], out=out[k])
    return out


def _gradient(a: np.ndarray, step) -> np.ndarray:
    """``np.gradient`` along the frame axis (-2): ``(a_{i+1} - a_{i-1}) / (2 dt)`` inside,
    ``(a_1 - a_0) / dt`` and ``(a_{F-1} - a_{F-2}) / dt`` at the ends (same operations as
    ``np.gradient``, written out for a scalar step; a times array goes to ``np.gradient``)."""
    if np.ndim(step):
        return np.gradient(a, step, axis=-2)
    out = np.empty_like(a)
    inner = out[..., 1:-1, :]
    np.subtract(a[..., 2:, :], a[..., :-2, :], out=inner)
    inner /= 2.0 * step
    for edge, (hi, lo) in ((0, (1, 0)), (-1, (-1, -2))):
        np.subtract(a[..., hi, :], a[..., lo, :], out=out[..., edge, :])
        out[..., edge, :] /= step
    return out


def _last_true(mask: np.ndarray) -> np.ndarray:
    """Index of the last True along axis 0 (meaningless where there is none)."""
    return mask.shape[0] - 1 - np.argmax(mask[::-1], axis=0)


def _sum_frames(y: np.ndarray) -> np.ndarray:
    """Sum over the frames (axis 0) in sequence, ``(y_0 + y_1) + ...``, whatever the batch size.

    ``np.sum(axis=0)`` adds row after row when there are several columns but sums a lone column
    pairwise; that one goes through ``cumsum``, so that an instance's numbers never depend on
    its batch.
    """
    return np.sum(y, axis=0) if y.shape[1] > 1 else np.cumsum(y, axis=0)[-1]


def _masked(y: np.ndarray, mask: np.ndarray) -> np.ndarray:
    """``y`` where ``mask``, 0 elsewhere: a product (faster than ``np.where``) when every ``y`` is
    finite, which its sum being finite shows."""
    with np.errstate(over="ignore", invalid="ignore"):
        finite = np.isfinite(np.sum(y))
    return y * mask if finite else np.where(mask, y, 0.0)


def window_trapezoid(y: np.ndarray, dt: np.ndarray, pairs: np.ndarray) -> np.ndarray:
    """Trapezoidal integral over each column's window: ``sum_i (y_i + y_{i+1}) / 2 dt_i``.

    ``y`` is (F, n), ``dt = diff(t)`` (F - 1,), ``pairs`` (F - 1, n) marks the steps ``i -> i+1``
    inside the window.
    """
    return _sum_frames(_masked((y[1:] + y[:-1]) * dt[:, None], pairs)) / 2.0


# ----------------------------------------------------------------------------------------------
# movement window


def detected_windows(v, peak, step_speed, onset_threshold, rest_fraction):
    """Onset and offset sample (inclusive) of every column; ``-1`` where the hand never moved.

    ``v`` (F, n) is the speed, ``peak`` its maximum, ``step_speed`` (F - 1, n) the step speeds
    ``s_j = |x_{j+1} - x_j| / dt``. The threshold crossings are the first and last samples with
    ``v >= onset_threshold * v_peak``; with ``rest_fraction=None`` they are the window. Otherwise
    the onset is ``j + 1`` for the last step ``1 <= j <= first - 1`` that is a local minimum below
    the rest level, ``s_j <= rest_fraction * v_peak`` and ``s_{j-1} >= s_j`` (0 if none), and the
    offset the first step ``last <= j < F - 2`` with ``s_j <= rest`` and ``s_{j+1} >= s_j``
    (``F - 1`` if none): ``movement_window_indices``' outward walks, as masks.
    """
    moving = v >= onset_threshold * peak
    first, last = np.argmax(moving, axis=0), _last_true(moving)
    if rest_fraction is None:
        on, off = first, last
    else:
        s = step_speed
        j = np.arange(s.shape[0])[:, None]
        low = s <= rest_fraction * peak
        rest_before = np.zeros_like(low)  # step j ends a rest, seen walking backwards
        rest_before[1:] = low[1:] & (s[:-1] >= s[1:])
        rest_before &= j <= np.maximum(first - 1, 0)
        on = np.where(rest_before.any(axis=0), _last_true(rest_before) + 1, 0)
        rest_after = np.zeros_like(low)  # ... walking forwards
        rest_after[:-1] = low[:-1] & (s[1:] >= s[:-1])
        rest_after &= j >= np.minimum(last, s.shape[0] - 1)
        off = np.where(rest_after.any(axis=0), np.argmax(rest_after, axis=0), s.shape[0])
    moved = peak >= MIN_PEAK_SPEED
    return np.where(moved, on, -1), np.where(moved, off, -1)


def explicit_windows(t, times):
    """Window samples of ``(t_on, t_off)`` rows: the first ``t_i >= t_on``, the last ``<= t_off``."""
    return np.searchsorted(t, times[:, 0]), np.searchsorted(t, times[:, 1], side="right") - 1


def _window_mask(on, off, frames: int) -> np.ndarray:
    """(F, n) mask of the frames ``on <= i <= off`` of each column."""
    i = np.arange(frames)[:, None]
    return (i >= on) & (i <= off)


# ----------------------------------------------------------------------------------------------
# speed peaks


def count_speed_peaks_batch(v, on, off, *, height_fraction: float = 0.1,
                            min_prominence: float = 0.02, v_peak=None) -> np.ndarray:
    """``count_speed_peaks(v[on[i]:off[i] + 1, i])`` for every column ``i`` of a speed (F, n).

    A peak is a local maximum of the window's speed (a plateau counts once; one touching a window
    end never counts) with height ``>= height_fraction * v_peak`` and prominence ``>=
    min_prominence * v_peak``, ``v_peak`` the window maximum. The prominence is ``v_i -
    max(min v[l..i], min v[i..r])``, ``l`` (``r``) the nearest sample before (after) ``i`` higher
    than ``v_i``, or the window end. The test "prominence ``>= p``" is done as: on either side,
    walking away from the peak, a sample with ``v_i - v_j >= p`` comes before a higher one. That
    is the same test in floating point too, because rounding is monotonic: ``a - max(b, c) =
    min(a - b, a - c)`` and ``a - min_j b_j = max_j (a - b_j)``. Most candidates decide at the
    neighbouring samples (array operations over the whole batch); the rest walk on together,
    one sample per pass (:func:`_walk_finds_drop`). ``v_peak`` may be passed if known.
    """
    frames, n = v.shape
    if v_peak is None:
        v_peak = np.max(_masked(v, _window_mask(on, off, frames)), axis=0)  # v >= 0
    drop = min_prominence * v_peak
    mid = v[1:-1]
    rise, fall = mid - v[:-2], mid - v[2:]  # v_i - v_{i-1}, v_i - v_{i+1} for i = 1 .. F-2
    i = np.arange(1, frames - 1)[:, None]
    candidate = (rise > 0) & (fall >= 0) & ~(mid < height_fraction * v_peak) & (i > on) & (i < off)
    left_ok, right_ok = rise >= drop, fall >= drop
    decided = candidate & (fall > 0) & left_ok & right_ok  # a peak by its neighbours alone
    counts = np.count_nonzero(decided, axis=0)

    # the others (plateaus, or a neighbour within drop): walk away from the peak
    frame, col = np.nonzero(candidate & ~decided)
    frame += 1
    v_flat, flat = v.ravel(), frame * n + col
    first, last = on[col] * n + col, off[col] * n + col
    height, p = v_flat[flat], drop[col]
    plateau = fall[frame - 1, col] == 0
    if plateau.any():  # a plateau is a maximum if the next different sample is lower
        k = np.flatnonzero(plateau)
        after = _next_different(v_flat, flat[k], last[k], n)
        lower = after <= last[k]
        lower[lower] = v_flat[after[lower]] < height[k[lower]]
        keep = np.ones(flat.size, dtype=bool)
        keep[k] = lower
        frame, col, flat, first, last, height, p = (
            a[keep] for a in (frame, col, flat, first, last, height, p))
    # one walk to the right for each, one to the left where the left neighbour did not decide
    prominent = left_ok[frame - 1, col]
    k = np.flatnonzero(~prominent)
    found = _walk_finds_drop(
        v_flat, np.concatenate([flat + n, flat[k] - n]), np.concatenate([last, first[k]]),
        np.repeat([n, -n], [flat.size, k.size]), np.concatenate([height, height[k]]),
        np.concatenate([p, p[k]]))
    prominent[k] = found[flat.size :]
    prominent &= found[: flat.size]
    counts += np.bincount(col[prominent], minlength=n)
    return np.where(v_peak > 0.0, counts, 0).astype(np.int64)


def _walk_finds_drop(v_flat, start, stop, step, height, drop):
    """For each walk (flat indices ``start, start + step, ...`` up to ``stop`` inclusive): does a
    sample with ``height - v >= drop`` come before one with ``v > height``?"""
    found = np.zeros(start.size, dtype=bool)
    live, j = np.arange(start.size), start
    while live.size:
        vj = v_flat[j]
        deep = height - vj >= drop
        found[live[deep]] = True
        go = ~deep & ~(vj > height) & (j != stop)
        live, j, stop, step, height, drop = (a[go] for a in (live, j, stop, step, height, drop))
        j = j + step
    return found


def _next_different(v_flat, start, stop, step):
    """First flat index after ``start`` (by ``step``) whose value differs from ``start``'s, or
    ``stop + step`` if there is none up to ``stop``."""
    j, live = start + step, np.arange(start.size)
    while live.size:
        k = np.minimum(j[live], stop[live])
        live = live[(j[live] <= stop[live]) & (v_flat[k] == v_flat[start[live]])]
        j[live] += step
    return j


# ----------------------------------------------------------------------------------------------
# spectral arc length


def sparc_batch(v_window, length, sample_rate: float, *, pad_levels: int = 4,
                max_cutoff: float = 10.0, amp_threshold: float = 0.05) -> np.ndarray:
    """``sparc`` of each column's window speed; ``v_window`` (F, n) is the speed, 0 outside the
    window, ``length`` (n,) the window lengths ``L``.

    1. ``V(f) = |sum_j v_j exp(-2 pi i f j / f_s)|``, the spectrum of the window's speed
       zero-padded to ``nfft = 2^(ceil(log2 L) + pad_levels)`` points, at the frequencies
       ``f_k = k f_s / nfft <= max_cutoff``; ``V^ = V / V(0)``.
    2. The band: from the first to the last of those frequencies with ``V^ >= amp_threshold``
       (the adaptive cut-off ``f_c`` is the last one).
    3. ``SPARC = -sum_k sqrt((df_k / (f_last - f_first))^2 + (dV^_k)^2)`` over the band.

    Only the ``K`` bins up to ``max_cutoff`` are used, so instead of the ``nfft``-point FFT the
    spectrum comes from Bluestein's chirp transform (:func:`_chirp_kernel`): two FFTs of about
    ``F + K`` points per row, rows grouped by ``nfft``. It equals the long FFT to rounding
    (~1e-15); the window's start only turns the phase, which ``|.|`` drops. The FFT version
    normalises by the maximum over all bins; for a speed (``v >= 0``) that is ``V(0) = sum v``,
    as ``|V(f)| <= sum |v_j|``, and ``V(0)`` is in the band.
    """
    frames, n = v_window.shape
    nfft = (2 ** (np.ceil(np.log2(length)) + pad_levels)).astype(np.int64)
    rows = np.ascontiguousarray(v_window.T)  # (n, F): FFTs and sums along the rows
    out = np.full(n, np.nan)
    sizes = np.unique(nfft)
    for size in sizes:
        g = slice(None) if sizes.size == 1 else np.flatnonzero(nfft == size)
        freq, chirp, kernel = _chirp_kernel(int(size), float(sample_rate), float(max_cutoff),
                                            frames)
        spectrum = np.fft.fft(rows[g] * chirp, kernel.size, axis=1)
        spectrum *= kernel
        y = np.fft.ifft(spectrum, axis=1, out=spectrum)[:, : freq.size]
        magnitude = np.sqrt(y.real**2 + y.imag**2)
        top = magnitude.max(axis=1)
        with np.errstate(divide="ignore", invalid="ignore"):
            magnitude /= top[:, None]
            above = magnitude >= amp_threshold
            lo = np.argmax(above, axis=1)
            hi = freq.size - 1 - np.argmax(above[:, ::-1], axis=1)
            band = slice(0, max(int(hi.max()), 1) + 1)  # no row's band goes further
            freq, magnitude = freq[band], magnitude[:, band]
            arc = np.sqrt((np.diff(freq) / (freq[hi] - freq[lo])[:, None]) ** 2
                          + np.diff(magnitude, axis=1) ** 2)
        k = np.arange(freq.size - 1)
        arc = -np.cumsum(arc * ((k >= lo[:, None]) & (k < hi[:, None])), axis=1)[:, -1]
        out[g] = np.where((top > 0.0) & above.any(axis=1) & (hi > lo), arc, np.nan)
    return out


def _fft_size(need: int) -> int:
    """The smallest ``2^a``, ``3 2^a``, ``5 2^a`` or ``7 2^a`` of at least ``need`` (fast FFTs)."""
    return min(m << max(0, int(np.ceil(np.log2(need / m)))) for m in (1, 3, 5, 7))


@functools.lru_cache(maxsize=16)
def _chirp_kernel(nfft: int, sample_rate: float, max_cutoff: float, frames: int):
    """Bluestein's algorithm for ``X_k = sum_j x_j w^(jk)``, ``w = exp(-2 pi i / nfft)``, at the
    bins ``k < K`` with ``f_k = k f_s / nfft <= max_cutoff``, for ``j < frames``.

    With ``jk = (j^2 + k^2 - (k - j)^2) / 2``, ``|X_k| = |sum_j (x_j c_j) b_(k-j)|``, ``c_j =
    exp(-i pi j^2 / nfft)`` and ``b_m = exp(i pi m^2 / nfft)``: a convolution, done as a circular
    one of ``M >= frames + K - 1`` points. Returns the frequencies ``f_k``, ``c`` (frames,) and
    ``FFT_M(b)`` (M,), with ``b_m`` at index ``m mod M`` for ``-(frames - 1) <= m < K``.
    """
    freq = np.arange(nfft // 2 + 1) * (sample_rate / nfft)
    freq = freq[freq <= max_cutoff]
    size = _fft_size(frames + freq.size - 1)
    j = np.arange(frames)
    chirp = np.exp(-1j * np.pi / nfft * (j * j % (2 * nfft)))  # exact phase reduction
    m = np.arange(-(frames - 1), freq.size)
    kernel = np.zeros(size, dtype=complex)
    kernel[m % size] = np.exp(1j * np.pi / nfft * (m * m % (2 * nfft)))
    return freq, chirp, np.fft.fft(kernel)


# ----------------------------------------------------------------------------------------------
# the scores


def score_batch(t, hand, target, windows, *, settle_tol, onset_threshold, rest_fraction,
                peak_fraction, peak_prominence) -> dict[str, np.ndarray]:
    """Every reach score of a batch of FINITE trajectories ``hand`` (n, F, D), targets (n, D).

    ``windows`` is ``"detect"``, ``"threshold"`` or an (n, 2) array of ``(t_on, t_off)``. Returns
    ``{name: (n,)}``; the window scores are NaN (0 speed peaks) where there is no movement window
    of at least 4 samples. Definitions: ``score_reach``.
    """
    n = hand.shape[0]
    step, dt = spacing(t), np.diff(t)
    x = np.ascontiguousarray(hand.transpose(2, 1, 0))  # (D, F, n)
    velocity = _gradient(x, step)
    v = _norm(velocity)
    peak = np.max(v, axis=0)
    to_target = _minus(x, target.T)
    distance = _norm(to_target)
    out = {name: np.full(n, np.nan) for name in _WINDOW_SCORES}
    out.update(final_error=distance[-1], peak_speed=peak,
               settling_time=settling_time(t, distance, settle_tol),
               overshoot=overshoot(x, to_target, target))

    step_length = _norm(np.diff(x, axis=1))
    if isinstance(windows, str):
        rest = None if windows == "threshold" else rest_fraction
        on, off = detected_windows(v, peak, step_length / dt[:, None], onset_threshold, rest)
    else:
        on, off = explicit_windows(t, windows)
    valid = (on >= 0) & (off - on >= 3)
    out["speed_peaks"] = np.zeros(n, dtype=np.int64)
    if not valid.any():
        return out
    r = slice(None) if valid.all() else np.flatnonzero(valid)
    scores = window_scores(t, dt, step, x[:, :, r], velocity[:, :, r], v[:, r], step_length[:, r],
                           on[r], off[r], peak_fraction, peak_prominence)
    for name, values in scores.items():
        out[name][r] = values
    return out


#: the scores over the movement window
_WINDOW_SCORES = ("path_length_ratio", "linearity_index", "peak_mean_speed_ratio",
                  "peak_time_fraction", "minjerk_rmse", "ldlj", "ldlj_speed", "sparc",
                  "movement_time", "onset_time")


def settling_time(t, distance, tol):
    """``t_s - t[0]``, ``t_s`` the sample after the last one farther than ``tol`` from the target;
    0 if none is farther, NaN if the last frame is."""
    outside = distance > tol
    last = _last_true(outside)
    settled = np.where(last < t.size - 1, t[np.minimum(last + 1, t.size - 1)] - t[0], np.nan)
    return np.where(outside.any(axis=0), settled, 0.0)


def overshoot(x, to_target, target):
    """``max(0, max_t (x - target) . u)``, ``u`` the unit vector from ``x(t[0])`` to the target
    (NaN if the hand starts on the target)."""
    start_to_target = target.T - x[:, 0]
    reach_length = _norm(start_to_target)
    with np.errstate(invalid="ignore", divide="ignore"):
        u = start_to_target / reach_length
    past = to_target[0] * u[0]
    for k in range(1, len(u)):
        past += to_target[k] * u[k]
    return np.where(reach_length > 0.0, np.maximum(0.0, np.max(past, axis=0)), np.nan)


def window_scores(t, dt, step, x, velocity, v, step_length, on, off, peak_fraction,
                  peak_prominence) -> dict[str, np.ndarray]:
    """The scores over each column's window ``[on, off]`` (at least 4 samples); ``velocity`` is
    ``np.gradient`` of the positions ``x`` (D, F, n), ``v`` its norm."""
    frames, n = v.shape
    cols = np.arange(n)
    inside = _window_mask(on, off, frames)
    pairs = inside[1:] & inside[:-1]
    duration = t[off] - t[on]
    v_window = _masked(v, inside)
    v_peak = np.max(v_window, axis=0)
    i_peak = np.where(v_peak > 0.0, np.argmax(v_window, axis=0), on)  # first maximum
    scores = {"movement_time": duration, "onset_time": t[on]}
    scores["speed_peaks"] = count_speed_peaks_batch(
        v, on, off, height_fraction=peak_fraction, min_prominence=peak_prominence, v_peak=v_peak)
    chord = x[:, off, cols] - x[:, on, cols]
    chord_length = _norm(chord)
    with np.errstate(invalid="ignore", divide="ignore"):
        scores["peak_mean_speed_ratio"] = v_peak / (window_trapezoid(v, dt, pairs) / duration)
        scores["peak_time_fraction"] = (t[i_peak] - t[on]) / duration
        scores["ldlj_speed"] = ldlj_speed_batch(v, step, dt, pairs, duration, v_peak)
        scores["sparc"] = sparc_batch(v_window, off - on + 1, 1.0 / (t[1] - t[0]))
        moved = chord_length > 0.0
        for name in _CHORD_SCORES:
            scores[name] = np.full(n, np.nan)
        if moved.any():
            m = slice(None) if moved.all() else np.flatnonzero(moved)
            chord_scores = _chord_scores(
                t, dt, step, x[:, :, m], velocity[:, :, m], v[:, m], step_length[:, m], on[m],
                inside[:, m], pairs[:, m], chord[:, m], chord_length[m], duration[m])
            for name, values in chord_scores.items():
                scores[name][m] = values
    return scores


#: the window scores that need a chord ``D = x_off - x_on`` of non-zero length
_CHORD_SCORES = ("path_length_ratio", "linearity_index", "minjerk_rmse", "ldlj")


def _chord_scores(t, dt, step, x, velocity, v, step_length, on, inside, pairs, chord,
                  chord_length, duration) -> dict[str, np.ndarray]:
    """``path_length_ratio = sum |x_{i+1} - x_i| / |D|``, ``linearity_index = max |r - (r . e) e|
    / |D|`` with ``r = x - x_on`` and ``e = D / |D|``, ``minjerk_rmse``, ``ldlj``.

    The distance from the chord is computed as ``|r x e|`` (the same for a unit ``e``; in 2-D
    ``|r_0 e_1 - r_1 e_0|``), equal to the projection form to rounding; ``max_i sqrt(a_i) =
    sqrt(max_i a_i)``, so one square root per column.
    """
    e = chord / chord_length
    r = _minus(x, x[:, on, np.arange(x.shape[2])])
    if len(e) == 2:
        across2 = r[0] * e[1] - r[1] * e[0]
        across2 *= across2
    else:
        across2 = _sum_sq([r[(k + 1) % 3] * e[(k + 2) % 3] - r[(k + 2) % 3] * e[(k + 1) % 3]
                           for k in range(3)])
    return {
        "path_length_ratio": _sum_frames(_masked(step_length, pairs)) / chord_length,
        "linearity_index": np.sqrt(np.max(_masked(across2, inside), axis=0)) / chord_length,
        "minjerk_rmse": minjerk_rmse_batch(t, v, on, inside, chord_length, duration),
        "ldlj": ldlj_batch(velocity, step, dt, pairs, duration, _sum_sq(chord)),
    }


def minjerk_rmse_batch(t, v, on, inside, amplitude, duration):
    """``sqrt(mean_window (v - v_mj)^2) / (1.875 |D| / T)``, ``v_mj = (|D| / T) 30 tau^2 (1 -
    tau)^2`` the minimum-jerk speed, ``tau = (t - t_on) / T`` (in [0, 1] inside the window)."""
    tau = (t[:, None] - t[on]) / duration
    reference = (np.abs(amplitude) / duration) * 30 * tau**2 * (1 - tau) ** 2
    mean2 = _sum_frames(_masked((v - reference) ** 2, inside)) / np.sum(inside, axis=0)
    return np.sqrt(mean2) / (MINJERK_PEAK_MEAN_RATIO * amplitude / duration)


def ldlj_batch(velocity, step, dt, pairs, duration, amplitude2):
    """``LDLJ = -ln(T^5 / |D|^2 int_window |x'''|^2 dt)``; jerk by three ``np.gradient`` of the
    whole trajectory (the window edges get central differences; the first one is ``velocity``);
    NaN if a factor is 0."""
    jerk = _gradient(_gradient(velocity, step), step)
    integral = window_trapezoid(_sum_sq(jerk), dt, pairs)
    ok = (amplitude2 > 0.0) & (integral > 0.0)
    return np.where(ok, -np.log(duration**5 / amplitude2 * integral), np.nan)


def ldlj_speed_batch(v, step, dt, pairs, duration, v_peak):
    """``LDLJ_v = -ln(T^3 / v_peak^2 int_window (d^2 v / dt^2)^2 dt)``; NaN if a factor is 0."""
    second = _gradient(_gradient(v, step), step)
    integral = window_trapezoid(second * second, dt, pairs)
    ok = (v_peak > 0.0) & (integral > 0.0)
    return np.where(ok, -np.log(duration**3 / v_peak**2 * integral), np.nan)
