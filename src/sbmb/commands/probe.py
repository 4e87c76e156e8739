"""`sbmb probe [--board pi|PATH]`: checks each device of a Pi board and prints what it found.

I2C bus, MPU-9250 WHO_AM_I, reset and configuration, AK8963 WIA and fuse-ROM ASA, a second of
samples (gravity direction, rates, field, temperature, error counters), the Bluetooth serial port.
The motors move only with `--motors`: a short pulse each way, then off; the servo swings +-10 deg.
A failing device is reported and the next one still checked; the exit code is the number of failures.
"""

import math

from sbmb.core.clock import MonotonicClock
from sbmb.errors import SensorFault, UserError
from sbmb.hal.i2c_smbus import SMBusI2C
from sbmb.hal.imu_frames import MAG_UT_PER_LSB_16BIT
from sbmb.hal.mpu9250 import PARTS, WHO_AM_I, MPU9250
from sbmb.boards import load_board_config
from sbmb.hal.pi_board import load_pin_factory, open_outputs, open_serial, read_sections
from sbmb.hal.sysfs_pwm import SYSFS_PWM


PI_FACTORY = "sbmb.hal.pi_board:open_pi_board"
MOTOR_PULSE_PWM = 64
MOTOR_PULSE_US = 300000
SAMPLES = 100
G = 9.80665
LEVEL_TOLERANCE_DEG = 10.0


def add_arguments(parser):
    parser.add_argument("--board", default="pi", metavar="pi|PATH",
                        help="the Pi board to probe: pi (the packaged pi.toml) or a board TOML path, e.g. "
                             "/etc/sbmb/pi.toml (default pi)")
    parser.add_argument("--motors", action="store_true",
                        help="pulse each motor briefly and swing the servo: lift the bike first")


def run(args):
    config = load_board_config(args.board)
    if config["factory"] != PI_FACTORY:
        raise UserError("%s: probe checks Raspberry Pi boards (factory %r); this board's factory is %r"
                        % (config["_path"], PI_FACTORY, config["factory"]))
    return probe(config, motors=args.motors)


def probe(board_config, motors=False, i2c_bus=None, pin_factory=None, serial_port=None, clock=None, out=print,
          pwm_root=SYSFS_PWM):
    s = read_sections(board_config)
    clock = clock or MonotonicClock()
    failures = 0
    if i2c_bus is None:
        try:
            i2c_bus = SMBusI2C(s["i2c"]["bus"], s["i2c"]["timeout_ms"])
        except UserError as exc:
            out("I2C      FAIL  %s" % exc)
            return 1 + _probe_rest(s, motors, pin_factory, serial_port, clock, out, pwm_root)
    out("I2C      ok    bus %s" % s["i2c"]["bus"])
    failures += _probe_imu(s["imu"], i2c_bus, clock, out)
    return failures + _probe_rest(s, motors, pin_factory, serial_port, clock, out, pwm_root)


