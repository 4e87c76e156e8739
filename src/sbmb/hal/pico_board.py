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

from sbmb.errors import ConfigError

# The longest burst the MPU-9250 driver reads: its whole FIFO (512 bytes).
_LONGEST_BURST_BYTES = 512


def read_sections(board_config):
    """{section: settings with defaults} of a parsed `pico` board file, checked (sbmb.hal.pico_sections,
    imported here only: the running Pico drops it)."""
    from sbmb.hal.pico_sections import read_sections as read

    return read(board_config)


def i2c_timeout_us(freq_hz):
    """machine.I2C's timeout [us] for one transfer: the driver's longest burst at this clock (9 bits a
    byte) and 2 ms more, instead of MicroPython's 50 ms. A chip that NACKs fails at once (EIO); the
    timeout bounds what a hung bus (SCL held low) costs a read."""
    return _LONGEST_BURST_BYTES * 9 * 1000000 // freq_hz + 2000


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
                          freq=i2c["freq_hz"], timeout=i2c_timeout_us(i2c["freq_hz"]))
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
        from sbmb.hal.pico_sections import SECTIONS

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
