"""The telemetry row and the CSV sink are part of the real-time core: the same under MicroPython."""

import math
import os
import subprocess
import sys

import pytest

from sbmb.core.telemetry import UNITS
from sbmb.logs.reader import read_log

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
from micropython_runner import SRC, run_micropython, scratch_dir  # noqa: E402

SCRIPT = '''
import math
from sbmb.control.pid import ThesisPID
from sbmb.core.arming import ARM, Request
from sbmb.core.balance import BalanceLoop
from sbmb.core.clock import VirtualClock
from sbmb.core.loop import FixedRateLoop
from sbmb.core.messages import ImuSample
from sbmb.core.supervisor import Supervisor
from sbmb.core.telemetry import CsvLog
from sbmb.fusion.kalman2 import Kalman2


class Imu:
    def __init__(self, clock):
        self.clock = clock

    def read(self):
        t = self.clock.now_us() * 1e-6
        moving = t > 0.5  # held still for the gyro calibration, then rocking
        lean = 0.02 * math.sin(3.0 * t) if moving else 0.0
        rate = 0.06 * math.cos(3.0 * t) if moving else 0.0
        return ImuSample(t, (rate + 0.01, 0.0, 0.002), (0.0, -9.81 * math.sin(lean), -9.81 * math.cos(lean)),
                         (20.0, 1.0, 45.0) if int(t * 100) % 2 else None)


class Motor:
    def __init__(self):
        self.pwm = 0

    def set_pwm(self, pwm):
        self.pwm = pwm

    def stop(self):
        self.pwm = 0


class Board:
    def __init__(self):
        self.clock = VirtualClock()
        self.imu = Imu(self.clock)
        self.wheel_motor = Motor()
        self.drive_motor = None
        self.wheel_encoder = None


board = Board()
log = CsvLog(PATH, flush_every=10)
loop = FixedRateLoop(board.clock, 10000)
balance = BalanceLoop(board, Kalman2(), ThesisPID(), Supervisor(loop_period_s=0.01, imu_stuck_samples=0),
                      6.0, 255, calibration_s=0.5, sinks=[log])
balance.request(Request(ARM, "test stand", at_s=0.0))  # armed at release
balance.timing = loop.stats
loop.run(balance.step, 150)
balance.stop("done")
log.close()
print("ok")
'''


def test_rows_written_under_micropython_read_back_like_cpython_s():
    with scratch_dir() as folder:
        rows_read_back_alike({k: os.path.join(folder, "%s.csv" % k) for k in ("mpy", "cpy")})


def rows_read_back_alike(paths):
    assert run_micropython("PATH = %r\n" % paths["mpy"] + SCRIPT).strip() == "ok"
    subprocess.run(
        [sys.executable, "-c", "PATH = %r\n" % paths["cpy"] + SCRIPT],
        check=True,
        capture_output=True,
        env=dict(os.environ, PYTHONPATH=SRC),
    )
    mpy, cpy = read_log(paths["mpy"]), read_log(paths["cpy"])
    assert mpy.columns == cpy.columns and all(c in UNITS for c in mpy.columns)
    assert len(mpy.rows) == len(cpy.rows) == 150
    assert {r["state"] for r in mpy.rows} == {"calibrating", "armed"}
    for m, c in zip(mpy.rows, cpy.rows):
        for name in mpy.columns:
            a, b = m[name], c[name]
            if isinstance(b, float) and not math.isnan(b):
                assert a == pytest.approx(b, rel=1e-6, abs=1e-9), name
            else:
                assert a == b, name
