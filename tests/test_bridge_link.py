"""The bridge HAL over real ptys with pyserial, a scripted Nano on the other end, in virtual time."""

import os
import pty
import select
import time
import tty

import pytest

from sbmb.boards import load_board_config
from sbmb.core.clock import VirtualClock
from sbmb.errors import ConfigError, SensorFault
from sbmb.hal.bridge import protocol as P
from sbmb.hal.bridge.board import open_bridge_board
from sbmb.hal.bridge.link import BridgeLink


class FakeNano:
    """The master side of a pty: answers GET_STATUS and ARM with STATUS, records what the Pi sent."""

    def __init__(self, fw_major=2, flags=P.FLAG_IMU_OK | P.FLAG_MAG_OK, ranges=(4, 500)):
        self.master, slave = pty.openpty()
        tty.setraw(slave)
        self.slave_fd = slave
        self.name = os.ttyname(slave)
        os.set_blocking(self.master, False)
        self.fw_major = fw_major
        self.flags = flags
        self.ranges = ranges
        self.seq = 0
        self.decoder = P.FrameDecoder()
        self.received = []
        self.silent = False

    def send(self, msg_type, *fields):
        os.write(self.master, P.encode(msg_type, self.seq, *fields))
        self.seq = (self.seq + 1) & 0xFF

    def status(self):
        if self.fw_major == 1:  # the first protocol's 24-byte STATUS
            os.write(self.master,
                     P.encode_frame(P.STATUS, self.seq, bytes((1, 0, self.flags, 1, 0x71, 176, 177, 165))
                                    + bytes(16)))
            self.seq = (self.seq + 1) & 0xFF
            return
        self.send(P.STATUS, self.fw_major, 0, self.flags, 1, 0x71, 176, 177, 165, *([0] * 8), *self.ranges, 0,
                  0)

    def _read_available(self, wait_s):
        """Bytes the Pi wrote; a pty hands them over asynchronously, so wait up to wait_s for the first."""
        chunks = []
        while select.select([self.master], [], [], wait_s if not chunks else 0.002)[0]:
            try:
                chunks.append(os.read(self.master, 4096))
            except BlockingIOError:
                break
        return b"".join(chunks)

    def receive_until(self, done, timeout_s=5.0):
        """Reads until done(self.received) holds (real time: the kernel's pty delivery, not the
        protocol's)."""
        deadline = time.monotonic() + timeout_s
        while not done(self.received) and time.monotonic() < deadline:
            self.advance(0, 0)
        return done(self.received)

    def advance(self, _t0, _t1):
        data = self._read_available(0.0 if self.silent else 0.005)  # a silent Nano answers nothing anyway
        for msg_type, _seq, payload in self.decoder.feed(data):
            fields = P.decode_payload(msg_type, payload)
            self.received.append((msg_type, fields))
            if msg_type == P.ARM:
                self.flags = (self.flags & ~P.FLAG_ARMED) | (P.FLAG_ARMED if fields[0] else 0)
            if msg_type in (P.GET_STATUS, P.ARM) and not self.silent:
                self.status()

    def close(self):
        os.close(self.master)
        os.close(self.slave_fd)


@pytest.fixture
def nano():
    n = FakeNano()
    yield n
    n.close()


def clock_for(nano):
    clock = VirtualClock()
    clock.add_listener(nano.advance)
    return clock


def test_resync_after_garbage_and_sequence_gaps(nano):
    link = BridgeLink(nano.name, clock=VirtualClock())
    frames = [P.encode(P.IMU, seq, 1000 * seq, seq, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0) for seq in (0, 1, 3, 4)]
    os.write(nano.master, b"\x13\xa5\x40garbage" + frames[0] + frames[1][:6] + frames[2] + frames[3])
    for _ in range(5):
        link.poll()
    assert link.imu_count == 3 and link.imu[1] == 4
    c = link.counters()
    assert c["seq_gaps"] == 2 and c["skipped"] > 0 and c["bad_crc"] + c["bad_length"] >= 2
    link.close()


