"""The pi board from the packaged pi.toml: emulated MPU-9250 on the I2C adapter, mock pins, a real pty."""

import math
import os
import time

import pytest
import serial
from gpiozero.pins.mock import MockFactory, MockPWMPin

from sysfs_fixtures import make_pwm_root, read_channel
from imu_fixtures import ACC_CHIP, constant_source, emulated, read_every
from sbmb import boards
from sbmb.errors import ConfigError, SensorFault
from sbmb.hal.i2c_smbus import SMBusI2C
from sbmb.core.messages import Setpoint
from sbmb.control.ride import RideControl
from sbmb.hal.mpu9250 import MPU9250
from sbmb.hal.pi_board import open_pi_board
from sbmb.params import load_params
from sbmb.sim.emulated_mpu9250 import EmulatedMPU9250


def pi_config():
    return boards.load_board_config("pi")


class Message:
    """smbus2's i2c_msg shape: one write or read of an I2C_RDWR transaction."""

    def __init__(self, address, data=(), length=0):
        self.address, self.data, self.length = address, list(data), length or len(data)

    @classmethod
    def write(cls, address, data):
        return cls(address, data)

    @classmethod
    def read(cls, address, length):
        return cls(address, length=length)

    def __iter__(self):
        return iter(self.data)


class SMBusOverChip:
    """smbus2's calls answered by the emulated chip (the Linux kernel's part)."""

    def __init__(self, chip):
        self.chip = chip
        self.largest_read = 0

    def i2c_rdwr(self, write, read):
        """Register address, repeated start, `read.length` bytes: one transaction of any length."""
        self.largest_read = max(self.largest_read, read.length)
        read.data = list(self.chip.readfrom_mem(write.address, write.data[0], read.length))

    def write_i2c_block_data(self, address, reg, data):
        assert len(data) <= 32  # the SMBus block limit the adapter must respect
        self.chip.writeto_mem(address, reg, bytes(data))

    def close(self):
        pass


@pytest.fixture
def parts(tmp_path):
    clock, chip = emulated()
    pwm_root = make_pwm_root(tmp_path)
    factory = MockFactory(pin_class=MockPWMPin)
    master, slave = os.openpty()
    port = serial.Serial(os.ttyname(slave), 9600, timeout=0)
    yield clock, chip, factory, master, port, pwm_root
    port.close()
    os.close(master)
    os.close(slave)
    factory.close()


def open_board(parts, config=None, chip=None):
    clock, default_chip, factory, _, port, pwm_root = parts
    bus = SMBusI2C(smbus=SMBusOverChip(chip or default_chip), i2c_msg=Message)
    return open_pi_board(config or pi_config(), i2c_bus=bus, pin_factory=factory, serial_port=port,
                         clock=clock, pwm_root=pwm_root)


def test_board_reads_the_imu_in_the_body_frame_through_the_smbus_adapter(parts):
    board = open_board(parts)
    clock = parts[0]
    sample = read_every(board.imu, clock, 2)[-1]
    assert board.imu.settings["alignment"] == ((1, -1), (0, -1), (2, -1))
    assert sample.acc[0] == pytest.approx(-ACC_CHIP[1], abs=0.01)
    assert sample.acc[2] == pytest.approx(-ACC_CHIP[2], abs=0.01)
    board.close()


def test_adapter_reads_in_one_transaction_of_any_length(parts):
    smbus = SMBusOverChip(parts[1])
    bus = SMBusI2C(smbus=smbus, i2c_msg=Message)
    data = bytearray(118)
    bus.readfrom_mem_into(0x68, 0x00, data)
    assert data[0x75] == 0x71 and smbus.largest_read == 118


def test_a_fifo_burst_longer_than_an_smbus_block_reads_the_fifo_only(parts):
    """FIFO_R_W does not advance: 32-byte blocks at advancing addresses would read WHO_AM_I and beyond."""
    clock, chip = parts[0], parts[1]
    config = pi_config()
    # the FIFO path (pi.toml reads the newest)
    config["imu"].update(read="fifo", dlpf_hz=184, sample_rate_hz=200)
    board = open_board(parts, config)
    clock.advance_us(20000)
    assert chip.fifo_count() >= 3 * 14  # more than one SMBus block is waiting
    sample = board.imu.read()
    assert sample.flags == 0 and sample.acc[2] == pytest.approx(-ACC_CHIP[2], abs=0.01)
    assert board.imu.counters["fifo_samples"] >= 5 and board.imu.counters["register_repairs"] == 0
    board.close()


