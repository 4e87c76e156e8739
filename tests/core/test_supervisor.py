"""The supervisor's rules: explicit arming with pre-arm checks, latched faults, reset while upright,
failsafes that keep balancing, every change logged."""

import logging
import math

import pytest

from sbmb.core.arming import SIM_TEST_STAND
from sbmb.core.failsafe import CaptureRegion
from sbmb.core.finite import safe_pwm
from sbmb.core.messages import GYR_CLIPPED, ImuSample
from sbmb.core.supervisor import ARMED, CALIBRATING, DISARMED, FAULT, STOPPED, Supervisor
from sbmb.params import load_params
from sbmb.sim.hardware import thesis_model
from sbmb.control.capture_design import capture_table_cached
from sbmb.sim.limits import dynamic_limit_deg

D = math.radians
PERIOD = 0.01
GOOD = ImuSample(0.0, (0.001, -0.002, 0.0005), (0.1, 0.2, -9.8), None)


def sample(t, gyr=None, acc=None, k=0):
    """A plausible still sample at t whose values change from one call to the next (noise)."""
    g = gyr or (0.001 * (k % 3), -0.002, 0.0005 * (k % 5))
    a = acc or (0.1, 0.2 + 0.001 * (k % 7), -9.8)
    return ImuSample(t, g, a, None)


class Bench:
    """Drives a supervisor period by period with a still, healthy IMU unless told otherwise."""

    def __init__(self, **settings):
        self.s = Supervisor(loop_period_s=PERIOD, **settings)
        self.t_us = 0  # the supervisor's time is integer microseconds
        self.k = 0

    @property
    def t(self):
        return self.t_us * 1e-6

    def period(self, lean=0.0, rate=0.0, wheel=0.0, acc_lean=None, imu=None, battery=None, link=None,
               dt=PERIOD):
        dt_us = int(round(dt * 1e6))
        self.t_us += dt_us
        self.k += 1
        s = self.s
        s.begin_period(self.t_us, dt_us)
        ok = s.check_sample(imu(self.t) if imu else sample(self.t, k=self.k), self.t_us)
        if ok:
            if self.t >= 1.0:
                s.calibration_done()
            return s.update(self.t_us, lean, rate, wheel, 0.0, lean if acc_lean is None else acc_lean,
                            battery, link)
        return False

    def run(self, seconds, **kw):
        for _ in range(int(round(seconds / PERIOD))):
            self.period(**kw)


def ready():
    b = Bench()
    b.run(1.6)  # calibrated at 1 s, still since the start
    assert b.s.state == DISARMED
    return b


def test_never_arms_by_itself_even_upright_and_still():
    b = Bench()
    b.run(0.95)
    assert b.s.state == CALIBRATING
    b.run(5.0)
    assert b.s.state == DISARMED and not b.s.motor_enabled


def test_a_bike_swinging_back_through_upright_is_not_armed():
    """The audit's case: disarmed after a fall, lifted by hand through upright at -231 deg/s."""
    b = ready()
    for lean in range(40, -40, -2):
        b.period(lean=D(lean), rate=D(-231))
    assert b.s.state == DISARMED


def test_arm_request_passes_the_pre_arm_checks():
    b = ready()
    assert b.s.request_arm("RC app") == ""
    assert b.s.state == ARMED and b.s.motor_enabled and b.s.armed_at_s == pytest.approx(1.6)
    assert b.s.request_disarm("RC app x") == ""
    assert b.s.state == DISARMED


@pytest.mark.parametrize("setup, words", [
    (lambda b: None, "still calibrating"),
    (lambda b: b.run(1.0, lean=D(4)), "not upright: lean 4.0 deg"),
    (lambda b: b.run(1.0, rate=D(6)), "not still"),
    (lambda b: b.run(1.0, acc_lean=D(6)), "estimates disagree: lean 0.0 deg, accelerometer 6.0 deg"),
    (lambda b: b.run(1.0, battery=5.0), "battery at 5.00 V, needs 5.40 V"),
    (lambda b: (b.run(0.5), b.period(dt=0.02), b.run(0.5)), "loop timing had a problem"),
])
def test_each_pre_arm_check_refuses_with_its_reason(setup, words):
    b = Bench()
    b.run(0.5 if words == "still calibrating" else 1.1)
    setup(b)
    message = b.s.request_arm("RC app")
    assert words in message and b.s.state != ARMED


