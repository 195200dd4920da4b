"""Tests of the gait scores on hand-made contact patterns and joint-angle curves."""

from __future__ import annotations

import numpy as np
import pytest

from warp_ep.errors import InputError
from warp_ep.scores import (
    GAIT_WEIGHTS,
    foot_slip,
    gait_composite,
    heel_strikes,
    normative_gait_curves,
    score_gait,
)

DT = 1e-3
STRIDE = 1000  # frames per stride: 1.0 s stride time at 1 kHz
FIRST = 100  # frame of the first heel strike of the scored leg
N_FRAMES = FIRST + 4 * STRIDE + 50  # four complete strides
T = np.arange(N_FRAMES) * DT
SPEED = 1.3


def gait_case(stance=600, other_offset=500, angle_offset=0.0, n_frames=N_FRAMES):
    """Synthetic gait: contact patterns in whole frames, pelvis at 1.3 m/s, normative angles.

    The scored foot is down for the first ``stance`` frames of each stride (from its heel strike);
    the other foot the same, ``other_offset`` frames later.
    """
    i = np.arange(n_frames)
    phase = (i - FIRST) % STRIDE  # frames since the scored leg's heel strike
    contact = np.stack([phase < stance, (phase - other_offset) % STRIDE < stance], axis=-1)
    angles = normative_gait_curves(100.0 * phase / STRIDE) + angle_offset
    pelvis = SPEED * i * DT
    return T[:n_frames], angles[None], contact[None], pelvis[None]


def one(scores: dict) -> dict:
    return {name: value[0] for name, value in scores.items()}


def test_normative_table_values_at_the_table_points():
    curves = normative_gait_curves([0.0, 50.0, 90.0, 100.0])
    assert np.allclose(curves[:, 0], [33.5, -7.8, 34.4, 33.5])  # hip
    assert np.allclose(curves[:, 1], [0.4, 3.0, 30.7, 1.0])  # knee
    assert np.allclose(curves[:, 2], [2.0, 16.3, 1.8, 1.7])  # ankle
    assert np.allclose(normative_gait_curves(75.0), (normative_gait_curves(70.0)
                                                     + normative_gait_curves(80.0)) / 2)


def test_heel_strikes_are_rising_edges_only():
    contact = np.array([1, 1, 0, 0, 1, 1, 0, 1], dtype=bool)
    assert heel_strikes(contact).tolist() == [4, 7]


def test_normal_walking_pattern():
    s = one(score_gait(*gait_case()))
    assert s["strides"] == 4
    assert s["steps"] == 5 + 4  # scored foot at 0.1, 1.1, ... 4.1 s; other at 0.6 ... 3.6 s
    assert s["stride_time"] == pytest.approx(1.0, abs=1e-9)
    assert s["cadence"] == pytest.approx(120.0, abs=1e-6)
    assert s["speed"] == pytest.approx(SPEED, rel=1e-9)
    assert s["stride_length"] == pytest.approx(SPEED * 1.0, rel=1e-9)
    assert s["stance_fraction"] == pytest.approx(0.6, abs=1e-12)
    # two double-support periods of 0.1 each
    assert s["double_support_fraction"] == pytest.approx(0.2, abs=1e-12)
    assert s["flight_fraction"] == 0.0
    for name in ("hip_rmse", "knee_rmse", "ankle_rmse", "joint_rmse"):
        assert s[name] < 1e-9, name
    assert np.isnan(s["froude"])


def test_asymmetric_double_support():
    # other foot strikes at 45 %: double support 0.05 after the scored heel strike and 0.15
    # before its toe-off; the total is still 2 (stance - 0.5)
    s = one(score_gait(*gait_case(stance=600, other_offset=450)))
    assert s["double_support_fraction"] == pytest.approx(0.05 + 0.15, abs=1e-12)
    s = one(score_gait(*gait_case(stance=550, other_offset=500)))
    assert s["double_support_fraction"] == pytest.approx(0.1, abs=1e-12)
    assert s["stance_fraction"] == pytest.approx(0.55, abs=1e-12)


def test_angles_offset_by_five_degrees_give_rmse_five():
    s = one(score_gait(*gait_case(angle_offset=5.0)))
    for name in ("hip_rmse", "knee_rmse", "ankle_rmse", "joint_rmse"):
        assert s[name] == pytest.approx(5.0, abs=1e-9), name


def test_angle_error_on_one_joint_pools_into_joint_rmse():
    t, angles, contact, pelvis = gait_case()
    angles = angles.copy()
    angles[..., 1] += 6.0  # knee only
    s = one(score_gait(t, angles, contact, pelvis))
    assert s["knee_rmse"] == pytest.approx(6.0, abs=1e-9)
    assert s["hip_rmse"] < 1e-9
    assert s["joint_rmse"] == pytest.approx(np.sqrt(36.0 / 3), abs=1e-9)