def test_motors_servo_and_bluetooth_on_the_configured_pins(parts):
    clock, _, factory, master, _, pwm_root = parts
    board = open_board(parts)
    board.wheel_motor.set_pwm(-102)
    assert read_channel(pwm_root, 0) == (1000000, 400000, 1)  # wheel EN on the PWM block, 1 kHz
    assert (factory.pin(5).state, factory.pin(6).state) == (False, True)
    os.write(master, b"5FRRR")
    deadline = time.monotonic() + 5
    while board.commands.protocol.bytes_seen < 5 and time.monotonic() < deadline:
        board.commands.poll()
        time.sleep(0.001)
    ride = RideControl(board, load_params(), 6.0, 255)
    setpoint = Setpoint()
    ride.before(setpoint, 1.0)  # a 1 s period: the speed command ramps all the way to 50 %
    ride.after(True, None)
    clock.advance_us(1000000)  # let the rate-limited servo arrive
    board.steer_servo.update()
    speed = 0.5 * ride.top_speed_m_s
    assert setpoint.speed_m_s == pytest.approx(speed)
    # the model's voltage for the speed and its ramp, plus the P and I parts on the whole speed error
    expected_v = ride.drive.voltage_v(speed, speed / 1.0) + (ride.kp_v_s_m + ride.ki_v_m * 1.0) * speed
    assert ride.drive_pwm == min(255, round(expected_v / 6.0 * 255))
    assert factory.pin(16).state == pytest.approx(ride.drive_pwm / 255)
    assert (factory.pin(20).state, factory.pin(21).state) == (True, False)
    assert board.steer_servo.angle_deg == 93.0
    assert read_channel(pwm_root, 1) == (20000000, round((544 + 93 * 1856 / 180) * 1000), 1)
    board.close()
    for pin in (5, 6, 16, 20, 21):
        assert not factory.pin(pin).state
    assert read_channel(pwm_root, 0) == (1000000, 0, 0) and read_channel(pwm_root, 1) == (20000000, 0, 0)


def test_gpiozero_pwm_when_hardware_pwm_is_off(parts):
    clock, _, factory, _, _, _ = parts
    config = pi_config()
    config["wheel_motor"]["hardware_pwm"] = config["steer_servo"]["hardware_pwm"] = False
    board = open_board(parts, config=config)
    board.wheel_motor.set_pwm(51)
    assert factory.pin(12).state == pytest.approx(0.2) and factory.pin(12).frequency == 1000
    assert factory.pin(13).frequency == 50 and factory.pin(13).state * 20000 == pytest.approx(1472.0)
    board.close()


def test_rear_wheel_pulses_on_a_gpio_input_give_the_wheel_speed(parts):
    clock, _, factory, _, _, _ = parts
    config = pi_config()
    config["speed_sensor"] = {"pin": 26, "pulses_per_rev": 4}
    board = open_board(parts, config=config)
    pin = factory.pin(26)
    assert board.speed_sensor.read_rad_s() == 0.0
    for _ in range(5):  # a magnet passes the hall sensor every 25 ms: it pulls the input low
        clock.advance_us(25000)
        pin.drive_low()
        clock.advance_us(1000)
        pin.drive_high()
    assert board.speed_sensor.pulses == 5
    assert board.speed_sensor.read_rad_s() == pytest.approx(2 * math.pi / 4 / 0.026)
    clock.advance_us(100000)  # no pulse for 0.1 s: at most a quarter turn in that time
    assert board.speed_sensor.read_rad_s() == pytest.approx(2 * math.pi / 4 / (0.1 + 0.001))
    clock.advance_us(500000)
    assert board.speed_sensor.read_rad_s() == 0.0  # stopped (timeout_s 0.5)
    board.close()


def test_a_failing_imu_closes_everything_it_opened(parts):
    absent_chip = EmulatedMPU9250(parts[0], constant_source(), ak8963_present=False)
    with pytest.raises(SensorFault, match="AK8963"):
        open_board(parts, chip=absent_chip)
    board = open_board(parts)  # the pins were released: opening again works
    board.close()


