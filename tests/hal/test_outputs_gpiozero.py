"""L293D channel and steering servo on gpiozero's mock pin factory: pin states and duty cycles."""

import pytest
from gpiozero import Device, DigitalOutputDevice, PWMOutputDevice
from gpiozero.pins.mock import MockFactory, MockPWMPin

from sbmb.core.clock import VirtualClock
from sbmb.errors import ConfigError
from sbmb.hal.l293d import L293DChannel
from sbmb.hal.servo import Servo


@pytest.fixture
def factory():
    previous = Device.pin_factory
    Device.pin_factory = MockFactory(pin_class=MockPWMPin)
    yield Device.pin_factory
    Device.pin_factory.close()
    Device.pin_factory = previous


def channel(factory, clock=None, **kw):
    enable = PWMOutputDevice(12, frequency=1000)
    in1, in2 = DigitalOutputDevice(5), DigitalOutputDevice(6)
    motor = L293DChannel(enable, in1, in2, clock or VirtualClock(), **kw)
    return motor, factory.pin(12), factory.pin(5), factory.pin(6)


def test_signed_duty_sets_direction_and_pwm(factory):
    motor, en, in1, in2 = channel(factory)
    motor.set_pwm(128)
    assert (in1.state, in2.state) == (True, False) and en.state == pytest.approx(128 / 255)
    assert en.frequency == 1000
    motor.set_pwm(-255)
    assert (in1.state, in2.state) == (False, True) and en.state == 1.0
    motor.set_pwm(-400)
    assert en.state == 1.0 and motor.pwm == -255
    motor.set_pwm(51)
    assert (in1.state, in2.state) == (True, False) and en.state == pytest.approx(0.2)


def test_zero_and_stop_coast(factory):
    motor, en, in1, in2 = channel(factory)
    motor.set_pwm(200)
    motor.set_pwm(0)
    assert (en.state, in1.state, in2.state) == (0, False, False)
    motor.set_pwm(-200)
    motor.stop()
    assert (en.state, in1.state, in2.state) == (0, False, False)


def test_brake_shorts_the_motor(factory):
    motor, en, in1, in2 = channel(factory)
    motor.set_pwm(200)
    motor.brake()
    assert (en.state, in1.state, in2.state) == (1, False, False)


def test_reversal_switches_everything_off_for_the_dead_time(factory):
    clock = VirtualClock()
    during_sleep = []
    motor, en, in1, in2 = channel(factory, clock, dead_time_us=700)
    clock.add_listener(lambda t0, t1: during_sleep.append((t1 - t0, en.state, in1.state, in2.state)))
    motor.set_pwm(100)
    assert during_sleep == []  # from coast: nothing to wait for
    motor.set_pwm(150)
    assert during_sleep == []  # same direction: no dead time
    motor.set_pwm(-100)
    assert during_sleep == [(700, 0, False, False)]
    assert [s.state for s in in1.states] == [False, True, False]
    assert [s.state for s in in2.states] == [False, True]


def test_reverse_wiring_swaps_the_inputs(factory):
    motor, en, in1, in2 = channel(factory, reverse=True)
    motor.set_pwm(100)
    assert (in1.state, in2.state) == (False, True)


def servo_on(factory, clock=None, **kw):
    pwm = PWMOutputDevice(18, frequency=50)
    return Servo(pwm, clock or VirtualClock(), **kw), factory.pin(18)


@pytest.mark.parametrize("deg, pulse_us",
                         [(40, 956.4), (90, 1472.0), (140, 1987.6), (0, 956.4), (180, 1987.6)])
def test_servo_pulse_widths_inside_the_thesis_limits(factory, deg, pulse_us):
    servo, pin = servo_on(factory)
    servo.set_angle_deg(deg)
    assert pin.frequency == 50
    assert pin.state * 20000 == pytest.approx(pulse_us, abs=0.05)


def test_servo_starts_centred(factory):
    servo, pin = servo_on(factory)
    assert servo.angle_deg == 90 and pin.state * 20000 == pytest.approx(1472.0)


def test_servo_rate_limit(factory):
    clock = VirtualClock()
    servo, pin = servo_on(factory, clock, rate_deg_s=60.0)
    angles = []
    for _ in range(12):
        clock.advance_us(100000)
        servo.set_angle_deg(140)
        angles.append(servo.angle_deg)
    assert angles[:3] == pytest.approx([96.0, 102.0, 108.0])
    assert angles[-1] == 140.0 and max(angles) == 140.0
    servo.set_angle_deg(40)  # no time has passed: no movement
    assert servo.angle_deg == 140.0


def test_servo_relax_stops_pulses(factory):
    servo, pin = servo_on(factory)
    servo.relax()
    assert pin.state == 0


@pytest.mark.parametrize("kw, words", [({"min_deg": 100}, "min_deg <= centre_deg"),
                                       ({"rate_deg_s": -1}, "rate_deg_s")])
def test_servo_bad_settings(factory, kw, words):
    with pytest.raises(ConfigError, match=words):
        servo_on(factory, **kw)
