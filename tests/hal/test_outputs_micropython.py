"""Bluetooth parser, L293D channel, servo and axis alignment run under the real MicroPython binary and
agree with CPython."""

import contextlib
import io

import pytest

from micropython_runner import micropython_binary, run_micropython

SCRIPT = """
from sbmb.core.clock import VirtualClock
from sbmb.hal.alignment import parse_alignment, compose
from sbmb.hal.bluetooth import RcProtocol, apply_to_outputs
from sbmb.hal.l293d import L293DChannel
from sbmb.hal.servo import Servo

class Output:
    def __init__(self):
        self.value = 0

clock = VirtualClock()
en, in1, in2, pwm = Output(), Output(), Output(), Output()
motor = L293DChannel(en, in1, in2, clock, dead_time_us=300)
servo = Servo(pwm, clock, rate_deg_s=100.0)
rc = RcProtocol(link_timeout_s=0.3)
seed = 12345
for i in range(4000):
    seed = (seed * 1103515245 + 12345) % 2147483648
    byte = seed % 256 if i % 3 else b"FBLRGIHJSDq0123456789"[seed % 21]
    clock.advance_us(5000 + seed % 200000)
    rc.check_link(clock.now_us())
    rc.feed(bytes([byte]), clock.now_us())
    apply_to_outputs(rc, motor, servo)
print(rc.direction, rc.speed, rc.steer_deg, rc.unknown_bytes, rc.link_losses)
print(motor.pwm, en.value, in1.value, in2.value, "%.6f" % servo.angle_deg, "%.6f" % pwm.value, clock.now_us())
print(compose(parse_alignment(("-y", "-x", "-z")), ((1, 1), (0, 1), (2, -1))))
"""


@pytest.mark.skipif(micropython_binary() is None, reason="micropython binary not installed")
def test_outputs_and_parser_run_under_micropython_like_cpython():
    cpython_out = io.StringIO()
    with contextlib.redirect_stdout(cpython_out):
        exec(SCRIPT, {})
    assert run_micropython(SCRIPT) == cpython_out.getvalue()
    assert cpython_out.getvalue().count("\n") == 3