def test_a_test_stand_arms_at_its_experiment_lean_but_not_a_moving_bike():
    b = Bench()
    b.run(1.6, lean=D(6))
    assert b.s.request_arm("test stand").startswith("arm refused: not upright")  # a name grants nothing
    stand = Bench(arming=SIM_TEST_STAND)
    stand.run(1.6, lean=D(6))
    assert stand.s.request_arm("RC app") == ""  # the run's policy: the stand holds it at 6 deg
    b2 = Bench(arming=SIM_TEST_STAND)
    b2.run(1.6, lean=D(6), rate=D(20))
    assert "not still" in b2.s.request_arm("test stand")


def test_a_fall_latches_until_reset_while_upright_then_rearms():
    b = ready()
    b.s.request_arm()
    b.run(0.1, lean=D(26))
    assert b.s.state == FAULT and b.s.fault_code == "fell" and not b.s.motor_enabled
    b.run(2.0, lean=D(80))  # lying on the ground: stays latched
    assert b.s.state == FAULT
    assert "fault latched (fell)" in b.s.request_arm()
    assert "not upright" in b.s.request_reset()
    b.run(1.0)  # picked up, upright
    assert b.s.state == FAULT  # still latched: a reset is explicit
    assert b.s.request_reset() == ""
    assert b.s.state == DISARMED  # a reset never arms
    assert b.s.request_arm() == "" and b.s.state == ARMED


def test_a_fault_while_disarmed_blocks_arming_until_its_cause_is_gone():
    b = ready()
    stuck = sample(0.0)
    b.run(0.4, imu=lambda t: ImuSample(t, stuck.gyr, stuck.acc, None))
    assert b.s.state == FAULT and b.s.fault_code == "imu_stuck"
    assert "reset first" in b.s.request_arm()
    assert "imu_stuck" in b.s.request_reset()  # the cause is still there
    b.run(0.5)
    assert "had a problem" in b.s.request_reset()  # healthy for less than 1 s
    b.run(0.6)
    assert b.s.request_reset() == "" and b.s.request_arm() == ""


def test_a_saturated_imu_is_reported_as_saturation_not_as_a_fall():
    b = ready()
    b.s.request_arm()
    b.period(imu=lambda t: ImuSample(t, (D(499), 0.0, 0.0), (0.0, 0.0, -9.8), None))
    assert b.s.fault_code == "imu_saturated" and "saturated" in b.s.fault and "fell" not in b.s.fault
    b2 = Bench(arm_max_lean_deg=3.0)
    b2.run(1.6)
    b2.s.request_arm()
    b2.run(0.02, imu=lambda t: ImuSample(t, (0.001 * t, 0.0, 0.0), (0.0, 3.95 * 9.80665, -9.8), None))
    assert b2.s.state == ARMED  # a knock: the estimator skips the clipped samples
    b2.run(0.1)
    b2.run(0.05, imu=lambda t: ImuSample(t, (0.001 * t, 0.0, 0.0), (0.0, 3.95 * 9.80665, -9.8), None))
    assert (b2.s.fault_code == "imu_saturated"
            and "accelerometer axis y at 3.9 g: saturated 5 samples" in b2.s.fault)
    b3 = ready()
    b3.s.request_arm()
    b3.period(imu=lambda t: ImuSample(t, (0.1, 0.0, 0.0), (0.0, 0.0, -9.8), None, GYR_CLIPPED))
    assert b3.s.fault_code == "imu_saturated"  # the driver's flag: the rate is larger than it says


@pytest.mark.parametrize("make, code", [
    (lambda t: ImuSample(t, (float("nan"), 0.0, 0.0), (0.0, 0.0, -9.8), None), "imu_nonfinite"),
    (lambda t: ImuSample(t, (0.0, 0.0, 0.0), (0.0, float("inf"), -9.8), None), "imu_nonfinite"),
    (lambda t: ImuSample(t - 0.2, (0.001 * t, 0.0, 0.0), (0.0, 0.0, -9.8), None), "imu_delayed"),
    (lambda t: ImuSample(round(t * 20) / 20.0, (0.0, 0.001 * round(t * 20), 0.0), (0.0, 0.0, -9.8), None),
     "imu_slow"),
    # fresh time stamps, new values every 0.1 s only: a chip read faster than it samples (the Nano stamps each
    # read)
    (lambda t: ImuSample(t, (0.0, 0.001 * round(t * 10), 0.0), (0.0, 0.0, -9.8), None), "imu_slow"),
    # one run of repeats: stuck
    (lambda t: ImuSample(t, (0.0, 0.0, 0.0), (0.0, 0.0, -9.8), None), "imu_stuck"),
    (lambda t: ImuSample(t, (0.001 * t, 0.0, 0.0), (0.0, 0.0, -3.0), None), "imu_garbage"),
    (lambda t: ImuSample(t, ((-1) ** int(t * 100) * D(200), 0.0, 0.0), (0.0, 0.0, -9.8), None),
     "imu_garbage"),
])
def test_imu_faults_are_named(make, code):
    b = ready()
    b.s.request_arm()
    b.run(0.6, imu=make)
    assert b.s.state == FAULT and b.s.fault_code == code, b.s.fault