def test_board_handshake_arms_and_imu_converts_to_si(nano):
    clock = clock_for(nano)
    board = open_bridge_board(load_board_config("bridge"), port=nano.name, clock=clock)
    assert (P.ARM, (1,)) in nano.received
    assert board.imu.asa == pytest.approx((1.1875, 1.19140625, 1.14453125))
    nano.send(P.IMU, 5000, 8192, 0, 0, 0, 655, 0, 0, 100, 0, 0, P.MAG_NEW)
    sample = board.imu.read()
    # thesis alignment ("-y", "-x", "-z"): chip +x is body -y
    assert sample.acc == pytest.approx((0.0, -9.80665, 0.0))
    assert sample.gyr == pytest.approx((0.0, -0.17453, 0.0), abs=1e-4)
    # AK8963 x is chip y, which is body -x
    assert sample.mag == pytest.approx((-100 * 0.15 * 1.1875, 0.0, 0.0))
    assert sample.t == pytest.approx(0.005)
    board.close()
    assert nano.receive_until(lambda received: received[-1:] == [(P.ARM, (0,))])
    assert nano.received[-2:] == [(P.SET_OUTPUTS, (0, 0, 9000)), (P.ARM, (0,))]


def test_outputs_sent_on_change_and_as_heartbeat(nano):
    clock = clock_for(nano)
    board = open_bridge_board(load_board_config("bridge"), port=nano.name, clock=clock)
    nano.advance(0, 0)
    nano.received.clear()
    board.wheel_motor.set_pwm(40)
    board.wheel_motor.set_pwm(40)  # unchanged: not resent yet
    board.steer_servo.set_angle_deg(200)  # clamped to the configured 140 deg
    clock.advance_us(60000)
    board.wheel_motor.set_pwm(40)  # unchanged, but the heartbeat is due
    clock.advance_us(1000)
    # the pty hands the frames over when the kernel gets to it: wait for three (or fail after 5 s)
    nano.receive_until(lambda received: sum(m == P.SET_OUTPUTS for m, _ in received) >= 3)
    outputs = [fields for msg_type, fields in nano.received if msg_type == P.SET_OUTPUTS]
    assert outputs == [(40, 0, 9000), (40, 0, 14000), (40, 0, 14000)]
    board.close()


def test_imu_timeout_is_a_sensor_fault_in_virtual_time(nano):
    clock = clock_for(nano)
    board = open_bridge_board(load_board_config("bridge"), port=nano.name, clock=clock)
    t0 = clock.now_us()
    with pytest.raises(SensorFault, match="no IMU frame from the Nano on %s for 50 ms" % nano.name):
        board.imu.read()
    assert clock.now_us() - t0 == 50000
    board.close()


def test_handshake_errors_name_the_problem(nano):
    nano.fw_major = 3
    with pytest.raises(ConfigError, match="firmware 3.0 .* reflash the Nano"):
        open_bridge_board(load_board_config("bridge"), port=nano.name, clock=clock_for(nano))
    nano.fw_major = 1  # its STATUS is shorter: still named, not a timeout
    with pytest.raises(ConfigError, match="firmware 1.0 .* speaks protocol 1, this sbmb speaks 2"):
        open_bridge_board(load_board_config("bridge"), port=nano.name, clock=clock_for(nano))
    nano.silent = True
    with pytest.raises(SensorFault, match="no STATUS from the Nano .* within 2.0 s"):
        open_bridge_board(load_board_config("bridge"), port=nano.name, clock=clock_for(nano))
    config = load_board_config("bridge")
    config["link"]["bauds"] = 9600
    with pytest.raises(ConfigError, match=r"\[link\] unknown key 'bauds'"):
        open_bridge_board(config, port=nano.name, clock=VirtualClock())


@pytest.mark.parametrize("ranges, words",
                         [((8, 500), "\\+-8 g and \\+-500 deg/s, .* accel_range_g = 4, gyro_range_dps = 500"),
                          ((4, 2000),
                           "\\+-4 g and \\+-2000 deg/s, .* accel_range_g = 4, gyro_range_dps = 500")])
