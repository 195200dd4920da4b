"""The walking search's cost and validation (the search itself: docs/walking.md)."""

import numpy as np
import pytest

from warp_ep.errors import InputError
from warp_ep.walk_search import (cross_entropy_search, gait_cost, round_significant,
                                 running_cost)


def scores(**kw):
    base = {"time_walked": 10.0, "status": 0, "speed": 1.1, "cadence": 110.0,
            "stance_fraction": 0.6, "joint_rmse": 8.0, "flight_fraction": 0.0,
            "strides": 10, "flight_strides": 0}
    base.update(kw)
    return {k: np.atleast_1d(np.asarray(v, dtype=float)) for k, v in base.items()}


def test_gait_cost_ranks_falls_then_ranges_then_rmse():
    human = gait_cost(scores(), 10.0)[0]
    assert human == pytest.approx(0.02 * 8.0)  # inside every range, RMSE under target
    fell_late = gait_cost(scores(status=3, time_walked=9.0), 10.0)[0]
    fell_early = gait_cost(scores(status=3, time_walked=1.0), 10.0)[0]
    assert human < 10.0 < fell_late < fell_early
    slow = gait_cost(scores(speed=0.5), 10.0)[0]
    fast_steps = gait_cost(scores(cadence=150.0), 10.0)[0]
    assert human < slow and human < fast_steps
    assert gait_cost(scores(joint_rmse=12.0), 10.0)[0] > gait_cost(scores(joint_rmse=10.0), 10.0)[0]
    assert gait_cost(scores(speed=np.nan), 10.0)[0] > human  # no complete stride


def test_running_cost_wants_flight_on_every_stride():
    every = running_cost(scores(flight_strides=10, speed=1.5, stance_fraction=0.4), 10.0)[0]
    some = running_cost(scores(flight_strides=6, speed=1.5, stance_fraction=0.4), 10.0)[0]
    walking = running_cost(scores(), 10.0)[0]
    assert every < some < walking


def test_rounding_and_bad_search_settings():
    np.testing.assert_allclose(round_significant([0.036349, 43.04, -0.25151, 0.0]),
                               [0.0363, 43.0, -0.252, 0.0])
    with pytest.raises(InputError, match="elite"):
        cross_entropy_search(population=4, elite=8)
    with pytest.raises(InputError, match="goal"):
        cross_entropy_search(goal="fly")
    with pytest.raises(InputError, match="ranges.tempo"):
        cross_entropy_search(ranges={"tempo": [1, 2, 1]})
    with pytest.raises(InputError, match="ranges.cadence"):
        cross_entropy_search(ranges={"cadence": [120, 95, 5]})


def test_ranges_replace_the_target_ranges_of_the_cost():
    at_125 = scores(cadence=125.0)
    assert gait_cost(at_125, 10.0)[0] == pytest.approx(0.02 * 8.0)  # inside 95-125
    narrowed = gait_cost(at_125, 10.0, ranges={"cadence": (95.0, 120.0, 5.0)})[0]
    assert narrowed == pytest.approx(0.02 * 8.0 + 1.0)  # 5 steps/min over, scale 5
