"""The Raspberry Pi Pico board (board contract, docs/architecture.md) on MicroPython's `machine` API.

`read_sections` checks a parsed `pico` board file (on the desk when bundling, and again on the Pico);
`open_pico_board` builds the parts on the Pico: the MPU-9250 driver on `machine.I2C`, the L293D
channels on `machine.PWM` and two `Pin`s each, the servo on a 50 Hz `machine.PWM`, the HC-05 on
`machine.UART`, the rear-wheel pulse sensor on a `Pin` interrupt, the clock on `time.ticks_us`
(sbmb.core.clock). `board.watchdog` (when [watchdog] is enabled) is started by the runtime just before
the loop: `machine.WDT` resets the chip when it is not fed for `timeout_ms`, and a reset leaves every
pin an input with its pull-down on, so both L293D enables read low. MicroPython-safe; `machine` is only
imported when the board is opened.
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


class PicoBoard:
    def __init__(self, clock):
        self.clock = clock
        self.imu = None
        self.wheel_motor = None
        self.drive_motor = None
        self.steer_servo = None
        self.wheel_encoder = None
        self.speed_sensor = None
        self.commands = None
        self.max_drive_pwm = 255
        self.watchdog = None  # (timeout_ms) until the runtime starts it, then the machine.WDT
        self._outputs = []

    def emergency_stop(self):
        for motor in (self.wheel_motor, self.drive_motor):
            if motor is not None:
                motor.stop()

    def close(self):
        """Motors off, servo relaxed, every output low. Safe to call twice."""
        self.emergency_stop()
        if self.steer_servo is not None:
            self.steer_servo.relax()
        for output in self._outputs:
            output.close()
        self._outputs = []


def open_pico_board(board_config, clock=None, port=None, imu_only=False):
    """Builds every part on the Pico and starts the IMU; on a failure everything built so far is turned
    off again. `imu_only`: the IMU alone (nothing that can move)."""
    try:
        import machine
    except ImportError:
        raise ConfigError("the pico board runs on a Raspberry Pi Pico under MicroPython: build its files "
                          "with sbmb pico bundle, copy them with sbmb pico deploy (docs/pico.md)")
    from sbmb.core.clock import MonotonicClock
    from sbmb.hal.mpu9250 import MPU9250

    s = read_sections(board_config)
    board = PicoBoard(clock or MonotonicClock())
    try:
        if not imu_only:
            _open_outputs(board, s, machine)
        i2c = s["i2c"]
        bus = machine.I2C(i2c["bus"], sda=machine.Pin(i2c["sda_pin"]), scl=machine.Pin(i2c["scl_pin"]),
                          freq=i2c["freq_hz"])
        board.imu = MPU9250(bus, board.clock, **s["imu"])
        board.imu.start()
    except BaseException:
        board.close()
        raise
    if s["watchdog"]["enabled"] and not imu_only:
        board.watchdog = s["watchdog"]["timeout_ms"]
    return board


def _open_outputs(board, s, machine):
    from sbmb.hal.bluetooth import RcLink, RcProtocol
    from sbmb.hal.l293d import L293DChannel
    from sbmb.hal.machine_io import PinOutput, PwmOutput
    from sbmb.hal.servo import Servo
    from sbmb.hal.wheel_pulses import PulseSpeed

    def output(o):
        board._outputs.append(o)
        return o

    def motor(cfg):
        return L293DChannel(output(PwmOutput(cfg["enable_pin"], cfg["pwm_hz"])),
                            output(PinOutput(cfg["in1_pin"])),
                            output(PinOutput(cfg["in2_pin"])), board.clock, cfg["dead_time_us"],
                            cfg["reverse"])

    board.wheel_motor = motor(s["wheel_motor"])
    if s["drive_motor"] is not None:
        board.drive_motor = motor(s["drive_motor"])
        board.max_drive_pwm = s["drive_motor"]["max_pwm"]
    servo = s["steer_servo"]
    if servo is not None:
        board.steer_servo = Servo(output(PwmOutput(servo["pin"], 50)), board.clock, servo["min_deg"],
                                  servo["max_deg"], servo["centre_deg"], servo["rate_deg_s"])
    bt = s["bluetooth"]
    if bt is not None and bt["enabled"]:
        uart = machine.UART(bt["uart"], bt["baud"], tx=machine.Pin(bt["tx_pin"]),
                            rx=machine.Pin(bt["rx_pin"]), timeout=0)
        limits = servo or SECTIONS["steer_servo"]
        protocol = RcProtocol(limits["min_deg"], limits["max_deg"], limits["centre_deg"], bt["step_deg"],
                              bt["speed"], bt["link_timeout_s"])
        board.commands = RcLink(uart, board.clock, protocol)
    pulses = s["speed_sensor"]
    if pulses is not None:
        sensor = PulseSpeed(board.clock, pulses["pulses_per_rev"], pulses["timeout_s"])
        pin = machine.Pin(pulses["pin"], machine.Pin.IN, machine.Pin.PULL_UP if pulses["pull_up"] else None)
        pin.irq(lambda _pin: sensor.pulse(),
                machine.Pin.IRQ_FALLING if pulses["pull_up"] else machine.Pin.IRQ_RISING)
        board.speed_sensor = sensor
