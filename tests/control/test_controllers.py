import math
import random

import pytest

from sbmb.control.pid import ThesisPID
from sbmb.control.plant_constants import PlantConstants
from sbmb.control.state_feedback import StateFeedback
from sbmb.control.wheel_speed import WheelSpeedEstimator
from sbmb.core.messages import Measured, Setpoint
from sbmb.params import load_params
from sbmb.sim.plant import Plant

D = math.radians
VOLTS_PER_PWM = 6.0 / 255

def wheel_volts(controller, lean_rad, rate_rad_s, target_rad=0.0, wheel_speed_rad_s=None):
    """The controller's wheel voltage for one 10 ms step; asserts it does not steer."""
    volts, steer = controller.step(Measured(lean_rad, rate_rad_s, wheel_speed_rad_s),
                                   Setpoint(lean_rad=target_rad), 0.01)
    assert steer is None
    return volts


def test_pid_is_the_thesis_law_in_degrees_and_pwm():
    pid = ThesisPID()
    v = wheel_volts(pid, D(1.0), D(2.0))
    # 40 * 1 deg + 0.001 * (1 deg * 0.01 s) + 0.1 * 2 deg/s = 40.20001 PWM
    assert pid.pwm == pytest.approx(40.0 + 0.001 * 0.01 + 0.2)
    assert v == pytest.approx(pid.pwm * VOLTS_PER_PWM)


def test_pid_output_is_clamped_and_does_not_wind_up():
    pid = ThesisPID(ki=5.0)
    for _ in range(500):
        v = wheel_volts(pid, D(20.0), 0.0)
    assert pid.pwm == 255 and v == pytest.approx(6.0)
    wound = pid.integral_deg_s
    wheel_volts(pid, D(-0.5), 0.0)
    # Saturated in the error's direction: the integral stopped growing, so it is small.
    assert wound <= 255 / 5.0 and abs(wound) < 1.0


def test_pid_derivative_acts_on_the_measurement_not_on_a_target_step():
    a, b = ThesisPID(), ThesisPID()
    wheel_volts(a, 0.0, 0.0)
    wheel_volts(b, 0.0, 0.0)
    va = wheel_volts(a, 0.0, 0.0, target_rad=D(1.0))
    vb = wheel_volts(b, 0.0, 0.0)
    assert va - vb == pytest.approx(-40.0 * VOLTS_PER_PWM, rel=1e-3)  # only the proportional change


def test_state_feedback_is_minus_k_x_limited_to_the_supply():
    sf = StateFeedback((-100.0, -20.0, -1.0), 6.0)
    assert wheel_volts(sf, 0.01, 0.05, wheel_speed_rad_s=2.0) == pytest.approx(1.0 + 1.0 + 2.0)
    assert wheel_volts(sf, 1.0, 0.0, wheel_speed_rad_s=0.0) == 6.0
    assert wheel_volts(sf, -1.0, 0.0, wheel_speed_rad_s=0.0) == -6.0
    assert wheel_volts(sf, 0.02, 0.0, target_rad=0.01, wheel_speed_rad_s=0.0) == pytest.approx(1.0)


def frictionless():
    """The shipped bike's constants without friction (what the 3-state plant has)."""
    return PlantConstants(load_params().replace(motor__viscous_friction_n_m_s=0.0,
                                                motor__static_friction_n_m=0.0))


def test_wheel_speed_estimate_tracks_the_plant_from_voltage_and_gyro():
    c = frictionless()
    plant = Plant(c, 3, 1000.0, (0.02, 0.0, 0.0))
    est = WheelSpeedEstimator(c)  # the ideal driver: the command is the terminal voltage
    rng = random.Random(1)
    worst = peak = 0.0
    for _ in range(300):
        v = 3.0 + rng.uniform(-3.0, 3.0)
        plant.set_voltage(v)
        est.update(v, plant.x[1], 0.01)
        plant.advance(0.01)
        worst = max(worst, abs(est.wheel_speed(plant.x[1]) - plant.x[2]))
        peak = max(peak, abs(plant.x[2]))
    assert peak > 20.0  # the wheel really moved
    assert worst < 0.01 * peak


def test_wheel_speed_estimate_errors_decay():
    c = frictionless()
    est = WheelSpeedEstimator(c)
    est.reset(wheel_speed_rad_s=10.0)
    for _ in range(6000):
        est.update(0.0, 0.0, 0.01)
    tau = c.resistance_ohm * c.wheel_inertia_kg_m2 / (c.k_t_n_m_a * c.k_e_v_s)
    assert est.wheel_speed(0.0) == pytest.approx(10.0 * math.exp(-60.0 / tau), rel=1e-6)