def test_a_nano_at_another_full_scale_is_refused_naming_both(nano, ranges, words):
    """The Pi converts counts with the board file's full scale: a firmware built for another one would
    scale every reading wrong (twice, four times), so the handshake compares them."""
    nano.ranges = ranges
    with pytest.raises(ConfigError, match="the Nano on %s runs the MPU-9250 at %s" % (nano.name, words)):
        open_bridge_board(load_board_config("bridge"), port=nano.name, clock=clock_for(nano))
    assert (P.ARM, (1,)) not in nano.received


def test_the_board_file_full_scale_converts_the_counts(nano):
    nano.ranges = (8, 1000)
    config = load_board_config("bridge")
    config["imu"] = {"accel_range_g": 8, "gyro_range_dps": 1000, "alignment": ["+x", "+y", "+z"]}
    board = open_bridge_board(config, port=nano.name, clock=clock_for(nano))
    nano.send(P.IMU, 5000, 4096, 0, 0, 0, 328, 0, 0, 0, 0, 0, 0)
    sample = board.imu.read()
    assert sample.acc[0] == pytest.approx(9.80665) and sample.gyr[0] == pytest.approx(0.17453, abs=1e-4)
    board.close()


@pytest.mark.parametrize("section, key, value, words", [
    ("steer_servo", "max_deg", 190.0,
     r"\[steer_servo\] max_deg = 190.0 is out of range: expected 0 \.\.\. 180"),
    ("steer_servo", "min_deg", -5, r"\[steer_servo\] min_deg = -5.0 is out of range: expected 0 \.\.\. 180"),
    ("steer_servo", "centre_deg", 150.0,
     r"\[steer_servo\] needs min_deg < centre_deg < max_deg, got 40, 150, 140"),
    ("steer_servo", "max_deg", float("nan"), r"\[steer_servo\] max_deg: expected a finite number, got nan"),
    ("drive_motor", "max_pwm", 300, r"\[drive_motor\] max_pwm = 300"),
    ("link", "heartbeat_s", 0.5, r"\[link\] heartbeat_s = 0.5 is out of range: expected 0.001 \.\.\. 0.19"),
    ("link", "baud", "fast", r"\[link\] baud: expected an integer, got 'fast'"),
    ("imu", "accel_range_g", 3, r"\[imu\] accel_range_g = 3 is not one of 2, 4, 8, 16"),
])
def test_bad_board_values_are_refused_when_the_file_is_read(section, key, value, words):
    """A value the codec cannot carry (max_deg = 190) is refused when the file is read: at run time its
    ProtocolError would escape the loop and leave the Nano armed until its watchdog fired."""
    config = load_board_config("bridge")
    config[section][key] = value
    with pytest.raises(ConfigError, match="bridge.toml: " + words):
        open_bridge_board(config, port="/nonexistent", clock=VirtualClock())


def test_close_disarms_and_never_raises_even_when_an_output_cannot_be_sent(nano, caplog):
    clock = clock_for(nano)
    board = open_bridge_board(load_board_config("bridge"), port=nano.name, clock=clock)
    board.wheel_motor.set_pwm(100)
    board.outputs[2] = 190.0  # a value the codec refuses (as an unchecked max_deg = 190 once did)
    board.close()  # the ProtocolError must not stop close() before it sends ARM 0
    assert nano.receive_until(lambda received: received[-1:] == [(P.ARM, (0,))])
    assert "could not stop the motors on close" in caplog.text
    board.close()  # twice: still quiet


