"""The `bridge` board: the Nano (firmware/arduino/sbmb_bridge) on a serial port (docs/protocol.md).

`imu.read()` gives the newest streamed sample in SI units and the body frame (raw counts at the
configured full scale -> units -> AK8963 axes to chip axes -> the configured alignment), with the
Nano's clipping flags (`sbmb.hal.saturation`: a clipped accelerometer is flagged, persistent clipping is
a SensorFault "saturated"); it waits up to `imu_timeout_s` for a fresh one and raises SensorFault when
the stream stops or the Nano reports a fault. The handshake checks the firmware's protocol version and
that the Nano runs the MPU-9250 at the board file's full scale ([imu] accel_range_g, gyro_range_dps):
a mismatch is a ConfigError naming both. The actuators share one SET_OUTPUTS frame: it is sent when a
value changes and at least every `heartbeat_s`, which keeps the Nano's 200 ms link watchdog fed.
When the Nano disarmed itself (its link watchdog, a lost MPU-9250, or unseen while the port was gone:
it answers NOT_ARMED) the next read raises SensorFault once, and motor commands stay refused until
`arm_outputs()` (the loop calls it when the supervisor arms again, after a reset) sends ARM; the Nano must
confirm it within `open_timeout_s`. `link_ok()` (the supervisor's link check) asks for STATUS every 0.1 s: no
answer for 0.3 s is a link down, which also shows a Pi -> Nano direction that is broken while the IMU stream
still arrives.
`close()` always tries to stop the motors and disarm the Nano, and never raises.
"""

import logging

from sbmb import checks
from sbmb.core.clock import MonotonicClock
from sbmb.core.messages import ImuSample
from sbmb.errors import LINK, NANO, REGISTER, ConfigError, SensorFault
from sbmb.hal.alignment import parse_alignment
from sbmb.hal.bluetooth import RcProtocol
from sbmb.hal.board_sections import read_board_sections
from sbmb.hal.bridge import protocol as P
from sbmb.hal.bridge.link import BridgeLink, open_pyserial
from sbmb.hal.imu_frames import (
    ACCEL_LSB_PER_G,
    GYRO_LSB_PER_DPS,
    MAG_UT_PER_LSB_16BIT,
    accel_m_s2_per_count,
    ak8963_to_chip,
    asa_factor,
    gyro_rad_s_per_count,
)
from sbmb.hal.saturation import SaturationWatch

log = logging.getLogger(__name__)

FIRMWARE_MAJOR = 2
REPAIR_LIMIT = 3  # register repairs the Nano may report within REPAIR_WINDOW_US before a sensor fault
REPAIR_WINDOW_US = 1000000
STATUS_EVERY_US = 100000  # link_ok() asks for STATUS this often ...
LINK_DOWN_US = 300000  # ... and the link is down when none came for this long

SECTIONS = {
    "link": {"port": "/dev/ttyUSB0", "baud": 115200, "imu_timeout_s": 0.05, "heartbeat_s": 0.05,
             "reconnect_s": 0.5, "open_timeout_s": 2.0},
    "imu": {"alignment": ["-y", "-x", "-z"], "accel_range_g": 4, "gyro_range_dps": 500},
    "wheel_motor": {"reverse": False},
    "drive_motor": {"max_pwm": 255, "reverse": False},
    "steer_servo": {"min_deg": 40.0, "max_deg": 140.0, "centre_deg": 90.0, "reverse": False},
    "bluetooth": {"enabled": True, "link_timeout_s": 0.5, "step_deg": 1.0, "speed": 1.0},
}
# (section, key, lowest, highest): numbers checked finite and in range when the file is read.
RANGES = (
    ("link", "baud", 1200, 2000000), ("link", "imu_timeout_s", 0.001, 10.0),
    ("link", "heartbeat_s", 0.001, 0.19),
    ("link", "reconnect_s", 0.01, 60.0), ("link", "open_timeout_s", 0.1, 60.0),
    ("drive_motor", "max_pwm", 0, P.PWM_MAX),
    ("steer_servo", "min_deg", 0.0, P.SERVO_CDEG_MAX / 100.0),
    ("steer_servo", "max_deg", 0.0, P.SERVO_CDEG_MAX / 100.0),
    ("steer_servo", "centre_deg", 0.0, P.SERVO_CDEG_MAX / 100.0),
    ("bluetooth", "link_timeout_s", 0.01, 60.0), ("bluetooth", "step_deg", 0.0, 90.0),
    ("bluetooth", "speed", 0.0, 1.0),
)