def _probe_imu(settings, bus, clock, out):
    imu = MPU9250(bus, clock, **settings)
    try:
        who = imu.device.read_byte(WHO_AM_I)
        out("MPU-9250 ok    WHO_AM_I 0x%02X: %s at 0x%02X" % (who, PARTS.get(who, ("unknown part",))[0],
                                                          settings["address"]))
        imu.start()
    except SensorFault as exc:
        out("MPU-9250 FAIL  %s" % exc)
        return 1
    out("MPU-9250 ok    reset (back after %.0f ms) and configured: +-%d g, +-%d deg/s, DLPF %d Hz, FIFO %d Hz"
        % (imu.reset_us / 1000.0, settings["accel_range_g"], settings["gyro_range_dps"], settings["dlpf_hz"],
           settings["sample_rate_hz"]))
    if imu.magnetometer is not None:
        asa = imu.magnetometer.asa
        out("AK8963   ok    WIA 0x48, ASA %d %d %d (sensitivity x %.4f %.4f %.4f), 16-bit 100 Hz"
            % (asa + tuple(a / MAG_UT_PER_LSB_16BIT for a in imu.magnetometer.scale_ut)))
    try:
        acc, gyr, mag, n_mag = [0.0] * 3, [0.0] * 3, [0.0] * 3, 0
        for _ in range(SAMPLES):
            clock.sleep_until_us(clock.now_us() + 10000)
            sample = imu.read()
            for i in range(3):
                acc[i] += sample.acc[i] / SAMPLES
                gyr[i] += sample.gyr[i] / SAMPLES
                if sample.mag is not None:
                    mag[i] += sample.mag[i]
            n_mag += sample.mag is not None
    except SensorFault as exc:
        out("samples  FAIL  %s" % exc)
        return 1
    norm = math.sqrt(sum(a * a for a in acc))
    out("samples  ok    acc %+.2f %+.2f %+.2f m/s^2 (|a| %.2f), gyro %+.2f %+.2f %+.2f deg/s, %.1f degC"
        % (tuple(acc) + (norm,) + tuple(math.degrees(g) for g in gyr) + (imu.temperature_degc,)))
    if n_mag:
        out("         mag %+.1f %+.1f %+.1f uT over %d samples" % (tuple(m / n_mag for m in mag) + (n_mag,)))
    out("         counters %s" % ", ".join("%s %d" % kv for kv in sorted(imu.counters.items())))
    tilt_deg = math.degrees(math.acos(max(-1.0, min(1.0, -acc[2] / norm)))) if norm else 180.0
    if abs(norm - G) < 0.1 * G and tilt_deg < LEVEL_TOLERANCE_DEG:
        out("         gravity along body -z (%.1f deg off): level and upright as expected" % tilt_deg)
    else:
        out("         gravity is %.1f deg off body -z: if the bike stands level and still, acc should be "
            "(0, 0, -9.81): fix [imu] alignment" % tilt_deg)
    return 0


def _probe_rest(s, motors, pin_factory, serial_port, clock, out, pwm_root):
    failures = 0
    bt = s["bluetooth"]
    if bt is not None and bt["enabled"]:
        try:
            port = serial_port or open_serial(bt["port"], bt["baud"])
        except UserError as exc:
            out("serial   FAIL  %s" % exc)
            failures += 1
        else:
            waiting = port.read(256)
            out("serial   ok    %s at %d baud, %d bytes waiting"
                % (bt["port"], bt["baud"], len(waiting or b"")))
            if serial_port is None:
                port.close()
    if not motors:
        out("motors   not moved (pass --motors to pulse each motor briefly; lift the bike first)")
        return failures
    try:
        board = open_outputs(s, pin_factory or load_pin_factory(s["gpio"]["pin_factory"]), clock, pwm_root)
    except UserError as exc:
        out("motors   FAIL  %s" % exc)
        return failures + 1
    try:
        for name, motor in (("wheel", board.wheel_motor), ("drive", board.drive_motor)):
            if motor is None:
                continue
            for pwm in (MOTOR_PULSE_PWM, -MOTOR_PULSE_PWM):
                motor.set_pwm(pwm)
                clock.sleep_until_us(clock.now_us() + MOTOR_PULSE_US)
            motor.stop()
            out("motors   ok    %s motor pulsed %+d then %+d PWM for %d ms each, now coasting"
                % (name, MOTOR_PULSE_PWM, -MOTOR_PULSE_PWM, MOTOR_PULSE_US // 1000))
        servo = board.steer_servo
        if servo is not None:
            for deg in (servo.centre_deg - 10, servo.centre_deg + 10, servo.centre_deg):
                servo.set_angle_deg(deg)
                for _ in range(MOTOR_PULSE_US // 10000):
                    clock.sleep_until_us(clock.now_us() + 10000)
                    servo.update()
            out("servo    ok    swung %.0f -> %.0f -> %.0f deg"
                % (servo.centre_deg - 10, servo.centre_deg + 10,
                   servo.centre_deg))
    finally:
        board.close()
    return failures