def test_a_stall_a_runaway_wheel_and_a_flat_battery_are_faults():
    b = ready()
    b.s.request_arm()
    b.period(dt=0.25)
    assert b.s.fault_code == "loop_stall" and "250 ms" in b.s.fault
    b = Bench()
    b.s.wheel_limit_rad_s = 0.9 * 150.0
    b.run(1.6)
    b.s.request_arm()
    b.period(wheel=-140.0)
    assert b.s.fault_code == "wheel_no_load" and "93 % of its no-load speed" in b.s.fault
    b = ready()
    b.s.request_arm()
    b.run(0.9, battery=4.7)
    assert b.s.state == ARMED
    b.run(0.2, battery=4.7)
    assert b.s.fault_code == "battery_low"


def test_a_non_finite_controller_output_never_reaches_the_motor():
    b = ready()
    b.s.request_arm()
    for bad in (float("nan"), float("inf"), float("-inf")):
        assert b.s.check_output(bad) == (0.0, None) and b.s.check_output(1.0, bad) == (0.0, None)
    assert b.s.fault_code == "output_nonfinite" and not b.s.motor_enabled
    assert [
        safe_pwm(v, 255) for v in (float("nan"), float("inf"), -float("inf"), 1e300, -7.6, "x", True)
    ] == [0, 0, 0, 255, -8, 0, 0]


def test_rc_link_loss_keeps_balancing_with_the_drive_off_and_the_bars_straight():
    b = ready()
    b.s.request_arm()
    assert b.s.drive_allowed and not b.s.steer_straight
    b.s.set_failsafe("rc_link_lost", True, "RC link silent")
    assert b.s.motor_enabled and not b.s.drive_allowed and b.s.steer_straight
    b.s.set_failsafe("rc_link_lost", False)
    assert b.s.drive_allowed


def test_every_state_change_goes_to_the_log_and_the_events(caplog):
    caplog.set_level(logging.INFO, logger="sbmb.supervisor")
    b = ready()
    b.s.request_arm("RC app")
    b.run(0.1, lean=D(30))
    b.s.stop("stopped by signal 15")
    messages = [r.getMessage() for r in caplog.records]
    assert any("calibrated: disarmed" in m for m in messages)
    assert any("armed by RC app" in m for m in messages)
    assert any(
        "fault (fell): fell: lean 30.0 deg" in m and r.levelno == logging.WARNING
        for m, r in zip(messages, caplog.records)
    )
    assert [e[1] for e in b.s.events] == [DISARMED, ARMED, FAULT, STOPPED]
    assert b.s.reason.startswith("fell")  # the fault stays the reason after the run ends


def test_the_capture_region_is_the_physical_limit_with_rate_and_wheel_speed():
    params = load_params()
    region = CaptureRegion(capture_table_cached(params))
    at_rest = math.degrees(region.lean_limit_rad(0.01, 0.0, 0.0))
    # The region is the 3-state model's on ideal hardware at the believed voltage: it contains the shipped
    # bike's (its L293D, battery, inductance and friction only take torque away).
    assert at_rest == pytest.approx(dynamic_limit_deg(thesis_model(params), 1e-3), abs=0.02)
    assert dynamic_limit_deg(params) < at_rest
    falling = math.degrees(region.lean_limit_rad(0.01, 0.5, 0.0))
    returning = math.degrees(region.lean_limit_rad(0.01, -1.0, 0.0))
    spun_up = math.degrees(region.lean_limit_rad(0.01, 0.0, 75.0))
    assert falling < at_rest < returning and spun_up < at_rest
    # mirror image: a left lean falling left with the wheel spun the other way
    assert region.lean_limit_rad(-0.01, -0.5, -30.0) == region.lean_limit_rad(0.01, 0.5, 30.0)
    s = Supervisor(loop_period_s=PERIOD, capture=region)
    assert s.capture.margin_rad == pytest.approx(D(1.5))
    problem = s.capture.check(D(8.0), D(30.0), 0.0)
    assert problem[0] == "fell" and "outside the capture region" in problem[1]
    assert s.capture.check(D(8.0), D(-60.0), 0.0) is None  # coming back: still captured


def test_limits_must_be_ordered():
    with pytest.raises(ValueError):
        Supervisor(arm_max_lean_deg=30.0, fall_lean_deg=25.0)
    with pytest.raises(ValueError, match="unknown supervisor settings: bogus"):
        Supervisor(bogus=1)
