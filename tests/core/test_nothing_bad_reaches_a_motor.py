"""A seeded random search: a bad value (NaN, +-inf, +-1e308, +-1e12) injected at a random stage between
sensor and motor, at a random moment of a balancing run, never reaches the wheel motor: every command
it gets is an integer within +-pwm_max, and from the period of the injection on it gets 0 (the
supervisor latched a fault), before the old code's max(-V, min(V, nan)) = +V could drive it."""

import math
import random

import pytest

from sbmb.assembly import assemble
from sbmb.control.controllers import make_controller
from sbmb.control.gain_design import gains_for
from sbmb.core.arming import ARM, SIM_TEST_STAND, Request
from sbmb.core.messages import ImuSample
from sbmb.core.supervisor import ARMED, FAULT
from sbmb.fusion.registry import make_bike_estimator
from sbmb.params import load_params
from sbmb.sim.board import SimBoard

BAD = (float("nan"), float("inf"), -float("inf"), 1e308, -1e308, 1e12, -1e12)
STAGES = ("gyro", "accel", "estimate", "gain", "calibration", "encoder", "target")
TRIALS = 120


class Probe:
    def __init__(self, motor):
        self.motor = motor
        self.commands = []

    @property
    def pwm(self):
        return self.motor.pwm

    def set_pwm(self, pwm):
        self.commands.append(pwm)
        self.motor.set_pwm(pwm)

    def stop(self):
        self.commands.append(0)
        self.motor.stop()


class Tamper:
    """The board's IMU and encoder, with the bad value swapped in from `on` on."""

    def __init__(self, board, stage, value, axis):
        self.board, self.stage, self.value, self.axis = board, stage, value, axis
        self.imu, self.encoder = board.imu, board.wheel_encoder
        self.on = False

    def read(self):
        s = self.imu.read()
        if not self.on or self.stage not in ("gyro", "accel"):
            return s
        v = list(s.gyr if self.stage == "gyro" else s.acc)
        v[self.axis] = self.value
        gyr, acc = (tuple(v), s.acc) if self.stage == "gyro" else (s.gyr, tuple(v))
        return ImuSample(s.t, gyr, acc, s.mag, s.flags)

    def read_rad_s(self):
        w = self.encoder.read_rad_s()
        return self.value if self.on and self.stage == "encoder" else w


class BadCalibration:
    def __init__(self, tamper):
        self.tamper = tamper

    def apply(self, s):
        if self.tamper.on and self.tamper.stage == "calibration":
            k = self.tamper.value
            return ImuSample(s.t, s.gyr, (k * s.acc[0], k * s.acc[1], k * s.acc[2]), s.mag, s.flags)
        return s


class BadEstimate:
    """The estimator, its roll replaced by the bad value once on."""

    def __init__(self, inner, tamper):
        self.inner, self.tamper = inner, tamper

    def __getattr__(self, name):
        return getattr(self.inner, name)

    @property
    def roll(self):
        return self.tamper.value if self.tamper.on and self.tamper.stage == "estimate" else self.inner.roll


def trial(params, gains, rng):
    stage, value = rng.choice(STAGES), rng.choice(BAD)
    encoder = stage == "encoder"
    board = SimBoard(params, seed=rng.randrange(1000), lean_deg=rng.uniform(-2.0, 2.0),
                     hold_until_s=params.loop.calibration_s, encoder=encoder)
    tamper = Tamper(board, stage, value, rng.randrange(3))
    board.imu = tamper
    if encoder:
        board.wheel_encoder = tamper
    probe = Probe(board.wheel_motor)
    board.wheel_motor = probe
    controller = make_controller("lqr-encoder" if encoder else rng.choice(("lqr-fast", "lqr", "pid")), params,
                                 gains)
    runner = assemble(params, board, controller, BadEstimate(make_bike_estimator("kalman2", params), tamper),
                      gains, calibration=BadCalibration(tamper), arming=SIM_TEST_STAND)
    runner.request(Request(ARM, "test stand", at_s=0.0))
    balance, sup = runner.balance, runner.supervisor
    steps = runner.periods(params.loop.calibration_s + rng.uniform(0.05, 0.5))
    runner.loop.run(runner.step, steps)
    armed = sup.state == ARMED
    before = len(probe.commands)
    tamper.on = True
    if stage == "gain":
        for name in ("k_lean", "k_rate", "k_wheel", "kp", "kd"):
            if hasattr(controller, name):
                setattr(controller, name, value)
    if stage == "target":
        balance.setpoint.lean_rad = value
    runner.loop.run(runner.step, steps + 20)
    after = probe.commands[before:]
    return stage, value, armed, probe.commands, after, sup


@pytest.mark.parametrize("seed", range(2))
def test_no_bad_value_ever_reaches_the_wheel_motor(seed):
    params = load_params().replace(loop__calibration_s=0.6)  # arming needs 0.5 s still
    gains = gains_for(params)
    rng = random.Random(seed)
    armed_trials = faulted = 0
    for _ in range(TRIALS // 2):
        stage, value, armed, commands, after, sup = trial(params, gains, rng)
        label = (stage, value, sup.fault)
        assert all(isinstance(c, int) and not isinstance(c, bool) and abs(c) <= params.actuator.pwm_max
                   for c in commands), label
        if not armed:
            continue
        armed_trials += 1
        # A huge but finite gain is a (bad) tuning, not a bad value: the output saturates, within range.
        if not (stage == "gain" and math.isfinite(value)):
            assert after and all(c == 0 for c in after), label
            assert sup.state == FAULT, label
            faulted += 1
    assert armed_trials >= TRIALS // 3 and faulted >= TRIALS // 4  # the search did reach armed bikes
