"""Single precision: the core's closed-loop script (tests/micropython/closed_loop_script.py: loop,
supervisor, balance step, Kalman2 + LQR and complementary + PID, on a pure-Python plant) runs on the
emulated Pico, whose MicroPython floats are 32-bit, and agrees with CPython's 64-bit run.

The tolerance: float32 keeps 24 bits (epsilon 1.19e-7), so each period's arithmetic is off by a few
1e-7 relative; the loop is closed and stable after the release, so those errors stay small rather
than grow. Measured: after 100 periods (0.5 s of calibration, 0.5 s of recovery from 4 deg) the
lean differs by about 1e-5 deg (after 150 periods 4e-4 deg, still far below the 0.01 deg allowed),
and the LQR's gain of 342 V/rad turns 1e-5 deg into 6e-5 V, far below one PWM step (6 V / 255 =
0.024 V): the PWM agrees to the step each period, ±1 allowed for a value that lands on a rounding
boundary. The wall time is a few seconds (the emulator runs tens of millions of cycles a second).
"""

import os
import shutil
import subprocess
import sys

from micropython_runner import SRC
from numbers_close import assert_close
from sbmb.pico.bundle import compile_module, runtime_modules
from sbmb.sim.pico_harness import PicoHarness, default_firmware, make_image

SCRIPT = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "micropython",
                      "closed_loop_script.py")
PERIODS = 100  # 50 calibrating and held, 50 balancing after the release at 4 deg
ROOTS = ("sbmb.assembly", "sbmb.control.pid", "sbmb.control.plant_constants", "sbmb.control.state_feedback",
         "sbmb.control.wheel_speed", "sbmb.core.arming", "sbmb.core.clock", "sbmb.core.messages",
         "sbmb.fusion.complementary", "sbmb.fusion.kalman2", "sbmb.sim.kinematics", "sbmb.sim.plant")
MAIN = "import closed_loop_script as s\ns.run('lqr-fast', %d, True)\ns.run('pid', %d, True)\nprint('done')\n"
LEAN_TOLERANCE_DEG = 0.01
EMULATED_LIMIT_US = 30e6


def _pico_lines(folder):
    for name in runtime_modules(ROOTS):
        compile_module(name, folder)
    shutil.copy(SCRIPT, folder)
    with open(os.path.join(folder, "main.py"), "w") as f:
        f.write(MAIN % (PERIODS, PERIODS))
    image = os.path.join(folder, "fs.img")
    make_image(folder, image)
    pico = PicoHarness(default_firmware(), image)
    try:
        while "done" not in pico.console and pico.t_us < EMULATED_LIMIT_US:
            if any("Error" in line for line in pico.console):
                break
            pico.step(100000)
    finally:
        pico.close()
    assert "done" in pico.console, "\n".join(pico.console)
    return [line for line in pico.console if line.split()[:1] in (["lqr-fast"], ["pid"], ["pwm"])]


def _cpython_lines():
    code = ("import closed_loop_script as s\ns.run('lqr-fast', %d, True)\ns.run('pid', %d, True)\n"
            % (PERIODS, PERIODS))
    env = dict(os.environ, PYTHONPATH=os.pathsep.join((SRC, os.path.dirname(SCRIPT))))
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env,
                         check=True).stdout
    return [line for line in out.split("\n") if line]


def test_the_core_in_single_precision_on_the_pico_agrees_with_cpython(tmp_path):
    pico, cpy = _pico_lines(str(tmp_path)), _cpython_lines()
    assert [l.split()[0] for l in pico] == ["lqr-fast", "pwm", "pid", "pwm"] == [l.split()[0] for l in cpy]
    for k in (0, 2):
        p, c = pico[k].split(), cpy[k].split()
        assert p[1:3] == c[1:3] == ["armed", str(PERIODS)]
        lean_p, wheel_p, est_p = (float(v) for v in p[3:6])
        lean_c, wheel_c, est_c = (float(v) for v in c[3:6])
        assert_close(lean_p, lean_c, abs_tol=LEAN_TOLERANCE_DEG)  # the plant's lean [deg]
        assert_close(est_p, est_c, abs_tol=LEAN_TOLERANCE_DEG)  # the estimator's lean [deg]
        assert_close(wheel_p, wheel_c, abs_tol=1e-3)  # the wheel's speed [rad/s]
        pwm_p, pwm_c = [int(v) for v in pico[k + 1].split()[1:]], [int(v) for v in cpy[k + 1].split()[1:]]
        assert len(pwm_p) == len(pwm_c) == PERIODS
        assert max(abs(a - b) for a, b in zip(pwm_p, pwm_c)) <= 1, (pwm_p, pwm_c)
        assert max(abs(v) for v in pwm_c) > 100  # the controller worked hard: a real check of the PWM
