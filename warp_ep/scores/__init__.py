"""Scores of simulated movements: stability and human-likeness of reaches and gaits.

Pure NumPy; nothing here imports Warp or the kernels, so scores can be computed on any machine
from saved trajectories. Formulas and reference values: ``REFERENCES.md`` of the project notes.

* :func:`score_reach` -- final error, settling, overshoot, straightness, speed-profile shape,
  smoothness (LDLJ, SPARC) of a batch of hand trajectories.
* :func:`score_gait` -- steps, cadence, stride, stance / double support / flight fractions and
  joint-angle RMSE against normative curves; :func:`foot_slip`.
* :func:`reach_composite`, :func:`gait_composite` -- one number per instance, lower is better.
* ``SCORE_DOCS`` -- score name -> one-line description with units.
"""

from .composite import (
    GAIT_WEIGHTS,
    REACH_WEIGHTS,
    gait_composite,
    gait_composite_terms,
    reach_composite,
    reach_composite_terms,
)
from .gait import GAIT_SCORE_DOCS, foot_slip, heel_strikes, normative_gait_curves, score_gait
from .reach import (
    REACH_SCORE_DOCS,
    load_reference_trajectory,
    movement_window_indices,
    reference_rmse,
    score_reach,
)
from .smoothness import (
    count_speed_peaks,
    ldlj,
    ldlj_speed,
    minjerk_position,
    minjerk_speed,
    sparc,
    speed,
)

#: every score name -> one-line description with units (reach and gait names do not overlap)
SCORE_DOCS: dict[str, str] = {
    **REACH_SCORE_DOCS,
    **GAIT_SCORE_DOCS,
    "reference_rmse": "RMSE of the hand against a reference trajectory file, resampled onto t (m)",
    "foot_slip": "largest horizontal travel of a foot during one contact period (m)",
    "reach_composite": "weighted sum of human-normalised reach deviations (-; lower is better, "
    "inf if diverged)",
    "gait_composite": "weighted sum of human-normalised gait deviations (-; lower is better, "
    "inf if diverged)",
}

__all__ = [
    "SCORE_DOCS",
    "REACH_SCORE_DOCS",
    "GAIT_SCORE_DOCS",
    "REACH_WEIGHTS",
    "GAIT_WEIGHTS",
    "score_reach",
    "reference_rmse",
    "load_reference_trajectory",
    "movement_window_indices",
    "score_gait",
    "foot_slip",
    "heel_strikes",
    "normative_gait_curves",
    "reach_composite",
    "reach_composite_terms",
    "gait_composite",
    "gait_composite_terms",
    "speed",
    "ldlj",
    "ldlj_speed",
    "sparc",
    "count_speed_peaks",
    "minjerk_position",
    "minjerk_speed",
]
