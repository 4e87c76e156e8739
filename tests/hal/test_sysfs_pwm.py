"""Hardware PWM through sysfs files: period, duty, enable, export and the errors."""

import pytest

from sysfs_fixtures import make_pwm_root, read_channel
from sbmb.core.clock import VirtualClock
from sbmb.errors import ConfigError
from sbmb.hal.servo import Servo
from sbmb.hal.sysfs_pwm import SysfsPWM


def test_servo_pulses_on_the_pwm_block(tmp_path):
    root = make_pwm_root(tmp_path)
    pwm = SysfsPWM(0, 1, 50, root)
    assert read_channel(root, 1) == (20000000, 0, 1)
    servo = Servo(pwm, VirtualClock())
    assert read_channel(root, 1) == (20000000, 1472000, 1)
    servo.set_angle_deg(140)
    assert read_channel(root, 1)[1] == pytest.approx(1987556, abs=1)
    pwm.close()
    assert read_channel(root, 1) == (20000000, 0, 0)
    assert open(tmp_path / "pwm" / "pwmchip0" / "unexport").read() == ""  # it was exported before: left so


def test_an_unexported_channel_is_exported_and_released(tmp_path):
    root = make_pwm_root(tmp_path, channels=())
    with pytest.raises(ConfigError, match="pwm0 did not appear"):
        SysfsPWM(0, 0, 1000, root)  # a plain directory does not create the channel as the kernel would
    assert open(tmp_path / "pwm" / "pwmchip0" / "export").read() == "0\n"


def test_duty_is_clamped(tmp_path):
    root = make_pwm_root(tmp_path)
    pwm = SysfsPWM(0, 0, 1000, root)
    pwm.value = 1.7
    assert read_channel(root, 0) == (1000000, 1000000, 1)
    pwm.value = -1
    assert read_channel(root, 0)[1] == 0


def test_missing_chip_says_how_to_enable_it(tmp_path):
    with pytest.raises(ConfigError, match="pwmchip3 does not exist; add dtoverlay=pwm-2chan"):
        SysfsPWM(3, 0, 50, str(tmp_path))
