import math

import pytest

from sbmb.core.supervisor import ARMED, CALIBRATING, DISARMED, STOPPED, Supervisor

D = math.radians


def test_arms_only_after_calibration_and_near_upright():
    s = Supervisor(D(8), D(25))
    assert not s.update(0.0, 0.0, calibrated=False) and s.state == CALIBRATING
    assert not s.update(0.1, D(12), calibrated=True) and s.state == DISARMED
    assert s.update(0.2, D(7.9), calibrated=True) and s.state == ARMED and s.armed_at_s == 0.2


def test_cuts_the_motor_when_fallen_and_says_why():
    s = Supervisor(D(8), D(25))
    s.update(0.0, 0.0, True)
    assert s.update(1.0, D(24.9), True)
    assert not s.update(1.5, D(-25.5), True)
    assert s.state == STOPPED and not s.motor_enabled
    assert s.reason == "fell: lean -25.5 deg beyond the 25.0 deg limit at t = 1.50 s"
    assert not s.update(2.0, 0.0, True)  # stays stopped


def test_first_stop_reason_is_kept():
    s = Supervisor(D(8), D(25))
    s.stop("sensor fault: no answer")
    s.stop("duration reached")
    assert s.reason == "sensor fault: no answer"


def test_limits_must_be_ordered():
    with pytest.raises(ValueError):
        Supervisor(D(30), D(25))
