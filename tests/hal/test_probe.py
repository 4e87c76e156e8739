"""`sbmb probe`: each device checked and reported, failures counted, motors moved only when asked."""

import os

import pytest
from gpiozero.pins.mock import MockFactory, MockPWMPin

from imu_fixtures import constant_source, emulated
from sysfs_fixtures import duty, make_pwm_root, read_channel
from sbmb.commands.probe import MOTOR_PULSE_PWM, probe
from sbmb.boards import load_board_config


def run_probe(chip, clock, port, motors=False, factory=None, pwm_root=None):
    lines = []
    failures = probe(load_board_config("pi"), motors=motors, i2c_bus=chip, pin_factory=factory,
                     serial_port=port, clock=clock, out=lines.append, pwm_root=pwm_root)
    return failures, "\n".join(lines)


def test_probe_reports_each_device(pty_port):
    master, port = pty_port
    os.write(master, b"SSS")
    clock, chip = emulated(asa=(176, 177, 165))
    factory = MockFactory(pin_class=MockPWMPin)
    failures, text = run_probe(chip, clock, port, factory=factory)
    assert failures == 0, text
    assert "WHO_AM_I 0x71: MPU-9250 at 0x68" in text
    assert "WIA 0x48, ASA 176 177 165 (sensitivity x 1.1875 1.1914 1.1445)" in text
    assert "(|a| 9.46)" in text  # the constant test source: |(1.5, -2.5, 9.0)| m/s^2
    assert "gravity is 17.9 deg off body -z" in text and "fix [imu] alignment" in text
    assert "3 bytes waiting" in text
    assert "motors   not moved" in text
    assert not factory.pins  # no GPIO touched without --motors


def test_probe_says_when_the_alignment_is_right(pty_port):
    clock, chip = emulated(constant_source(acc=(0.3, -0.2, 9.8)))
    failures, text = run_probe(chip, clock, pty_port[1])
    assert failures == 0 and "(2.1 deg off): level and upright as expected" in text


def test_probe_with_motors_pulses_each_motor_then_coasts(pty_port, tmp_path):
    clock, chip = emulated()
    factory = MockFactory(pin_class=MockPWMPin)
    pwm_root = make_pwm_root(tmp_path)
    wheel_duties, servo_pulses_us = [], set()

    def watch(t0_us, t1_us):  # the hardware-PWM channels, whenever the probe waits
        if read_channel(pwm_root, 0)[0]:
            wheel_duties.append(round(duty(pwm_root, 0), 6))
        if read_channel(pwm_root, 1)[0]:
            servo_pulses_us.add(round(duty(pwm_root, 1) * 20000, 1))
    clock.add_listener(watch)
    failures, text = run_probe(chip, clock, pty_port[1], motors=True, factory=factory, pwm_root=pwm_root)
    assert failures == 0, text
    pulse = round(MOTOR_PULSE_PWM / 255, 6)
    assert ([d for i, d in enumerate(wheel_duties) if i == 0
             or d != wheel_duties[i - 1]][:3] == [pulse, 0, pulse])
    assert read_channel(pwm_root, 0)[1:] == (0, 0)  # off and disabled at the end
    drive = [s.state for s in factory.pin(16).states]
    assert drive == [0, pytest.approx(MOTOR_PULSE_PWM / 255), 0, pytest.approx(MOTOR_PULSE_PWM / 255), 0]
    assert {1368.9, 1575.1} <= servo_pulses_us  # 80 and 100 deg reached
    assert "wheel motor pulsed" in text and "servo    ok" in text


@pytest.mark.parametrize("chip_kw, words", [({"ak8963_present": False}, "no AK8963"),
                                            ({"who_am_i": 0x70}, "no magnetometer on this part")])
def test_probe_reports_a_failing_device_and_goes_on(pty_port, chip_kw, words):
    clock, chip = emulated(**chip_kw)
    failures, text = run_probe(chip, clock, pty_port[1])
    assert failures == 1
    assert "FAIL" in text and words in text
    assert "serial   ok" in text


def test_probe_without_hardware_reports_and_counts_failures(capsys):
    """On a machine without /dev/i2c-1 or /dev/serial0 (like this one), every failure is a message."""
    if os.path.exists("/dev/i2c-1") or os.path.exists("/dev/serial0"):
        pytest.skip("this machine has the Pi's devices")
    from sbmb.commands import probe as probe_command

    lines = []
    failures = probe_command.probe(load_board_config("pi"), out=lines.append)
    text = "\n".join(lines)
    assert failures == 2
    assert "I2C      FAIL" in text and "serial   FAIL" in text and "/dev/serial0" in text


def test_probe_takes_a_board_file_path_as_the_readme_and_installer_print_it(tmp_path, capsys):
    """`sbmb probe --board /etc/sbmb/pi.toml`: a path is a board like a name (was rejected by argparse)."""
    if os.path.exists("/dev/i2c-1") or os.path.exists("/dev/serial0"):
        pytest.skip("this machine has the Pi's devices")
    from sbmb.boards import board_path
    from sbmb.cli import main

    copy = tmp_path / "pi.toml"
    copy.write_text(open(board_path("pi")).read())
    assert main(["probe", "--board", str(copy)]) == 2  # two failures counted: no I2C bus, no serial port here
    assert "I2C      FAIL" in capsys.readouterr().out
    assert main(["probe", "--board", "sim"]) == 2
    assert "probe checks Raspberry Pi boards" in capsys.readouterr().err
