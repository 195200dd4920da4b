"""Comparing walks that rounding alone sets apart: before the first touchdown trajectory by
trajectory, after it by the statistics of the gait over a population of walkers.

Every touchdown, and every stick-slip switch of a loaded foot, amplifies round-off: two paths
that differ only in how they round (the lane and the scalar kernel, float32 and float64, CPU
and GPU, one x86-64 CPU's FMA contraction and another's) part trajectory by trajectory within
a few impacts, by an amount that depends on the CPU. Before the first contact the motion is
smooth and they agree to their precision; after it they must still walk alike, which is what
these statistics hold, each as the difference of the population means.

Tolerances (``GAIT_TOLERANCE``) are about three times the largest difference that rounding
alone made, measured on 16 walkers (``perturbed_walkers(16)``) over 4 s at dt = 0.5 ms in 20
round-off realizations (speed0 or c_d scaled by 1 + k 1e-6), between the scalar float32 and
float64 paths and between the lane and the scalar float64 paths (40 differences of the
population means; AMD EPYC, AVX2 with FMA). The last column is what a 10 % change in the lane
path alone moved (mean over 10 realizations):

===============  ===================  =========  ==========================================
statistic        largest difference   tolerance  10 % change in the lane path
===============  ===================  =========  ==========================================
speed            1.7e-3 m/s           5e-3       stiffer floor -1.7e-3, larger push +1.6e-3
cadence          3.0 steps/min        9          longer hold times -12
stance_fraction  0.015                0.045
stride_length    0.010 m              0.03       longer hold times +0.033
ankle_rmse       0.012 deg            0.036      larger push -0.028
pelvis_height    7.2e-6 m             2.5e-5     stiffer floor +2.2e-4, larger push -1.2e-5
===============  ===================  =========  ==========================================

The gait is locked to the EP hold times and the balance rule absorbs small changes, so most
statistics move little with the physics: a 10 % stiffer floor shows in the pelvis height (the
feet sink less: nine tolerances), a 10 % larger push stays inside the noise (its ankle
signature reaches the tolerance), half again as large a push, or none, fails the speed (by
twice its tolerance) and the ankle RMSE. Step counts: a heel strike near the end of the
run, or a swing foot brushing the floor for 20 ms or more (counted as a heel strike), moves a
walker's count by one, rarely two (measured: 2 in 1 of the 640 walkers compared over 4 s, and
in 1 of 110 over 3 s; at most 3 of 16 walkers differing at all; 10 % longer hold times: 13
of 16)."""

import numpy as np

from warp_ep.batch import RUNNING
from warp_ep.walk import WALK_PARAMS

#: statistic -> largest allowed difference of the population means (see the module docstring)
GAIT_TOLERANCE = {
    "speed": 5e-3,  # m/s
    "cadence": 9.0,  # steps/min
    "stance_fraction": 0.045,
    "stride_length": 0.03,  # m
    "ankle_rmse": 0.036,  # deg
    "pelvis_height": 2.5e-5,  # m
}
#: a walker's heel strike count may differ by this many ...
STEPS_PER_WALKER = 2
#: ... and the mean absolute difference over the population by this much
STEPS_MEAN = 0.5
#: the pelvis height is averaged from this time on (after the start-up), s
SETTLED_FROM = 1.0


def perturbed_walkers(N=11, seed=1):
    """The shipped walking parameters (sweeps/walk_defaults.json) in instance 0, the
    others with start speed, foot placement gain, swing angle and push perturbed by ~3 % and
    shorter least swing times (down to 80 ms), so that their reach phases end on the swing
    foot's touchdown rather than on time."""
    rng = np.random.default_rng(seed)
    params = {k: WALK_PARAMS[k][0] * (1 + 0.03 * rng.standard_normal(N))
              for k in ("speed0", "c_d", "swing_hip", "push")}
    params["min_swing_time"] = np.linspace(WALK_PARAMS["min_swing_time"][0], 0.08, N)
    for name, values in params.items():
        values[0] = WALK_PARAMS[name][0]
    return params


def gait_statistics(walk) -> dict:
    """Per-walker gait statistics of a :class:`warp_ep.walk.WalkRun`: its scores (steps,
    speed, cadence, stance fraction, stride length, ankle RMSE against the normative curve,
    status) and the mean pelvis height (slide z of the base) from ``SETTLED_FROM`` on."""
    stats = {name: np.asarray(walk.scores[name], dtype=float) for name in
             ("steps", "speed", "cadence", "stance_fraction", "stride_length", "ankle_rmse")}
    stats["status"] = np.asarray(walk.trajectory.status)
    z = walk.trajectory.q[:, :, walk.model.dof_index("base_z")]
    stats["pelvis_height"] = z[:, walk.trajectory.t >= SETTLED_FROM].mean(axis=1)
    return stats


def assert_same_gait(walk, ref):
    """Both populations walk the whole run (status RUNNING), take the same number of steps
    within ``STEPS_PER_WALKER`` per walker and ``STEPS_MEAN`` on average, and every
    statistic of ``GAIT_TOLERANCE`` agrees in the population mean."""
    a, b = gait_statistics(walk), gait_statistics(ref)
    assert (b["status"] == RUNNING).all(), b["status"]
    assert (a["status"] == RUNNING).all(), a["status"]
    steps = np.abs(a["steps"] - b["steps"])
    assert steps.max() <= STEPS_PER_WALKER and steps.mean() <= STEPS_MEAN, (a["steps"],
                                                                          b["steps"])
    for name in GAIT_TOLERANCE:
        assert np.isfinite(a[name]).all() and np.isfinite(b[name]).all(), name
    differences = {name: float(np.mean(a[name]) - np.mean(b[name])) for name in GAIT_TOLERANCE}
    for name, tolerance in GAIT_TOLERANCE.items():
        assert abs(differences[name]) <= tolerance, (name, tolerance, differences)


def first_contact_frame(traj) -> int:
    """The first frame at which a contact sphere of any instance carries a force (the number
    of frames if none does)."""
    touching = np.nan_to_num(traj.contact_force).max(axis=(0, 2)) > 0
    return int(np.argmax(touching)) if touching.any() else len(touching)


def assert_same_until_contact(traj, ref, q_tolerance, qd_tolerance, least=5):
    """Two runs recorded every step from the same start in the air: the feet touch the floor
    at the same step (one step either way: a threshold crossing), at least ``least`` steps
    in, and before that q and qd agree within the tolerances. Returns that step."""
    first, first_ref = first_contact_frame(traj), first_contact_frame(ref)
    assert abs(first - first_ref) <= 1, (first, first_ref)
    touch = min(first, first_ref)
    assert least <= touch < len(ref.t) - 1, touch  # some steps in the air, then the landing
    q_error = np.abs(traj.q[:, :touch] - ref.q[:, :touch]).max()
    qd_error = np.abs(traj.qd[:, :touch] - ref.qd[:, :touch]).max()
    assert q_error < q_tolerance and qd_error < qd_tolerance, (q_error, qd_error)
    return touch
