"""How the simulated bike is built and wired, and what its board file says about it.

A sim board file has the Pi board's fix keys, which `sbmb bringup` checks and writes:
[imu] alignment and address, [wheel_motor] reverse, [drive_motor] reverse, [steer_servo] centre_deg,
min_deg, max_deg, reverse. Its [sim.wiring] table is the truth they must match:

    imu_alignment         the chip's true mounting, in [imu] alignment's form (chip axis along body x, y, z)
    imu_address           0x68, or 0x69 with the chip's AD0 pin high
    wheel_motor_reversed  the reaction-wheel motor's leads swapped
    drive_motor_reversed  the drive motor's leads swapped
    servo_reversed        the servo turns the bars left as its angle grows
    servo_centre_deg      the servo angle at which the bars are straight (default: the bike's
                          [steer_servo] centre_angle_deg)

A motor's PWM reaches it negated once per reversal (the wiring's and the board file's); the servo's horn
goes to the commanded angle, mirrored about centre_deg when the board file says reverse, and the bars
follow the horn from the true centre, mirrored when the servo is reversed. A board file that matches
its wiring makes a bike that behaves as the unmodified simulation does.
"""

from sbmb import checks
from sbmb.errors import ConfigError
from sbmb.hal.alignment import parse_alignment

IDENTITY = ("+x", "+y", "+z")
ADDRESSES = (0x68, 0x69)

# The board file's sections bring-up fixes: key -> default (the sim's chip lies along the body axes).
SECTIONS = {
    "imu": {"alignment": list(IDENTITY), "address": 0x68},
    "wheel_motor": {"reverse": False},
    "drive_motor": {"reverse": False},
    "steer_servo": {"centre_deg": 90.0, "min_deg": 40.0, "max_deg": 140.0, "reverse": False},
}
WIRING = {"imu_alignment": list(IDENTITY), "imu_address": 0x68, "wheel_motor_reversed": False,
          "drive_motor_reversed": False, "servo_reversed": False, "servo_centre_deg": None}


class Wiring:
    """The parsed [sim.wiring] table (see the module's docstring); servo_centre_deg filled in."""

    def __init__(self, imu_alignment=IDENTITY, imu_address=0x68, wheel_motor_reversed=False,
                 drive_motor_reversed=False, servo_reversed=False, servo_centre_deg=90.0):
        self.imu_alignment = parse_alignment(imu_alignment, "[sim.wiring] imu_alignment")
        self.imu_address = imu_address
        self.wheel_motor_reversed = wheel_motor_reversed
        self.drive_motor_reversed = drive_motor_reversed
        self.servo_reversed = servo_reversed
        self.servo_centre_deg = servo_centre_deg


class Setup:
    """What the board file says (the fix keys, parsed): the sim board's side of the wiring."""

    def __init__(self, sections):
        imu, servo = sections["imu"], sections["steer_servo"]
        self.imu_alignment = parse_alignment(imu["alignment"], "[imu] alignment")
        self.imu_address = imu["address"]
        self.wheel_motor_reverse = sections["wheel_motor"]["reverse"]
        self.drive_motor_reverse = sections["drive_motor"]["reverse"]
        self.servo_centre_deg = servo["centre_deg"]
        self.servo_min_deg = servo["min_deg"]
        self.servo_max_deg = servo["max_deg"]
        self.servo_reverse = servo["reverse"]


def read_wiring(table, params, where):
    """A Wiring from a [sim.wiring] table (None: wired as the board file's defaults say)."""
    table = {} if table is None else table
    if not isinstance(table, dict):
        raise ConfigError("%s: [sim.wiring] must be a table" % where)
    values = {}
    for key, default in WIRING.items():
        name = "%s: [sim.wiring] %s" % (where, key)
        if key not in table:
            values[key] = default
        elif default is None:
            values[key] = checks.number(table[key], name, 0.0, 180.0)
        else:
            values[key] = checks.typed_like(table[key], default, name)
    for key in table:
        if key not in WIRING:
            raise ConfigError("%s: [sim.wiring] unknown key %r; known: %s"
                              % (where, key, ", ".join(sorted(WIRING))))
    if values["imu_address"] not in ADDRESSES:
        raise ConfigError("%s: [sim.wiring] imu_address = %r: expected 0x68 (104) or 0x69 (105)"
                          % (where, values["imu_address"]))
    if values["servo_centre_deg"] is None:
        values["servo_centre_deg"] = params.steer_servo.centre_angle_deg
    try:
        return Wiring(**values)
    except ConfigError as exc:
        raise ConfigError("%s: %s" % (where, exc)) from None


def check_setup(sections, where):
    """ConfigError for a fix key out of range (the servo's angles, the IMU address)."""
    if sections["imu"]["address"] not in ADDRESSES:
        raise ConfigError("%s: [imu] address = %r: expected 0x68 (104) or 0x69 (105)"
                          % (where, sections["imu"]["address"]))
    servo = sections["steer_servo"]
    for key in ("centre_deg", "min_deg", "max_deg"):
        checks.number(servo[key], "%s: [steer_servo] %s" % (where, key), 0.0, 180.0)
    if not servo["min_deg"] <= servo["centre_deg"] <= servo["max_deg"]:
        raise ConfigError("%s: [steer_servo] needs min_deg <= centre_deg <= max_deg, got %g, %g, %g"
                          % (where, servo["min_deg"], servo["centre_deg"], servo["max_deg"]))
    try:
        return Setup(sections)
    except ConfigError as exc:
        raise ConfigError("%s: %s" % (where, exc)) from None