def read_sections(board_config):
    """{section: settings with defaults}; unknown keys and sections, and values of the wrong kind or
    out of range, raise ConfigError naming the file, section and key."""
    sections = read_board_sections(board_config, SECTIONS, (), "bridge board")
    source = board_config.get("_path", "bridge board")
    for section, key, low, high in RANGES:
        checks.number(sections[section][key], "%s: [%s] %s" % (source, section, key), low, high)
    servo = sections["steer_servo"]
    if not servo["min_deg"] < servo["centre_deg"] < servo["max_deg"]:
        raise ConfigError("%s: [steer_servo] needs min_deg < centre_deg < max_deg, got %g, %g, %g"
                          % (source, servo["min_deg"], servo["centre_deg"], servo["max_deg"]))
    for key, table in (("accel_range_g", ACCEL_LSB_PER_G), ("gyro_range_dps", GYRO_LSB_PER_DPS)):
        if sections["imu"][key] not in table:
            raise ConfigError("%s: [imu] %s = %r is not one of %s" % (source, key, sections["imu"][key],
                                                                    ", ".join(str(k) for k in sorted(table))))
    return sections


class BridgeImu:
    """ImuSample from the Nano's stream (body frame FRD, SI; magnetometer only when new)."""

    def __init__(self, board, alignment, accel_range_g, gyro_range_dps):
        self.board = board
        self.alignment = alignment
        self.accel_range_g = accel_range_g
        self.gyro_range_dps = gyro_range_dps
        self.asa = (1.0, 1.0, 1.0)
        self.samples = 0
        self._counters = {}
        self.saturation = SaturationWatch("MPU-9250 (on the Nano)", accel_range_g, gyro_range_dps,
                                          self._counters)
        self._ka = accel_m_s2_per_count(accel_range_g)
        self._kg = gyro_rad_s_per_count(gyro_range_dps)
        self._seen = 0
        self._t_us = None  # unwrapped Nano time of the newest sample
        self._last_raw_t = None

    @property
    def counters(self):
        counters = self.board.link.counters()
        counters.update(self._counters)
        counters["nano_imu_repairs"] = self.board.nano_repairs
        return counters

    def _align(self, v):
        a = self.alignment
        return (a[0][1] * v[a[0][0]], a[1][1] * v[a[1][0]], a[2][1] * v[a[2][0]])

    def convert(self, fields):
        t_raw, ax, ay, az, _temp, gx, gy, gz, mx, my, mz, status = fields
        if self._last_raw_t is None:
            self._t_us = t_raw
        else:
            self._t_us += (t_raw - self._last_raw_t) & 0xFFFFFFFF
        self._last_raw_t = t_raw
        ka, kg = self._ka, self._kg
        acc = self._align((ax * ka, ay * ka, az * ka))
        gyr = self._align((gx * kg, gy * kg, gz * kg))
        mag = None
        if status & P.MAG_NEW and not status & P.MAG_OVERFLOW:
            s, asa = MAG_UT_PER_LSB_16BIT, self.asa
            mag = self._align(ak8963_to_chip((mx * s * asa[0], my * s * asa[1], mz * s * asa[2])))
        flags = self.saturation.check(status & P.ACC_CLIPPED, status & P.GYR_CLIPPED)
        return ImuSample(None, gyr, acc, mag, flags, self._t_us)

    def read(self):
        board = self.board
        link = board.link
        deadline = board.clock.now_us() + board.imu_timeout_us
        while True:
            link.poll()
            board.check_faults()
            board.keep_alive()
            if link.imu_count != self._seen:
                self._seen = link.imu_count
                self.samples += 1
                return self.convert(link.imu)
            now = board.clock.now_us()
            if now >= deadline:
                raise SensorFault("bridge: no IMU frame from the Nano on %s for %.0f ms (%s)"
                                  % (link.port_name, board.imu_timeout_us / 1000.0, link.last_error
                                     or "no error seen"),
                                  LINK)
            board.clock.sleep_until_us(min(deadline, now + 1000))


