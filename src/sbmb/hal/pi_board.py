"""The Raspberry Pi board (board contract, docs/architecture.md) from a parsed `pi` board TOML.

Parts can be handed in instead of the real ones (tests, other buses): `i2c_bus` (MicroPython-shaped
bus), `pin_factory` (a gpiozero pin factory), `serial_port` (a pyserial-like port), `clock`, `pwm_root`
(where the sysfs PWM chips are, for sections with hardware_pwm = true).
"""

from sbmb import checks
from sbmb.core.clock import MonotonicClock
from sbmb.errors import ConfigError
from sbmb.hal.board_sections import read_board_sections
from sbmb.hal.bluetooth import RcLink, RcProtocol
from sbmb.hal.i2c_smbus import SMBusI2C
from sbmb.hal.l293d import L293DChannel
from sbmb.hal.mpu9250 import SETTINGS as IMU_SETTINGS
from sbmb.hal.mpu9250 import MPU9250
from sbmb.hal.mpu9250 import check_settings as check_imu_settings
from sbmb.hal.servo import Servo
from sbmb.hal.sysfs_pwm import SYSFS_PWM, SysfsPWM
from sbmb.hal.wheel_pulses import PulseSpeed

SECTIONS = {
    "gpio": {"pin_factory": "lgpio", "sysfs_pwm": SYSFS_PWM},
    "i2c": {"bus": 1, "timeout_ms": 20},
    "imu": dict((key, value[0]) for key, value in IMU_SETTINGS.items()),
    "wheel_motor": {"enable_pin": 12, "in1_pin": 5, "in2_pin": 6, "pwm_hz": 1000, "dead_time_us": 500,
                    "reverse": False, "hardware_pwm": False, "pwm_chip": 0, "pwm_channel": 0},
    "drive_motor": {"enable_pin": 16, "in1_pin": 20, "in2_pin": 21, "pwm_hz": 1000, "dead_time_us": 500,
                    "reverse": False, "max_pwm": 255, "hardware_pwm": False, "pwm_chip": 0, "pwm_channel": 0},
    "steer_servo": {"pin": 13, "min_deg": 40.0, "max_deg": 140.0, "centre_deg": 90.0, "rate_deg_s": 120.0,
                    "reverse": False, "hardware_pwm": False, "pwm_chip": 0, "pwm_channel": 1},
    "bluetooth": {"enabled": True, "port": "/dev/serial0", "baud": 9600, "link_timeout_s": 0.5,
                  "step_deg": 1.0, "speed": 1.0},
    "speed_sensor": {"pin": 26, "pulses_per_rev": 8, "pull_up": True, "timeout_s": 0.5},
}
OPTIONAL = ("drive_motor", "steer_servo", "bluetooth", "speed_sensor")


# (section, key) -> (lo, hi) of the numbers: BCM GPIO numbers, servo degrees, rates.
_PIN = (0, 53)
RANGES = dict(
    [((m, k), _PIN) for m in ("wheel_motor", "drive_motor") for k in ("enable_pin", "in1_pin", "in2_pin")]
    + [((m, "pwm_hz"), (1, 1e6)) for m in ("wheel_motor", "drive_motor")]
    + [((m, "dead_time_us"), (0, 1e5)) for m in ("wheel_motor", "drive_motor")]
    + [((m, k), (0, 16)) for m in ("wheel_motor", "drive_motor",
                                   "steer_servo") for k in ("pwm_chip", "pwm_channel")]
    + [(("steer_servo", k), (0.0, 180.0)) for k in ("min_deg", "max_deg", "centre_deg")]
    + [(("steer_servo", "pin"), _PIN), (("steer_servo", "rate_deg_s"), (0.0, 1e4)),
       (("drive_motor", "max_pwm"), (0, 255)), (("i2c", "bus"), (0, 255)),
       (("i2c", "timeout_ms"), (1, 10000)),
       (("bluetooth", "baud"), (300, 4000000)), (("bluetooth", "link_timeout_s"), (0.05, 60.0)),
       (("bluetooth", "step_deg"), (0.0, 90.0)), (("bluetooth", "speed"), (0.0, 1.0)),
       (("speed_sensor", "pin"), _PIN), (("speed_sensor", "pulses_per_rev"), (1, 1000)),
       (("speed_sensor", "timeout_s"), (0.01, 60.0))])


