"""The generic AHRS's rest detector asks the accelerometer, too: a slow turn passes the rate test
(below 2 deg/s, no jolt) but gravity moves in the body frame, so it is not rest and its rate is not
learned as gyro bias (a balancing bike recovering from a push turns like this)."""

import math

import numpy as np
import pytest

from sbmb.fusion.registry import make_estimator
from test_bike_in_the_loop import RATE_HZ, _still_lean_stream


def _rest_flags(name, gyr, acc):
    est = make_estimator(name)
    flags = []
    for g, a in zip(gyr, acc):
        est.update(tuple(g), tuple(a), None, 1.0 / RATE_HZ)
        flags.append(est.at_rest)
    return est, np.array(flags)


@pytest.mark.parametrize("name", ["ahrs6", "ahrs9"])
def test_a_slow_lean_drift_is_not_rest(name):
    """0.2 deg/s: the accelerometer's low-pass turns 0.3 deg in the 1.5 s window, 2.6 x rest_tilt
    (0.11 deg); without the tilt test it was rest nearly all the time."""
    gyr, acc = _still_lean_stream(30.0, math.radians(0.2), seed=4)
    _, flags = _rest_flags(name, gyr, acc)
    assert not flags.any()


@pytest.mark.parametrize("seed", [1, 2])
def test_a_still_imu_is_still_at_rest(seed):
    """The tilt test must not shut out true rest: the MPU-9250's noise passes it most of the time."""
    gyr, acc = _still_lean_stream(30.0, 0.0, seed=seed)
    _, flags = _rest_flags("ahrs9", gyr, acc)
    assert flags[300:].mean() > 0.5