def test_port_errors_say_where_the_name_came_from_and_list_the_ports(monkeypatch):
    from serial.tools import list_ports

    class Port:
        def __init__(self, device):
            self.device = device
    monkeypatch.setattr(list_ports, "comports", lambda: [Port("/dev/ttyUSB1"), Port("/dev/ttyACM0")])
    with pytest.raises(ConfigError) as passed:
        open_bridge_board(load_board_config("bridge"), port="/nonexistent", clock=VirtualClock())
    message = str(passed.value)
    assert "cannot open serial port /nonexistent (--port)" in message and "pass --port" not in message
    assert message.endswith("serial ports here: /dev/ttyACM0, /dev/ttyUSB1") and "\n" not in message
    config = load_board_config("bridge")
    config["link"]["port"] = "/dev/nothing-here"
    with pytest.raises(ConfigError,
                       match=r"/dev/nothing-here \(\[link\] port in .*bridge.toml; pass --port or "
                       r"edit it\)"):
        open_bridge_board(config, clock=VirtualClock())
    monkeypatch.setattr(list_ports, "comports", lambda: [])
    with pytest.raises(ConfigError, match="no serial ports found"):
        open_bridge_board(load_board_config("bridge"), port="/nonexistent", clock=VirtualClock())


def test_clipped_samples_are_flagged_then_saturated(nano):
    from sbmb.core.messages import ACC_CLIPPED
    from sbmb.errors import SATURATED

    clock = clock_for(nano)
    board = open_bridge_board(load_board_config("bridge"), port=nano.name, clock=clock)
    for k in range(10):
        nano.send(P.IMU, 1000 * k, 32767, 0, 0, 0, 0, 0, 0, 0, 0, 0, P.ACC_CLIPPED)
        sample = board.imu.read()
        assert sample.flags == ACC_CLIPPED
    nano.send(P.IMU, 20000, 32767, 0, 0, 0, 0, 0, 0, 0, 0, 0, P.ACC_CLIPPED)
    with pytest.raises(SensorFault, match="accelerometer saturated at its \\+-4 g") as err:
        board.imu.read()
    assert err.value.reason == SATURATED
    nano.send(P.IMU, 30000, 0, 0, 0, 0, 32767, 0, 0, 0, 0, 0, P.GYR_CLIPPED)
    with pytest.raises(SensorFault, match="gyroscope saturated at its \\+-500 deg/s") as err:
        board.imu.read()
    assert board.imu.counters["gyro_clipped"] == 1
    board.close()


def test_repeated_register_repairs_on_the_nano_are_a_fault(nano):
    from sbmb.errors import REGISTER

    clock = clock_for(nano)
    board = open_bridge_board(load_board_config("bridge"), port=nano.name, clock=clock)
    for k in range(3):
        nano.send(P.ERROR, P.ERR_IMU_REPAIRED, 0x1C)
        nano.send(P.IMU, 1000 * k, 0, 0, 8192, 0, 0, 0, 0, 0, 0, 0, 0)
        board.imu.read()
    assert board.imu.counters["nano_imu_repairs"] == 3
    nano.send(P.ERROR, P.ERR_IMU_REPAIRED, 0x1C)
    nano.send(P.IMU, 5000, 0, 0, 8192, 0, 0, 0, 0, 0, 0, 0, 0)
    with pytest.raises(SensorFault, match="keeps losing its configuration: 4 repairs within 1 s") as err:
        board.imu.read()
    assert err.value.reason == REGISTER
    board.close()


def test_port_disappears_and_link_reopens_it(tmp_path):
    first = FakeNano()
    path = str(tmp_path / "nano")
    os.symlink(first.name, path)
    clock = VirtualClock()
    link = BridgeLink(path, clock=clock, reconnect_s=0.5)
    first.send(P.IMU, 1, *([0] * 11))
    link.poll()
    assert link.imu_count == 1
    first.close()  # unplugged
    link.poll()
    assert not link.connected and link.counters()["port_failures"] == 1
    second = FakeNano()
    os.unlink(path)
    os.symlink(second.name, path)
    clock.advance_us(100000)
    link.poll()
    assert not link.connected  # waits reconnect_s between attempts
    clock.advance_us(500000)
    link.poll()
    assert link.connected and link.reconnects == 1
    second.send(P.IMU, 0, *([0] * 11))
    link.poll()
    assert link.imu_count == 2 and link.rx_seq.gaps == 0  # sequence tracking restarts on reconnect
    link.close()
    second.close()