def read_sections(board_config):
    """{section: settings with defaults}; unknown keys and sections, values of the wrong kind or out of
    range raise ConfigError naming the file, the section and the key."""
    s = read_board_sections(board_config, SECTIONS, OPTIONAL, "pi board")
    where = board_config.get("_path", "pi board")
    for (section, key), (lo, hi) in RANGES.items():
        if s[section] is not None:
            checks.number(s[section][key], "%s: [%s] %s" % (where, section, key), lo, hi)
    try:
        check_imu_settings(s["imu"])
    except ConfigError as exc:
        raise ConfigError("%s: [%s" % (where, str(exc).replace("imu: ", "imu] ", 1))) from None
    return s


def load_pin_factory(name):
    """A gpiozero pin factory by its entry-point name (lgpio, pigpio, rpigpio, native, mock)."""
    from importlib.metadata import entry_points

    for entry in entry_points(group="gpiozero_pin_factories"):
        if entry.name == name:
            try:
                factory_class = entry.load()
            except ImportError as exc:
                raise ConfigError("pi board: [gpio] pin_factory = %r needs %s: on Pi OS apt install "
                                  "python3-lgpio (tools/install-pi.sh)" % (name, exc.name))
            try:
                return factory_class()
            except Exception as exc:  # each backend raises its own error type
                raise ConfigError("pi board: [gpio] pin_factory = %r cannot start (%s): not a Raspberry Pi, "
                                  "or no access to /dev/gpiochip* (join the gpio group)" % (name, exc))
    raise ConfigError("pi board: [gpio] pin_factory = %r is not installed; install the pi extra "
                      "(pip install 'sbmb[pi]') or pick one of lgpio, pigpio, rpigpio" % name)


class PiBoard:
    def __init__(self, clock, imu, wheel_motor, drive_motor, steer_servo, commands, devices, closers):
        self.clock = clock
        self.imu = imu
        self.wheel_motor = wheel_motor
        self.drive_motor = drive_motor
        self.steer_servo = steer_servo
        self.wheel_encoder = None
        self.speed_sensor = None
        self.commands = commands
        self.max_drive_pwm = 255
        self._devices = devices
        self._closers = closers

    def emergency_stop(self):
        """Motors off; safe from another thread (the output watchdog's trip while the loop is stuck)."""
        for motor in (self.wheel_motor, self.drive_motor):
            if motor is not None:
                motor.stop()

    def close(self):
        """Motors off, servo relaxed, ports and pins released. Safe to call twice."""
        for motor in (self.wheel_motor, self.drive_motor):  # None on an IMU-only board
            if motor is not None:
                motor.stop()
        if self.steer_servo is not None:
            self.steer_servo.relax()
        for close in self._closers:
            close()
        for device in self._devices:
            device.close()
        self._closers, self._devices = [], []


def open_outputs(sections, pin_factory, clock, pwm_root=SYSFS_PWM):
    """A PiBoard with the motors, the servo and the rear-wheel speed sensor (no IMU, no Bluetooth), from
    `read_sections` output.

    A section with `hardware_pwm = true` drives its PWM pin through sysfs (`pwm_root`) instead of gpiozero."""
    from gpiozero import DigitalInputDevice, DigitalOutputDevice, PWMOutputDevice

    devices = []

    def output(cls, pin, **kw):
        device = cls(pin, pin_factory=pin_factory, **kw)
        devices.append(device)
        return device

    def pwm_output(cfg, pin, frequency_hz):
        if not cfg["hardware_pwm"]:
            return output(PWMOutputDevice, pin, frequency=frequency_hz)
        device = SysfsPWM(cfg["pwm_chip"], cfg["pwm_channel"], frequency_hz, pwm_root)
        devices.append(device)
        return device

    def motor(cfg):
        enable = pwm_output(cfg, cfg["enable_pin"], cfg["pwm_hz"])
        in1 = output(DigitalOutputDevice, cfg["in1_pin"])
        in2 = output(DigitalOutputDevice, cfg["in2_pin"])
        return L293DChannel(enable, in1, in2, clock, cfg["dead_time_us"], cfg["reverse"])

    board = PiBoard(clock, None, None, None, None, None, devices, [])
    try:
        board.wheel_motor = motor(sections["wheel_motor"])
        if sections["drive_motor"] is not None:
            board.drive_motor = motor(sections["drive_motor"])
            board.max_drive_pwm = sections["drive_motor"]["max_pwm"]
        servo = sections["steer_servo"]
        if servo is not None:
            board.steer_servo = Servo(pwm_output(servo, servo["pin"], 50), clock, servo["min_deg"],
                                      servo["max_deg"], servo["centre_deg"], servo["rate_deg_s"],
                                      reverse=servo["reverse"])
        pulses = sections["speed_sensor"]
        if pulses is not None:
            if pulses["pulses_per_rev"] < 1:
                raise ConfigError("pi board: [speed_sensor] pulses_per_rev = %r must be >= 1"
                                  % pulses["pulses_per_rev"])
            sensor = PulseSpeed(clock, pulses["pulses_per_rev"], pulses["timeout_s"])
            edge = output(DigitalInputDevice, pulses["pin"], pull_up=pulses["pull_up"])
            edge.when_activated = lambda: sensor.pulse()
            board.speed_sensor = sensor
    except BaseException:
        board.close()
        raise
    return board