class BridgeMotor:
    """One of the two L293D channels on the Nano: signed PWM -255...255, 0 = coast; `reverse` (the motor's
    leads swapped) negates what is sent."""

    def __init__(self, board, index, max_pwm=255, reverse=False):
        self.board = board
        self.index = index
        self.max_pwm = max_pwm
        self.reverse = reverse

    def set_pwm(self, pwm):
        pwm = max(-self.max_pwm, min(self.max_pwm, int(pwm)))
        self.board.set_output(self.index, -pwm if self.reverse else pwm)

    def stop(self):
        self.board.set_output(self.index, 0)


class BridgeServo:
    """The servo on the Nano: the angle within min_deg ... max_deg; `reverse` mirrors what is sent about
    centre_deg (a servo that turns the bars left as its angle grows)."""

    def __init__(self, board, min_deg, max_deg, centre_deg=90.0, reverse=False):
        self.board = board
        self.min_deg = min_deg
        self.max_deg = max_deg
        self.centre_deg = centre_deg
        self.reverse = reverse

    def set_angle_deg(self, deg):
        deg = max(self.min_deg, min(self.max_deg, float(deg)))
        self.board.set_output(2, 2.0 * self.centre_deg - deg if self.reverse else deg)


class BridgeCommands:
    """The HC-05's RC-app bytes, forwarded by the Nano, through the shared RC parser."""

    def __init__(self, board, protocol):
        self.board = board
        self.protocol = protocol

    def poll(self):
        link = self.board.link
        link.poll()
        now = self.board.clock.now_us()
        events = self.protocol.feed(link.take_rc_bytes(), now)
        events.extend(self.protocol.check_link(now))
        return events