def test_time_shifted_angles_are_penalised():
    t, angles, contact, pelvis = gait_case()
    shifted = np.roll(angles, 100, axis=1)  # 10 % of the cycle late
    s = one(score_gait(t, shifted, contact, pelvis))
    assert s["knee_rmse"] > 10.0


def test_running_pattern_has_flight_and_no_double_support():
    s = one(score_gait(*gait_case(stance=300, other_offset=500)))
    assert s["double_support_fraction"] == 0.0
    assert s["flight_fraction"] == pytest.approx(0.4, abs=1e-12)
    assert s["stance_fraction"] == pytest.approx(0.3, abs=1e-12)


def test_fewer_than_one_stride_gives_nan_stride_measures():
    s = one(score_gait(*gait_case(n_frames=FIRST + STRIDE - 10)))  # one heel strike only
    assert s["strides"] == 0
    assert s["steps"] == 2
    for name in ("stride_time", "stride_length", "speed", "stance_fraction", "joint_rmse"):
        assert np.isnan(s[name]), name


def test_leg_length_gives_dimensionless_measures():
    s = one(score_gait(*gait_case(), leg_length=0.9))
    assert s["froude"] == pytest.approx(SPEED**2 / (9.81 * 0.9), rel=1e-9)
    assert s["stride_length_norm"] == pytest.approx(SPEED / 0.9, rel=1e-9)


def test_diverged_instance_in_a_batch():
    t, angles, contact, pelvis = gait_case()
    run = gait_case(stance=300)
    angles = np.concatenate([angles, angles, run[1]])
    contact = np.concatenate([contact, contact, run[2]])
    pelvis = np.concatenate([pelvis, pelvis, run[3]])
    pelvis[1, 2000:] = np.nan
    together = score_gait(t, angles, contact, pelvis)
    assert together["steps"][1] == -1 and together["strides"][1] == -1
    assert np.isnan(together["speed"][1]) and np.isnan(together["cadence"][1])
    for i in (0, 2):
        alone = score_gait(t, angles[i : i + 1], contact[i : i + 1], pelvis[i : i + 1])
        for name in together:
            assert together[name][i : i + 1].tobytes() == alone[name].tobytes(), (i, name)


def test_gait_composite():
    t, angles, contact, pelvis = gait_case()
    off = gait_case(angle_offset=5.0)[1]
    bad_pelvis = pelvis.copy()
    bad_pelvis[0, 10] = np.nan
    scores = score_gait(t, np.concatenate([angles, off, angles]),
                        np.concatenate([contact] * 3),
                        np.concatenate([pelvis, pelvis, bad_pelvis]))
    c = gait_composite(scores)
    # normal case: speed 1.3 (0), cadence 120 (|120-110|/10 = 1), stance 0.6 (0), rmse 0
    assert c[0] == pytest.approx(1.0, abs=1e-6)
    assert c[1] == pytest.approx(1.0 + 5.0 / GAIT_WEIGHTS["joint_rmse"][1], abs=1e-6)
    assert c[2] == np.inf


def test_foot_slip():
    contact = np.zeros((2, 100), dtype=bool)
    contact[:, 10:40] = True
    contact[:, 60:90] = True
    x = np.tile(np.linspace(0.0, 1.0, 100), (2, 1))  # moves all the time
    x[:, 10:40] = 0.3  # planted ...
    x[0, 60:90] = 0.7 + np.linspace(0.0, 0.02, 30)  # ... slides 2 cm in its second stance
    x[1, 60:90] = 0.7
    slip = foot_slip(x, contact)
    assert slip[0] == pytest.approx(0.02, abs=1e-12)
    assert slip[1] == 0.0
    x[1, 5] = np.nan
    assert np.isnan(foot_slip(x, contact)[1])
    two_feet = foot_slip(np.stack([x[0], x[0]], -1)[None], np.stack([contact[0]] * 2, -1)[None])
    assert two_feet[0] == pytest.approx(0.02, abs=1e-12)


def test_bad_gait_inputs_name_the_field():
    t, angles, contact, pelvis = gait_case()
    with pytest.raises(InputError) as err:
        score_gait(t, angles[..., :2], contact, pelvis)
    assert err.value.field == "joint_angles_deg"
    with pytest.raises(InputError) as err:
        score_gait(t, angles, contact[..., :1], pelvis)
    assert err.value.field == "foot_contact"
    with pytest.raises(InputError) as err:
        score_gait(t, angles, contact, pelvis[:, :-1])
    assert err.value.field == "pelvis_x"