def open_pi_board(board_config, i2c_bus=None, pin_factory=None, serial_port=None, clock=None, port=None,
                  pwm_root=None, imu_only=False):
    """Builds every part and starts the IMU; on a failure everything opened so far is closed again.

    `port` replaces the [bluetooth] serial port (`sbmb run --port`). `imu_only`: the IMU alone, no GPIO,
    motors or Bluetooth (calibration: no motor libraries needed, nothing can move)."""
    s = read_sections(board_config)
    clock = clock or MonotonicClock()
    if imu_only:
        board = PiBoard(clock, None, None, None, None, None, [], [])
    else:
        board = open_outputs(s, pin_factory or load_pin_factory(s["gpio"]["pin_factory"]), clock,
                             pwm_root or s["gpio"]["sysfs_pwm"])
    try:
        bt = s["bluetooth"]
        if bt is not None and bt["enabled"] and not imu_only:
            serial_port = serial_port or open_serial(port or bt["port"], bt["baud"])
            board._closers.append(serial_port.close)
            limits = s["steer_servo"] or SECTIONS["steer_servo"]
            protocol = RcProtocol(limits["min_deg"], limits["max_deg"], limits["centre_deg"], bt["step_deg"],
                                  bt["speed"], bt["link_timeout_s"])
            board.commands = RcLink(serial_port, clock, protocol)
        if i2c_bus is None:
            i2c_bus = SMBusI2C(s["i2c"]["bus"], s["i2c"]["timeout_ms"])
            board._closers.append(i2c_bus.close)
        board.imu = MPU9250(i2c_bus, clock, **s["imu"])
        board.imu.start()
    except BaseException:
        board.close()
        raise
    return board


def outputs_off(board_config, pin_factory=None, pwm_root=None):
    """Every output of the board to its safe state, from a fresh process: EN low, both inputs low, the
    hardware PWM channels at duty 0 and disabled, the servo without pulses. What systemd's ExecStopPost
    runs after any exit, SIGKILL included (the sysfs PWM keeps its last duty when its process dies).
    Returns what it did, in one line."""
    s = read_sections(board_config)
    board = open_outputs(s, pin_factory or load_pin_factory(s["gpio"]["pin_factory"]), MonotonicClock(),
                         pwm_root or s["gpio"]["sysfs_pwm"])
    parts = [name for name in ("wheel_motor", "drive_motor", "steer_servo") if s[name] is not None]
    board.close()
    return "outputs off: %s (EN and IN pins low, hardware PWM at duty 0 and disabled)" % ", ".join(parts)


def open_serial(port, baud):
    """A pyserial port that never blocks (timeout 0); ConfigError names the port when it cannot open."""
    import serial

    try:
        return serial.Serial(port, baud, timeout=0)
    except serial.SerialException as exc:
        raise ConfigError("pi board: [bluetooth] port %r cannot be opened (%s); enable the UART "
                          "(tools/install-pi.sh) or set enabled = false" % (port, exc))
