"""The riding controllers' runtime (sbmb.control.riding, steer_servo, whipple; the wheel-speed estimate
through the believed L293D, sbmb.control.driver_model) under MicroPython: the same commands as under
CPython for the same measurements, with the gains designed here offline."""

import json
import os
import subprocess
import sys

from micropython_runner import SRC, run_micropython
from sbmb.control.riding_design import design_riding
from sbmb.params import load_params

SCRIPT = """
import math
from sbmb.control.riding import GainSchedule, RidingLQR, RidingWheel, TurnLean
from sbmb.control.steer_servo import SteerServo
from sbmb.control.driver_model import driver_model
from sbmb.control.plant_constants import PlantConstants
from sbmb.control.wheel_speed import WheelSpeedEstimator
from sbmb.core.messages import Measured, Setpoint


class Bag:
    def __init__(self, d):
        for k in d:
            setattr(self, k, d[k])


P = %(params)s
params = Bag(dict((k, Bag(v)) for k, v in P.items()))
params.source = "bike.toml"
RIDING = %(riding)s
est = lambda: WheelSpeedEstimator(PlantConstants(params), driver_model(params))
controllers = (
    ("riding-wheel", RidingWheel(RIDING["wheel_lqr_discrete"], TurnLean(params), 6.0, est())),
    ("riding-lqr", RidingLQR(GainSchedule(RIDING["speeds_m_s"], RIDING["lqr_discrete"]), TurnLean(params),
                             SteerServo(params), 6.0, est())),
)
for name, c in controllers:
    for k in range(300):
        t = k * 0.01
        m = Measured(lean_rad=0.002 * math.sin(3 * t), lean_rate_rad_s=0.006 * math.cos(3 * t),
                     speed_m_s=0.01 * k)
        u, s = c.step(m, Setpoint(steer_rad=0.1 * math.sin(t), speed_m_s=0.01 * k), 0.01)
        c.observe_applied(u, m.lean_rate_rad_s, 0.01)
        if k %% 50 == 49:
            print(name, k, "%%.9g" %% u, "none" if s is None else "%%.9g" %% s)
"""


def test_riding_controllers_run_under_micropython_as_under_cpython():
    p = load_params()
    sections = ("bike", "geometry", "controller", "steer_servo", "motor", "actuator", "battery")
    source = SCRIPT % {"params": repr({s: getattr(p, s).as_dict() for s in sections}),
                       "riding": json.dumps(design_riding(p))}
    mpy = run_micropython(source).split()
    cpy = subprocess.run([sys.executable, "-c", source], capture_output=True, text=True, check=True,
                         env=dict(os.environ, PYTHONPATH=SRC)).stdout.split()
    assert len(mpy) == len(cpy) == 2 * 6 * 4
    steered = 0
    for m, c in zip(mpy, cpy):
        if m in ("none", "riding-wheel", "riding-lqr") or c in ("none",):
            assert m == c
            continue
        assert abs(float(m) - float(c)) <= 1e-6 * max(1.0, abs(float(c))), (m, c)
        steered += 1
    assert steered > 0 and "none" in cpy  # riding-wheel leaves the steer to the rider