class BridgeBoard:
    def __init__(self, link, clock, alignment, sections):
        s_link, servo, bt, imu = (sections["link"], sections["steer_servo"], sections["bluetooth"],
                                  sections["imu"])
        self.link = link
        self.clock = clock
        self.imu_timeout_us = int(s_link["imu_timeout_s"] * 1e6)
        self.heartbeat_us = int(s_link["heartbeat_s"] * 1e6)
        self.open_timeout_us = int(s_link["open_timeout_s"] * 1e6)
        self.imu = BridgeImu(self, alignment, imu["accel_range_g"], imu["gyro_range_dps"])
        self.wheel_motor = BridgeMotor(self, 0, reverse=sections["wheel_motor"]["reverse"])
        self.max_drive_pwm = sections["drive_motor"]["max_pwm"]
        self.drive_motor = BridgeMotor(self, 1, reverse=sections["drive_motor"]["reverse"])
        self.steer_servo = BridgeServo(self, servo["min_deg"], servo["max_deg"], servo["centre_deg"],
                                       servo["reverse"])
        self.wheel_encoder = None
        self.speed_sensor = None
        self.commands = None
        if bt["enabled"]:
            self.commands = BridgeCommands(self,
                                           RcProtocol(servo["min_deg"], servo["max_deg"], servo["centre_deg"],
                                                      bt["step_deg"], bt["speed"], bt["link_timeout_s"]))
        self.outputs = [0, 0, servo["centre_deg"]]  # wheel PWM, drive PWM, servo angle [deg]
        self.nano_repairs = 0
        self._sent = None
        self._sent_us = None
        self._armed_expected = False
        self._stops_seen = {}  # ERROR code -> count when the Nano last confirmed it was armed
        self._rearm_status = None  # (status count, time) of an ARM sent and not confirmed yet
        self._repairs_seen = 0
        self._repair_times_us = []
        self._status_seen = 0  # link_ok(): the STATUS count and the time it last grew
        self._status_us = None
        self._asked_us = None

    # --- start-up ---
    def wait_status(self):
        """Asks for STATUS until it arrives (open_timeout_s); returns it as a dict."""
        link = self.link
        start = self.clock.now_us()
        count = link.status_count
        next_ask = start
        while link.status_count == count:
            now = self.clock.now_us()
            if now - start > self.open_timeout_us:
                raise SensorFault("bridge: no STATUS from the Nano on %s within %.1f s: is the sbmb_bridge "
                                  "firmware flashed and the baud rate %d? (%s)"
                                  % (link.port_name, self.open_timeout_us / 1e6,
                                     link.baud, link.last_error or "no frames"),
                                  LINK)
            if now >= next_ask:
                link.send(P.GET_STATUS)
                next_ask = now + 100000
            self.clock.sleep_until_us(now + 1000)
            link.poll()
        return link.status

    def start(self, arm=True):
        status = self.wait_status()
        major, minor = self.link.peer_version
        if major != FIRMWARE_MAJOR:
            raise ConfigError("bridge: firmware %d.%d on %s speaks protocol %d, this sbmb speaks %d: reflash "
                              "the Nano (firmware/arduino/sbmb_bridge)"
                              % (major, minor, self.link.port_name, major, FIRMWARE_MAJOR))
        if not status["flags"] & P.FLAG_IMU_OK:
            raise SensorFault("bridge: the Nano reports no MPU-9250 (WHO_AM_I 0x%02x): check its I2C wiring"
                              % status["who_am_i"], NANO)
        imu = self.imu
        if (status["accel_range_g"], status["gyro_range_dps"]) != (imu.accel_range_g, imu.gyro_range_dps):
            raise ConfigError("bridge: the Nano on %s runs the MPU-9250 at +-%d g and +-%d deg/s, the board "
                              "file's [imu] says accel_range_g = %d, gyro_range_dps = %d: make them agree "
                              "(the firmware's ACCEL_RANGE_G / GYRO_RANGE_DPS, or the board file)"
                              % (self.link.port_name, status["accel_range_g"], status["gyro_range_dps"],
                                 imu.accel_range_g, imu.gyro_range_dps))
        imu.asa = tuple(asa_factor(a) for a in (status["asa_x"], status["asa_y"], status["asa_z"]))
        self._status_seen, self._status_us = self.link.status_count, self.clock.now_us()
        if arm:
            self.arm()

    def arm(self):
        """Arms the Nano's outputs (all at rest) and waits for the STATUS that confirms it."""
        count = self.link.status_count
        self.outputs[0] = self.outputs[1] = 0
        self.link.arm(True)
        start = self.clock.now_us()
        while self.link.status_count == count or not self.link.status["flags"] & P.FLAG_ARMED:
            if self.clock.now_us() - start > self.open_timeout_us:
                raise SensorFault("bridge: the Nano did not confirm arming (%s)"
                                  % (self.link.last_error or "no reply"), LINK)
            self.clock.sleep_until_us(self.clock.now_us() + 1000)
            self.link.poll()
        self._armed_expected = True
        self._stops_seen = dict(self.link.error_codes)
        self._send(self.clock.now_us())

    def arm_outputs(self):
        """Arms the Nano again if it disarmed itself, without waiting (the loop runs on: the ARM goes out
        before the next command; check_faults wants its confirmation)."""
        if self._armed_expected or self._sent is None:
            return
        log.info("bridge: arming the Nano's outputs again (the supervisor armed)")
        if self.link.arm(True):
            self._armed_expected = True
            self._rearm_status = (self.link.status_count, self.clock.now_us())

    # --- running ---
    def set_output(self, index, value):
        self.outputs[index] = value
        now = self.clock.now_us()
        if tuple(self.outputs) != self._sent or now - self._sent_us >= self.heartbeat_us:
            self._send(now)

    def idle(self):
        """For a caller that waits (on a person): takes what the Nano sent and keeps the outputs alive, so
        its link watchdog does not stop them meanwhile. Call it at least every heartbeat_s."""
        self.link.poll()
        self.keep_alive()

    def keep_alive(self):
        if self._sent_us is not None and self.clock.now_us() - self._sent_us >= self.heartbeat_us:
            self._send(self.clock.now_us())

    def _send(self, now):
        wheel, drive, servo = self.outputs
        if self.link.set_outputs(wheel, drive, servo):
            self._sent = tuple(self.outputs)
            self._sent_us = now

    def link_ok(self):
        """False when the Nano answered no GET_STATUS (asked every 0.1 s) for 0.3 s: it does not take the
        Pi's frames, even while its IMU stream still arrives (the supervisor's link_down)."""
        if self._status_us is None:
            return True  # not started
        link, now = self.link, self.clock.now_us()
        if link.status_count != self._status_seen:
            self._status_seen, self._status_us = link.status_count, now
        if self._asked_us is None or now - self._asked_us >= STATUS_EVERY_US:
            link.send(P.GET_STATUS)
            self._asked_us = now
        return now - self._status_us < LINK_DOWN_US

    def check_faults(self):
        """SensorFault when the Nano stopped the outputs itself (link watchdog, IMU fault) or keeps
        finding its MPU-9250's configuration changed (it repairs each one and reports it)."""
        codes = self.link.error_codes
        link = self.link
        if self._rearm_status is not None:  # errors answering frames sent before the ARM do not count
            count, sent_us = self._rearm_status
            if link.status_count > count and link.status["flags"] & P.FLAG_ARMED:
                self._rearm_status = None
                self._stops_seen = dict(codes)
            elif self.clock.now_us() - sent_us > self.open_timeout_us:
                self._rearm_status = None
                self._armed_expected = False
                raise SensorFault("bridge: the Nano did not confirm arming again (%s)"
                                  % (link.last_error or "no reply"), LINK)
        seen = self._stops_seen
        if self._armed_expected and self._rearm_status is None:
            for code, what in (
                    (P.ERR_LINK_TIMEOUT,
                     "the Nano's 200 ms link watchdog stopped the motors (the Pi was quiet)"),
                    (P.ERR_IMU_FAULT, "the Nano reports an MPU-9250 fault (Wire status %r)"
                     % (link.last_error,)),
                    (P.ERR_NOT_ARMED, "the Nano is not armed: it disarmed itself while the link was down")):
                if codes.get(code, 0) > seen.get(code, 0):
                    self._armed_expected = False
                    raise SensorFault("bridge: " + what, NANO)
        repairs = codes.get(P.ERR_IMU_REPAIRED, 0)
        if repairs != self._repairs_seen:
            now = self.clock.now_us()
            self.nano_repairs += repairs - self._repairs_seen
            self._repairs_seen = repairs
            self._repair_times_us = [t for t in self._repair_times_us if now - t < REPAIR_WINDOW_US] + [now]
            log.warning("bridge: the Nano found its MPU-9250's configuration changed and restored it (%d so "
                        "far)", self.nano_repairs)
            if len(self._repair_times_us) > REPAIR_LIMIT:
                raise SensorFault("bridge: the Nano's MPU-9250 keeps losing its configuration: %d repairs "
                                  "within 1 s" % len(self._repair_times_us), REGISTER)

    def close(self):
        """Motors off and the Nano disarmed, as far as the port allows; never raises (it runs on every
        exit path, often while another error is on its way out)."""
        if self.link.connected:
            self.outputs[0] = self.outputs[1] = 0
            steps = ((("stop the motors",
                       lambda: self._send(self.clock.now_us())),) if self._sent is not None else ())
            for what, action in steps + (("disarm the Nano", lambda: self.link.arm(False)),):
                try:
                    action()
                except Exception as exc:  # the next step must still run
                    log.warning("bridge: could not %s on close: %s", what, exc)
        try:
            self.link.close()
        except Exception as exc:
            log.warning("bridge: closing %s failed: %s", self.link.port_name, exc)


