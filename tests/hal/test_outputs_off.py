"""Outputs off on every exit path: SIGKILL leaves the sysfs hardware PWM at its last duty (the kernel
keeps it), and `sbmb run --outputs-off` (the unit's ExecStopPost) turns it off from a fresh process.
SIGTERM, SIGINT and SIGHUP end `sbmb run` through its loop with every motor off."""

import configparser
import os
import shutil
import signal
import subprocess
import sys

import pytest

from sysfs_fixtures import make_pwm_root, read_channel
from sbmb import cli
from sbmb.commands.run import StopFlag

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
UNIT = os.path.join(REPO, "tools", "systemd", "sbmb.service")

BOARD = """name = "pi"
factory = "sbmb.hal.pi_board:open_pi_board"
[gpio]
pin_factory = "mock"
sysfs_pwm = "%s"
[wheel_motor]
hardware_pwm = true
pwm_channel = 0
[steer_servo]
hardware_pwm = true
pwm_channel = 1
"""

# A process that drives the wheel at full duty through the real drivers, then waits to be killed.
CHILD = """
import sys, time
from gpiozero.pins.mock import MockFactory, MockPWMPin
from sbmb.boards import load_board_config
from sbmb.core.clock import MonotonicClock
from sbmb.hal.pi_board import open_outputs, read_sections
board = open_outputs(read_sections(load_board_config(sys.argv[1])), MockFactory(pin_class=MockPWMPin),
                     MonotonicClock(), sys.argv[2])
board.wheel_motor.set_pwm(255)
print("running", flush=True)
time.sleep(60)
"""


def test_sigkill_leaves_the_hardware_pwm_on_and_outputs_off_turns_it_off(tmp_path, capsys):
    root = make_pwm_root(tmp_path)
    board = tmp_path / "pi.toml"
    board.write_text(BOARD % root)
    env = dict(os.environ, PYTHONPATH=os.path.join(REPO, "src"))
    child = subprocess.Popen([sys.executable, "-c", CHILD, str(board), root], stdout=subprocess.PIPE,
                             text=True, env=env)
    try:
        assert child.stdout.readline().strip() == "running"
        child.send_signal(signal.SIGKILL)
        child.wait(10)
    finally:
        child.kill()
    period, duty, enabled = read_channel(root, 0)
    assert duty == period and enabled == 1  # what a killed sbmb leaves behind: the wheel at 100 %
    assert cli.main(["run", "--board", str(board), "--outputs-off"]) == 0
    assert read_channel(root, 0)[1:] == (0, 0) and read_channel(root, 1)[1:] == (0, 0)
    assert "outputs off: wheel_motor, steer_servo" in capsys.readouterr().out


@pytest.mark.parametrize("name", ["SIGTERM", "SIGINT", "SIGHUP"])
def test_each_stop_signal_sets_the_flag_the_loop_ends_on(name):
    flag = StopFlag()
    restore = flag.install()
    try:
        os.kill(os.getpid(), getattr(signal, name))
        assert flag.reason == "stopped by signal %d" % getattr(signal, name)
    finally:
        restore()
    assert signal.getsignal(getattr(signal, name)) is not flag.set


def unit():
    parser = configparser.ConfigParser(strict=False, interpolation=None)
    parser.optionxform = str
    parser.read(UNIT)
    return parser


def test_the_start_limit_sits_in_unit_and_exec_stop_post_turns_the_outputs_off():
    u = unit()
    assert u["Unit"]["StartLimitIntervalSec"] == "120" and u["Unit"]["StartLimitBurst"] == "3"
    assert "StartLimitIntervalSec" not in u["Service"] and "StartLimitBurst" not in u["Service"]
    assert (u["Service"]["ExecStopPost"]
            == "/opt/sbmb/venv/bin/sbmb run --board /etc/sbmb/pi.toml --outputs-off")


@pytest.mark.skipif(shutil.which("systemd-analyze") is None, reason="systemd-analyze not installed")
def test_systemd_reads_every_key_of_the_unit(tmp_path):
    copy = tmp_path / "sbmb.service"
    shutil.copy(UNIT, copy)
    out = subprocess.run(["systemd-analyze", "verify", str(copy)], capture_output=True, text=True, timeout=60)
    complaints = [line for line in (out.stdout + out.stderr).splitlines() if "is not executable" not in line]
    assert complaints == []
