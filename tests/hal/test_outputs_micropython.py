"""Bluetooth parser, the ride path (speed command, drive through its believed L293D, servo, speed estimate,
yaw-rate speed check), L293D channel, servo, wheel pulses and axis alignment run under the real
MicroPython binary and agree with CPython."""

import contextlib
import io

import pytest

from micropython_runner import micropython_binary, run_micropython
from numbers_close import assert_text_close

SCRIPT = """
from sbmb.core.clock import VirtualClock
from sbmb.core.messages import Setpoint
from sbmb.control.ride import RideControl
from sbmb.hal.alignment import parse_alignment, compose
from sbmb.hal.bluetooth import RcProtocol
from sbmb.hal.l293d import L293DChannel
from sbmb.hal.servo import Servo
from sbmb.hal.wheel_pulses import PulseSpeed

class Output:
    def __init__(self):
        self.value = 0

class Bag:
    def __init__(self, **kw):
        for k in kw:
            setattr(self, k, kw[k])

GEOMETRY = Bag(wheelbase_m=0.2, trail_m=0.01, steer_axis_tilt_rad=0.3, rear_wheel_radius_m=0.03,
               rear_wheel_mass_kg=0.03, rear_wheel_ixx_kg_m2=0.8e-5, rear_wheel_iyy_kg_m2=1.6e-5,
               rear_frame_x_m=0.09, rear_frame_z_m=-0.04119, rear_frame_mass_kg=0.59,
               rear_frame_ixx_kg_m2=4.276e-3, rear_frame_iyy_kg_m2=6e-3, rear_frame_izz_kg_m2=6e-3,
               rear_frame_ixz_kg_m2=0.0, front_frame_x_m=0.18, front_frame_z_m=-0.05,
               front_frame_mass_kg=0.03, front_frame_ixx_kg_m2=1e-5, front_frame_iyy_kg_m2=1e-5,
               front_frame_izz_kg_m2=0.5e-5, front_frame_ixz_kg_m2=-0.2e-5, front_wheel_radius_m=0.03,
               front_wheel_mass_kg=0.03, front_wheel_ixx_kg_m2=0.8e-5, front_wheel_iyy_kg_m2=1.6e-5)
PARAMS = Bag(source="test", geometry=GEOMETRY, bike=Bag(g_m_s2=9.81),
             drive=Bag(nominal_voltage_v=6.0, free_run_speed_rpm=30000.0, free_run_current_a=0.06,
                       stall_current_a=0.75, gear_ratio=30.0, rotor_inertia_kg_m2=2.5e-8,
                       rolling_resistance=0.02),
             ride=Bag(top_speed_m_s=1.0, accel_m_s2=0.5, steer_rate_deg_s=20.0, speed_gain_v_s_m=2.0,
                      speed_integral_gain_v_m=4.0, speed_check_tolerance=0.3),
             actuator=Bag(driver="l293d", supply_voltage_v=6.0, pwm_max=255, pwm_generator="pi-hardware",
                          pwm_frequency_hz=1000.0, decay="fast", high_side_drop_v=1.4, low_side_drop_v=1.2,
                          clamp_diode_v=1.3, drop_slope_ohm=0.5),
             battery=Bag(model="li-ion", cells_series=2, state_of_charge=0.5),
             steer_servo=Bag(centre_angle_deg=90.0, min_angle_deg=40.0, max_angle_deg=140.0,
                             time_constant_s=0.05, max_rate_deg_s=600.0, linkage_ratio=1.0))

class Board:
    def __init__(self, drive_motor, steer_servo, protocol, speed_sensor):
        self.drive_motor, self.steer_servo = drive_motor, steer_servo
        self.protocol, self.speed_sensor = protocol, speed_sensor
        self.commands = self

    def poll(self):
        return []

clock = VirtualClock()
en, in1, in2, pwm = Output(), Output(), Output(), Output()
motor = L293DChannel(en, in1, in2, clock, dead_time_us=300)
servo = Servo(pwm, clock, rate_deg_s=100.0)
rc = RcProtocol(link_timeout_s=0.3)
pulses = PulseSpeed(clock, 8)
ride = RideControl(Board(motor, servo, rc, pulses), PARAMS, 6.0, 255)
setpoint = Setpoint()
warnings, last_warning = 0, ""
seed = 12345
for i in range(4000):
    seed = (seed * 1103515245 + 12345) % 2147483648
    byte = seed % 256 if i % 3 else b"FBLRGIHJSDq0123456789"[seed % 21]
    dt_us = 5000 + seed % 200000
    clock.advance_us(dt_us)
    if seed % 5 == 0:
        pulses.pulse()
    rc.check_link(clock.now_us())
    rc.feed(bytes([byte]), clock.now_us())
    ride.before(setpoint, dt_us * 1e-6)
    ride.after(seed % 7 != 0, None)
    warning = ride.check_speed((seed % 1000) * 1e-3 - 0.5, 0.01, dt_us * 1e-6)
    if warning:
        warnings, last_warning = warnings + 1, warning
print(warnings, last_warning)
print(rc.direction, rc.speed, rc.steer_deg, rc.unknown_bytes, rc.link_losses)
print(motor.pwm, en.value, in1.value, in2.value, "%.6f" % servo.angle_deg, "%.6f" % pwm.value, clock.now_us())
print("%.9f %.9f %.9f %d" % (setpoint.speed_m_s, setpoint.steer_rad, ride.speed.speed_m_s, ride.drive_pwm))
print(compose(parse_alignment(("-y", "-x", "-z")), ((1, 1), (0, 1), (2, -1))))
"""


@pytest.mark.skipif(micropython_binary() is None, reason="micropython binary not installed")
def test_outputs_and_parser_run_under_micropython_like_cpython():
    cpython_out = io.StringIO()
    with contextlib.redirect_stdout(cpython_out):
        exec(SCRIPT, {})
    assert_text_close(run_micropython(SCRIPT), cpython_out.getvalue())
    assert cpython_out.getvalue().count("\n") == 5
