"""The `pico` board file's sections, defaults and ranges, and their check (MicroPython-safe): what
`sbmb pico bundle` checks on the desk and the Pico again before it opens the board (sbmb.hal.pico_board).
Only the start needs it: the Pico's runtime drops it once the loop is built.
"""

from sbmb import checks
from sbmb.errors import ConfigError
from sbmb.hal.board_sections import read_board_sections
from sbmb.hal.mpu9250 import SETTINGS as IMU_SETTINGS
from sbmb.hal.mpu9250 import check_settings as check_imu_settings

_MOTOR = {"enable_pin": 6, "in1_pin": 7, "in2_pin": 8, "pwm_hz": 1000, "dead_time_us": 500, "reverse": False}
SECTIONS = {
    "i2c": {"bus": 0, "sda_pin": 4, "scl_pin": 5, "freq_hz": 400000},
    "imu": dict((key, IMU_SETTINGS[key][0]) for key in IMU_SETTINGS),
    "wheel_motor": dict(_MOTOR),
    "drive_motor": dict(_MOTOR, enable_pin=10, in1_pin=11, in2_pin=12, max_pwm=255),
    "steer_servo": {"pin": 15, "min_deg": 40.0, "max_deg": 140.0, "centre_deg": 90.0, "rate_deg_s": 120.0},
    "bluetooth": {"enabled": True, "uart": 0, "tx_pin": 0, "rx_pin": 1, "baud": 9600, "link_timeout_s": 0.5,
                  "step_deg": 1.0, "speed": 1.0},
    "watchdog": {"enabled": True, "timeout_ms": 200},
    "speed_sensor": {"pin": 14, "pulses_per_rev": 8, "pull_up": True, "timeout_s": 0.5},
}
OPTIONAL = ("drive_motor", "steer_servo", "bluetooth", "speed_sensor")

_GPIO = (0, 29)  # GP0 ... GP28 on the Pico's header (GP29 reads VSYS)
RANGES = (
    ("i2c", "bus", (0, 1)), ("i2c", "sda_pin", _GPIO), ("i2c", "scl_pin", _GPIO),
    ("i2c", "freq_hz", (10000, 1000000)),
    ("wheel_motor", "enable_pin", _GPIO), ("wheel_motor", "in1_pin", _GPIO),
    ("wheel_motor", "in2_pin", _GPIO),
    ("wheel_motor", "pwm_hz", (8, 100000)), ("wheel_motor", "dead_time_us", (0, 100000)),
    ("drive_motor", "enable_pin", _GPIO), ("drive_motor", "in1_pin", _GPIO),
    ("drive_motor", "in2_pin", _GPIO),
    ("drive_motor", "pwm_hz", (8, 100000)), ("drive_motor", "dead_time_us", (0, 100000)),
    ("drive_motor", "max_pwm", (0, 255)),
    ("steer_servo", "pin", _GPIO), ("steer_servo", "min_deg", (0.0, 180.0)),
    ("steer_servo", "max_deg", (0.0, 180.0)),
    ("steer_servo", "centre_deg", (0.0, 180.0)), ("steer_servo", "rate_deg_s", (0.0, 1e4)),
    ("bluetooth", "uart", (0, 1)), ("bluetooth", "tx_pin", _GPIO), ("bluetooth", "rx_pin", _GPIO),
    ("bluetooth", "baud", (300, 921600)), ("bluetooth", "link_timeout_s", (0.05, 60.0)),
    ("bluetooth", "step_deg", (0.0, 90.0)), ("bluetooth", "speed", (0.0, 1.0)),
    ("watchdog", "timeout_ms", (1, 8388)),  # the RP2040's longest
    ("speed_sensor", "pin", _GPIO), ("speed_sensor", "pulses_per_rev", (1, 1000)),
    ("speed_sensor", "timeout_s", (0.01, 60.0)),
)


def read_sections(board_config):
    """{section: settings with defaults}; unknown keys and sections, values of the wrong kind or out of
    range, and a GPIO used twice raise ConfigError naming the file, the section and the key."""
    s = read_board_sections(board_config, SECTIONS, OPTIONAL, "pico board")
    where = board_config.get("_path", "pico board")
    for section, key, (lo, hi) in RANGES:
        if s[section] is not None:
            checks.number(s[section][key], "%s: [%s] %s" % (where, section, key), lo, hi)
    try:
        check_imu_settings(s["imu"])
    except ConfigError as exc:
        raise ConfigError("%s: [%s" % (where, str(exc).replace("imu: ", "imu] ", 1)))
    used = {}
    for section, key in _pins(s):
        pin = s[section][key]
        if pin in used:
            raise ConfigError("%s: [%s] %s = %d is already [%s] %s"
                              % ((where, section, key, pin) + used[pin]))
        used[pin] = (section, key)
    return s


def _pins(s):
    names = (("i2c", ("sda_pin", "scl_pin")), ("wheel_motor", ("enable_pin", "in1_pin", "in2_pin")),
             ("drive_motor", ("enable_pin", "in1_pin", "in2_pin")), ("steer_servo", ("pin",)),
             ("bluetooth", ("tx_pin", "rx_pin")), ("speed_sensor", ("pin",)))
    out = []
    for section, keys in names:
        if s[section] is not None and (section != "bluetooth" or s[section]["enabled"]):
            for key in keys:
                out.append((section, key))
    return out
