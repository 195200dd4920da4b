"""Speed, smoothness measures and the minimum-jerk reference (pure NumPy).

Every function here works on ONE trajectory (no batch axis): these are the definitions.
``score_reach`` computes the same numbers for a whole batch at once with the array versions in
``reach_batch.py`` (equal to about 1e-15; ``tests/test_scores_batch.py`` checks it).

Sources (see ``REFERENCES.md`` of the project notes):

* Flash T. & Hogan N. (1985) The coordination of arm movements: an experimentally confirmed
  mathematical model. J. Neurosci. 5(7):1688-1703 -- the minimum-jerk profile.
* Balasubramanian S., Melendez-Calderon A., Burdet E. (2012) A robust and sensitive metric for
  quantifying movement smoothness. IEEE Trans. Biomed. Eng. 59(8):2126-2136 -- SPARC's
  predecessor and the speed-based log dimensionless jerk.
* Balasubramanian S., Melendez-Calderon A., Roby-Brami A., Burdet E. (2015) On the analysis of
  movement smoothness. J. NeuroEng. Rehabil. 12:112 -- SPARC and LDLJ as used here.

Reference values for a minimum-jerk movement: LDLJ = -ln 720 = -6.58, speed LDLJ = -5.31 (the
exact value is -ln 204.8 = -5.32), SPARC about -1.40, one speed peak, peak/mean speed 1.875.
"""

from __future__ import annotations

import numpy as np

from ..errors import InputError

#: peak / mean speed of a minimum-jerk movement (Flash & Hogan 1985)
MINJERK_PEAK_MEAN_RATIO = 1.875


# ----------------------------------------------------------------------------------------------
# small helpers


def trapezoid(y: np.ndarray, t: np.ndarray) -> float:
    """Trapezoidal integral ``sum_i (y_i + y_{i+1}) / 2 * (t_{i+1} - t_i)`` of a 1-D signal."""
    y = np.asarray(y, dtype=float)
    return float(np.sum((y[1:] + y[:-1]) * np.diff(t)) / 2.0)


def check_time(t, n_frames: int | None = None, *, rtol: float = 1e-3) -> np.ndarray:
    """Return ``t`` as a float array after checking it is 1-D, finite, increasing and uniform.

    Uniform sampling (every step within ``rtol`` of the median step) is needed by SPARC (an FFT)
    and by the fraction-of-frames measures of gait. Raises :class:`InputError` (field ``t``).
    """
    t = np.asarray(t, dtype=float)
    if t.ndim != 1 or t.size < 3:
        raise InputError("t", t.shape, "must be a 1-D array of at least 3 sample times")
    if n_frames is not None and t.size != n_frames:
        raise InputError("t", t.size, f"has {t.size} samples but the trajectory has {n_frames}")
    if not np.all(np.isfinite(t)):
        raise InputError("t", t, "contains NaN or infinity")
    dt = np.diff(t)
    if np.any(dt <= 0):
        raise InputError("t", t, "must be strictly increasing")
    step = np.median(dt)
    if np.max(np.abs(dt - step)) > rtol * step:
        raise InputError("t", t, "must be uniformly sampled (constant time step)")
    return t


def spacing(t: np.ndarray):
    """The time step as one number when ``t`` is uniform (to 1e-9 relative), else ``t`` itself.

    ``np.gradient`` with a scalar step gives exactly ``(x[i+1] - x[i-1]) / (2 dt)``, so a hand at
    rest has speed exactly 0; with a times array its non-uniform formula leaves ~1e-14 residue.
    """
    t = np.asarray(t, dtype=float)
    step = (t[-1] - t[0]) / (t.size - 1)
    return step if np.max(np.abs(np.diff(t) - step)) <= 1e-9 * step else t


def speed(t: np.ndarray, position: np.ndarray) -> np.ndarray:
    """Speed ``|dx/dt|`` from positions by central differences (one-sided at the two ends).

    ``position`` is (F,) or (..., F, D) with time on axis -2; the result is (F,) or (..., F).
    """
    position = np.asarray(position, dtype=float)
    if position.ndim == 1:
        return np.abs(np.gradient(position, spacing(t)))
    velocity = np.gradient(position, spacing(t), axis=-2)
    return np.sqrt(np.sum(velocity * velocity, axis=-1))


# ----------------------------------------------------------------------------------------------
# minimum-jerk reference (Flash & Hogan 1985)


def minjerk_position(t, start, goal, duration: float, t0: float = 0.0) -> np.ndarray:
    """Minimum-jerk position ``x(t) = x0 + D (10 tau^3 - 15 tau^4 + 6 tau^5)``, ``tau = (t-t0)/T``.

    ``D = goal - start``. ``tau`` is clipped to [0, 1], so the hand rests at ``start`` before
    ``t0`` and at ``goal`` after ``t0 + duration``. ``start`` and ``goal`` are (D,) (or scalars);
    the result is (F, D) (or (F,)).
    """
    tau = np.clip((np.asarray(t, dtype=float) - t0) / duration, 0.0, 1.0)
    shape = 10 * tau**3 - 15 * tau**4 + 6 * tau**5
    start, goal = np.asarray(start, dtype=float), np.asarray(goal, dtype=float)
    return start + (goal - start) * shape[:, None] if start.ndim else start + (goal - start) * shape


def minjerk_speed(t, amplitude: float, duration: float, t0: float = 0.0) -> np.ndarray:
    """Minimum-jerk speed ``v(t) = (|D| / T)(30 tau^2 - 60 tau^3 + 30 tau^4)``, zero outside [0, T].

    Peak ``1.875 |D| / T`` at ``tau = 0.5``.
    """
    tau = (np.asarray(t, dtype=float) - t0) / duration
    inside = (tau >= 0.0) & (tau <= 1.0)
    return np.where(inside, abs(amplitude) / duration * 30 * tau**2 * (1 - tau) ** 2, 0.0)


