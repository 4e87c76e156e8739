"""What `sbmb run` needs between a gains file and a PWM value, under the MicroPython unix port: the shipped
gains file read by sbmb.control.gains and checked against the configuration (as the Pico reads it,
sbmb.pico.config), the supervisor, estimator and controller built from them (sbmb.assembly.assemble,
make_bike_estimator, make_controller), the balance step on a pure-Python plant; the same PWM values as
CPython's."""

import json
import os
import subprocess
import sys

from micropython_runner import ROOT, SRC, run_micropython, scratch_dir
from numbers_close import assert_close
from sbmb.control.gains import SHIPPED_GAINS
from sbmb.params import load_params
from sbmb.pico.config import config_data

HERE = os.path.relpath(os.path.dirname(os.path.abspath(__file__)), ROOT)
# The unix port is a 64-bit build, its objects twice a Pico's 32-bit ones: the whole gains file and
# configuration (capture and riding tables) need twice a Pico's 192 KB here (measured: runs in 320K,
# not in 288K).
HEAP_64_BIT = "384K"

SCRIPT = """
import gc, json, math, sys
sys.path.insert(0, %(here)r)
from closed_loop_script import Board
from sbmb.control.controllers import make_controller
from sbmb.control.gains import check_gains, load_gains
from sbmb.assembly import assemble
from sbmb.core.arming import ARM, SIM_TEST_STAND, Request
from sbmb.fusion.sources import make_bike_estimator
from sbmb.pico.config import Config

with open(%(bike)r) as f:
    params = Config(json.load(f))
params.loop.calibration_s = 0.5  # the script board's hand lets go at 0.5 s
gains = load_gains(%(gains)r)
check_gains(gains, params, "gains.json")
STEPS = 300
out = {}
for name in ("lqr-fast", "lqr", "pid"):
    gc.collect()  # the previous controller's runner is garbage: its blocks free before this one's
    board = Board(3.0)
    # a noiseless IMU repeats itself held still: no stuck-sample check
    runner = assemble(params, board, make_controller(name, params, gains),
                      make_bike_estimator("kalman2", params), gains, arming=SIM_TEST_STAND, watchdog=False,
                      supervisor_overrides={"imu_stuck_samples": 0})
    runner.request(Request(ARM, "test stand", at_s=0.0))
    sup = runner.supervisor
    pwm = [0] * STEPS  # allocated before the run: no list growing into a fragmented heap
    steps = [0]
    def step(t_us):
        going = runner.step(t_us)
        pwm[steps[0]] = board.wheel_motor.pwm
        steps[0] += 1
        return going
    runner.loop.run(step, STEPS)
    out[name] = {"state": sup.state, "pwm": pwm[:steps[0]], "lean_deg": math.degrees(board.plant.x[0])}
json.dump(out, sys.stdout)  # streamed: no one 4 kB string, which a fragmented heap may have no block for
print()
"""


def test_gains_file_to_pwm_runs_under_micropython_as_under_cpython():
    with scratch_dir() as folder:
        bike = os.path.join(folder, "bike.json")
        with open(bike, "w") as f:
            json.dump(config_data(load_params()), f)
        script = SCRIPT % {"here": HERE, "bike": bike, "gains": os.path.relpath(SHIPPED_GAINS, ROOT)}
        mpy = json.loads(run_micropython(script, heap=HEAP_64_BIT))
        cpy = json.loads(subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                                        check=True, env=dict(os.environ, PYTHONPATH=SRC), cwd=ROOT).stdout)
    for name in ("lqr-fast", "lqr", "pid"):
        assert mpy[name]["state"] == cpy[name]["state"] == "armed"
        assert max(abs(p) for p in mpy[name]["pwm"]) > 0  # the motor was driven
        assert mpy[name]["pwm"] == cpy[name]["pwm"], name  # whole PWM steps: the same commands
        assert_close(mpy[name]["lean_deg"], cpy[name]["lean_deg"], rel=1e-6)