@pytest.mark.parametrize("edit, words", [
    (lambda c: c["wheel_motor"].update(enable=3), r"\[wheel_motor\] unknown key 'enable'"),
    (lambda c: c.update(lidar={}), "unknown section or key 'lidar'"),
    (lambda c: c["imu"].update(accel_range_g=5), "accel_range_g = 5"),
    (lambda c: c["gpio"].update(pin_factory="nosuch"), "pin_factory = 'nosuch' is not installed"),
])
def test_bad_board_files_name_the_key(edit, words, tmp_path):
    config = pi_config()
    edit(config)
    clock, chip = emulated()
    factory = None if config["gpio"]["pin_factory"] == "nosuch" else MockFactory(pin_class=MockPWMPin)
    config["bluetooth"]["enabled"] = False
    with pytest.raises(ConfigError, match=words):
        open_pi_board(config, i2c_bus=chip, pin_factory=factory, clock=clock,
                      pwm_root=make_pwm_root(tmp_path))


def test_driver_settings_in_the_packaged_file_are_valid():
    clock, chip = emulated()
    MPU9250(chip, clock, **pi_config()["imu"]).start()


def test_open_board_by_name_builds_the_pi_board(parts):
    clock, chip, factory, _, port, pwm_root = parts
    board = boards.open_board("pi", i2c_bus=chip, pin_factory=factory, serial_port=port, clock=clock,
                              pwm_root=pwm_root)
    assert board.imu.state == "run" and board.commands is not None
    board.close()


def test_errors_name_the_board_file(tmp_path):
    path = tmp_path / "my-pi.toml"
    path.write_text('factory = "sbmb.hal.pi_board:open_pi_board"\n[servo]\npin = 3\n')
    with pytest.raises(ConfigError, match="my-pi.toml: unknown section or key 'servo'"):
        boards.open_board(str(path), pin_factory=MockFactory(pin_class=MockPWMPin))


def test_a_missing_gpio_backend_is_a_clear_error():
    pytest.importorskip("gpiozero")
    try:
        import lgpio  # noqa: F401
        pytest.skip("lgpio is installed here")
    except ImportError:
        pass
    from sbmb.hal.pi_board import load_pin_factory

    with pytest.raises(ConfigError,
                       match="pin_factory = 'lgpio' needs lgpio: on Pi OS apt install python3-lgpio"):
        load_pin_factory("lgpio")


def test_an_imu_only_board_needs_no_gpio_and_reads_the_imu(monkeypatch):
    """`sbmb calibrate --board pi` opens the IMU alone: gpiozero is never imported, no motor can move."""
    import sys

    for name in [m for m in sys.modules if m.split(".")[0] == "gpiozero"]:
        monkeypatch.delitem(sys.modules, name)
    monkeypatch.setitem(sys.modules, "gpiozero", None)
    clock, chip = emulated()
    board = open_pi_board(pi_config(), i2c_bus=chip, clock=clock, imu_only=True)
    assert board.wheel_motor is None and board.drive_motor is None and board.commands is None
    assert len(board.imu.read().acc) == 3
    board.close()


def test_a_reversed_and_trimmed_servo_keeps_its_angles_meaning(parts):
    """[steer_servo] reverse mirrors the pulse about centre_deg; the rider's straight ahead is the trim."""
    clock, _, _, _, _, pwm_root = parts
    config = pi_config()
    config["steer_servo"].update(reverse=True, centre_deg=96.0, rate_deg_s=0.0)
    board = open_board(parts, config=config)
    board.steer_servo.set_angle_deg(100.0)  # 4 deg right of straight: the horn goes 4 deg the other way
    assert read_channel(pwm_root, 1)[1] == round((544 + 92.0 * 1856 / 180) * 1000)
    ride = RideControl(board, load_params(), 6.0, 255)
    ride.before(Setpoint(), 0.01)
    ride.after(True, None)  # the rider asks for straight ahead
    assert board.steer_servo.angle_deg == 96.0
    assert read_channel(pwm_root, 1)[1] == round((544 + 96.0 * 1856 / 180) * 1000)
    board.close()