def _port_error(name, passed, source, exc):
    """The one-line error for a port that cannot be opened: where the name came from, the ports there are."""
    origin = "--port" if passed else "[link] port in %s; pass --port or edit it" % source
    try:
        from serial.tools import list_ports

        ports = sorted(p.device for p in list_ports.comports())
        there = ("serial ports here: %s"
                 % ", ".join(ports) if ports else "no serial ports found (is the Nano plugged in?)")
    except ImportError:
        there = "pyserial's list_ports is not installed"
    return ConfigError("bridge: cannot open serial port %s (%s): %s; %s" % (name, origin, exc, there))


def open_bridge_board(board_config, port=None, clock=None, opener=open_pyserial, alignment=None, start=True,
                      imu_only=False):
    """Board factory for `sbmb.boards.open_board("bridge", port=...)`: opens the port, checks the
    firmware and the full-scale contract, reads the magnetometer's ASA and arms the outputs
    (start=False skips the handshake; imu_only=True leaves the outputs disarmed: calibration reads the
    IMU only)."""
    sections = read_sections(board_config)
    s_link = sections["link"]
    source = board_config.get("_path", "bridge board")
    align = parse_alignment(alignment if alignment is not None else sections["imu"]["alignment"],
                            "%s: [imu] alignment" % source)
    clock = clock if clock is not None else MonotonicClock()
    name = port if port is not None else s_link["port"]
    try:
        link = BridgeLink(name, s_link["baud"], clock, opener, s_link["reconnect_s"])
    except Exception as exc:
        raise _port_error(name, port is not None, source, exc) from None
    board = BridgeBoard(link, clock, align, sections)
    if start:
        try:
            board.start(arm=not imu_only)
        except BaseException:
            board.close()
            raise
    return board