# ----------------------------------------------------------------------------------------------
# smoothness


def ldlj(t: np.ndarray, position: np.ndarray, window: slice | None = None) -> float:
    """Log dimensionless jerk (position based): ``LDLJ = -ln( (T^5 / |D|^2) * int |x'''|^2 dt )``.

    ``T`` and the displacement ``D`` are those of the samples in ``window`` (default: all). Jerk
    is three central differences of the WHOLE signal, integrated over the window, so the window
    edges get proper central differences. -ln 720 = -6.58 for minimum jerk; lower is less smooth.
    """
    window = window or slice(None)
    position = np.asarray(position, dtype=float)
    position = position[:, None] if position.ndim == 1 else position
    jerk, step = position, spacing(t)
    for _ in range(3):
        jerk = np.gradient(jerk, step, axis=0)
    tw, xw, jw = t[window], position[window], jerk[window]
    duration = tw[-1] - tw[0]
    amplitude2 = float(np.sum((xw[-1] - xw[0]) ** 2))
    integral = trapezoid(np.sum(jw * jw, axis=1), tw)
    if amplitude2 <= 0.0 or integral <= 0.0:
        return float("nan")
    return float(-np.log(duration**5 / amplitude2 * integral))


def ldlj_speed(t: np.ndarray, speed_profile: np.ndarray, window: slice | None = None) -> float:
    """Speed-based log dimensionless jerk (Balasubramanian et al. 2012, 2015).

    ``LDLJ_v = -ln( (T^3 / v_peak^2) * int (d^2 v / dt^2)^2 dt )`` over ``window`` (default: all),
    with ``v`` the speed and ``v_peak`` its maximum in the window. -5.32 for minimum jerk.
    """
    window = window or slice(None)
    step = spacing(t)
    second = np.gradient(np.gradient(speed_profile, step), step)
    tw, vw, sw = t[window], speed_profile[window], second[window]
    duration, peak = tw[-1] - tw[0], float(np.max(vw))
    integral = trapezoid(sw * sw, tw)
    if peak <= 0.0 or integral <= 0.0:
        return float("nan")
    return float(-np.log(duration**3 / peak**2 * integral))


def sparc(
    speed_profile: np.ndarray,
    sample_rate: float,
    *,
    pad_levels: int = 4,
    max_cutoff: float = 10.0,
    amp_threshold: float = 0.05,
) -> float:
    """Spectral arc length, SPARC (Balasubramanian et al. 2015).

    1. ``V(f) = |FFT(v)|`` with zero padding to ``nfft = 2^(ceil(log2 F) + pad_levels)``;
       normalise ``V^(f) = V(f) / V(0)`` (``V(0)`` is the maximum for a non-negative speed).
    2. Adaptive cut-off ``f_c``: the highest frequency ``<= max_cutoff`` Hz at which
       ``V^ >= amp_threshold``; keep the band from 0 to ``f_c``.
    3. ``SPARC = -sum_i sqrt( (df_i / f_c)^2 + (dV^_i)^2 )`` over that band.

    Pass the speed of the movement window only (rest before and after adds nothing useful).
    About -1.40 for minimum jerk; more negative is less smooth.
    """
    v = np.asarray(speed_profile, dtype=float)
    nfft = int(2 ** (np.ceil(np.log2(v.size)) + pad_levels))
    magnitude = np.abs(np.fft.rfft(v, nfft))  # real input: the one-sided spectrum suffices
    freq = np.arange(magnitude.size) * (sample_rate / nfft)
    if magnitude.max() <= 0.0:
        return float("nan")
    magnitude = magnitude / magnitude.max()
    band = freq <= max_cutoff
    freq, magnitude = freq[band], magnitude[band]
    above = np.nonzero(magnitude >= amp_threshold)[0]
    freq, magnitude = freq[above[0] : above[-1] + 1], magnitude[above[0] : above[-1] + 1]
    if freq.size < 2:
        return float("nan")
    cutoff = freq[-1] - freq[0]
    return float(-np.sum(np.sqrt((np.diff(freq) / cutoff) ** 2 + np.diff(magnitude) ** 2)))


def count_speed_peaks(
    speed_profile: np.ndarray, *, height_fraction: float = 0.1, min_prominence: float = 0.02
) -> int:
    """Number of local maxima of the speed with height ``>= height_fraction * v_peak`` and
    prominence ``>= min_prominence * v_peak``.

    A flat-topped maximum counts once; the first and last samples never count. The prominence of a peak is its height above the higher of
    the two lowest points between it and the nearest higher sample on either side (or the signal
    end), as in ``scipy.signal.peak_prominences``; it stops ripple from numerical noise counting.
    """
    v = np.asarray(speed_profile, dtype=float)
    peak_speed = float(np.max(v)) if v.size else 0.0
    if peak_speed <= 0.0:
        return 0
    # collapse runs of equal values so a plateau is one sample
    keep = np.concatenate(([True], v[1:] != v[:-1]))
    w = v[keep]
    inner = np.arange(1, w.size - 1)
    maxima = inner[(w[inner] > w[inner - 1]) & (w[inner] > w[inner + 1])]
    count = 0
    for i in maxima:
        if w[i] < height_fraction * peak_speed:
            continue
        higher_left = np.nonzero(w[:i] > w[i])[0]
        higher_right = np.nonzero(w[i + 1 :] > w[i])[0]
        left = higher_left[-1] if higher_left.size else 0
        right = i + 1 + higher_right[0] if higher_right.size else w.size - 1
        base = max(w[left : i + 1].min(), w[i : right + 1].min())
        if w[i] - base >= min_prominence * peak_speed:
            count += 1
    return count
