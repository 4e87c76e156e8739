"""The sim board's [sim.wiring] (how the bike is built) against its board file's fix keys."""

import math

import pytest

from sbmb.boards import load_board_config
from sbmb.errors import ConfigError, SensorFault
from sbmb.hal.alignment import all_rotations, format_alignment, parse_alignment
from sbmb.params import load_params
from sbmb.sim.board import open_sim_board

G = 9.81


def all_mountings():
    """The 24 right-handed 90-degree mountings, in the board file's form."""
    return [format_alignment(a) for a in all_rotations()]


def sim_config(wiring=None, **sections):
    config = load_board_config("sim")
    config["sim"] = dict(config["sim"], lean_deg=0.0, hold_s=100.0, ideal_sensors=True)
    config["sim"]["wiring"] = dict(config["sim"]["wiring"], **(wiring or {}))
    for name, values in sections.items():
        config[name] = dict(config[name], **values)
    return config


def test_there_are_24_mountings():
    assert len(all_mountings()) == 24
    assert format_alignment(parse_alignment(["-y", "-x", "-z"])) == ["-y", "-x", "-z"]


@pytest.mark.parametrize("mounting", all_mountings(), ids=lambda m: "".join(m))
def test_a_board_file_that_matches_the_mounting_reads_gravity_down_the_body_z(mounting):
    board = open_sim_board(sim_config({"imu_alignment": mounting}, imu={"alignment": mounting}))
    acc = board.imu.read().acc
    assert acc == pytest.approx((0.0, 0.0, -G), abs=0.01)


def test_a_board_file_that_does_not_match_sees_gravity_elsewhere():
    board = open_sim_board(sim_config({"imu_alignment": ["-y", "-x", "-z"]}))  # the file says +x +y +z
    acc = board.imu.read().acc
    assert acc == pytest.approx((0.0, 0.0, G), abs=0.01)  # chip z points up: face down on the frame
    board = open_sim_board(sim_config({"imu_alignment": ["+z", "+y", "-x"]}))  # chip x up, chip z forward
    assert board.imu.read().acc == pytest.approx((G, 0.0, 0.0), abs=0.01)


@pytest.mark.parametrize("wired,fixed,sign",
                         [(False, False, 1), (True, False, -1), (False, True, -1), (True, True, 1)])
def test_motor_signs(wired, fixed, sign):
    board = open_sim_board(sim_config({"wheel_motor_reversed": wired, "drive_motor_reversed": wired},
                                      wheel_motor={"reverse": fixed}, drive_motor={"reverse": fixed}))
    board.wheel_motor.set_pwm(100)
    board.drive_motor.set_pwm(-50)
    board.clock.sleep_until_us(20000)
    assert math.copysign(1, board.wheel_driver.applied_voltage_v) == sign
    assert math.copysign(1, board.drive_driver.applied_voltage_v) == -sign


def test_servo_bars_follow_the_true_centre_and_direction():
    board = open_sim_board(sim_config({"servo_reversed": True, "servo_centre_deg": 97.0}))
    servo = board.steer_servo
    servo.set_angle_deg(100.0)
    # the horn at 100, three degrees right of centre: bars left
    assert servo.bars_deg() == pytest.approx(-3.0)
    board = open_sim_board(sim_config({"servo_reversed": True, "servo_centre_deg": 97.0},
                                      steer_servo={"reverse": True, "centre_deg": 97.0}))
    board.steer_servo.set_angle_deg(100.0)
    assert board.steer_servo.bars_deg() == pytest.approx(3.0)
    board.steer_servo.set_angle_deg(170.0)
    assert board.steer_servo.bars_deg() == pytest.approx(140.0 - 97.0)  # clamped at max_deg


def test_the_imu_address_must_match():
    with pytest.raises(SensorFault, match="no MPU-9250 answers at 0x68"):
        open_sim_board(sim_config({"imu_address": 0x69}))
    open_sim_board(sim_config({"imu_address": 0x69}, imu={"address": 0x69}))


@pytest.mark.parametrize("wiring,message", [
    ({"wheel_reversed": True}, "unknown key 'wheel_reversed'"),
    ({"imu_alignment": ["+x", "+x", "+z"]}, "uses a chip axis twice"),
    ({"imu_alignment": ["-x", "+y", "+z"]}, "mirror image"),
    ({"servo_centre_deg": float("nan")}, "servo_centre_deg: expected a finite number"),
    ({"servo_centre_deg": 200.0}, "servo_centre_deg = 200.0 is out of range"),
    ({"imu_address": 0x70}, "imu_address = 112"),
    ({"servo_reversed": 1}, "servo_reversed"),
])
def test_bad_wiring_is_one_line_naming_the_key(wiring, message):
    with pytest.raises(ConfigError, match=message) as info:
        open_sim_board(sim_config(wiring))
    assert "\n" not in str(info.value) and "sim.wiring" in str(info.value)


def test_bad_fix_keys_name_the_key():
    with pytest.raises(ConfigError, match=r"\[steer_servo\] needs min_deg <= centre_deg <= max_deg"):
        open_sim_board(sim_config(steer_servo={"centre_deg": 150.0}))
    with pytest.raises(ConfigError, match=r"\[imu\] address = 7"):
        open_sim_board(sim_config(imu={"address": 7}))


def test_a_board_file_without_wiring_is_the_unchanged_simulation():
    config = {"name": "sim", "factory": "sbmb.sim.board:open_sim_board", "sim": {"ideal_sensors": True}}
    board = open_sim_board(config, params=load_params())
    assert board.imu_model.mounting is None and board.imu_model.alignment is None
    assert board.wheel_motor.sign == 1 and board.steer_servo.bars_deg() == 0.0
