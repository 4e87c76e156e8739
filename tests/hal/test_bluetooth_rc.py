"""RC-app protocol: every character, link loss, unknown bytes, a real pty with pyserial, fuzz."""

import math
import os
import random
import select
import threading
import time

import pytest
from gpiozero import Device, DigitalOutputDevice, PWMOutputDevice
from gpiozero.pins.mock import MockFactory, MockPWMPin

from sbmb.core.clock import VirtualClock
from sbmb.errors import ConfigError
from sbmb.core.messages import Setpoint
from sbmb.control.ride import RideControl
from sbmb.hal.bluetooth import ARM_GAP_MAX_S, ARM_GAP_MIN_S, RcLink, RcProtocol
from sbmb.hal.l293d import L293DChannel
from sbmb.hal.servo import Servo
from sbmb.params import load_params

# character: (direction after, steering change [deg], speed after or None, (switch, on) or None)
TABLE = {
    "F": (1, 0, None, None), "B": (-1, 0, None, None), "S": (0, 0, None, None),
    "L": ("same", -1, None, None), "R": ("same", 1, None, None),
    "G": (1, -1, None, None), "I": (1, 1, None, None), "H": (-1, -1, None, None), "J": (-1, 1, None, None),
    "q": ("same", 0, 1.0, None),
    "W": ("same", 0, None, ("front_lights", True)), "w": ("same", 0, None, ("front_lights", False)),
    "U": ("same", 0, None, ("back_lights", True)), "u": ("same", 0, None, ("back_lights", False)),
    "V": ("same", 0, None, ("horn", True)), "v": ("same", 0, None, ("horn", False)),
    "X": ("same", 0, None, None), "x": ("same", 0, None, None),
    "D": (0, 0, None, None),
}
TABLE.update({str(d): ("same", 0, d / 10.0, None) for d in range(10)})


@pytest.mark.parametrize("start_direction", [1, -1])
@pytest.mark.parametrize("char", sorted(TABLE))
def test_every_character_of_the_table(char, start_direction):
    rc = RcProtocol(speed=0.55)
    rc.feed(b"F" if start_direction > 0 else b"B", 0)
    rc.feed(b"WUV" if char.islower() else b"", 0)  # so that the "off" characters have something to do
    before_steer = rc.steer_deg
    events = rc.feed(char.encode(), 1000)
    direction, steer_change, speed, switch = TABLE[char]
    assert rc.direction == (start_direction if direction == "same" else direction)
    assert rc.steer_deg == before_steer + steer_change
    assert rc.speed == (0.55 if speed is None else speed)
    if switch:
        assert rc.switches[switch[0]] is switch[1] and (switch[0], switch[1]) in events
    if char in "Xx":
        assert events == ([] if char == "X" else [("arm", False)])  # one X never arms: the gesture below
    if char == "D":
        assert ("stop_all", None) in events and not any(rc.switches.values())
    assert rc.unknown_bytes == 0
    assert abs(rc.drive_fraction()) <= rc.speed


def arms(rc, timeline):
    """The arm events of [(t_s, bytes)] fed in order."""
    return sum(e == ("arm", True) for t_s, data in timeline for e in rc.feed(data, int(round(t_s * 1e6))))


@pytest.mark.parametrize("timeline, armed", [
    ([(0.0, b"X"), (0.3, b"X")], 1),                                   # two presses
    ([(0.0, b"X"), (0.1, b"S"), (0.2, b"S"), (0.3, b"X")], 1),         # the idle app's resent stop between
    ([(0.0, b"X"), (0.3, b"x"), (0.6, b"X")], 1),                      # a toggle switch: on, off, on
    ([(0.0, b"X"), (ARM_GAP_MIN_S, b"X")], 1),                         # the window's ends
    ([(0.0, b"X"), (ARM_GAP_MAX_S, b"X")], 1),
    ([(0.0, b"X")], 0),                                                # one stray X
    ([(0.0, b"XX")], 0),                                               # a burst holding XX
    ([(0.0, b"X"), (0.05, b"X")], 0),                                  # closer than a hand presses
    ([(0.0, b"X"), (0.05, b"X"), (0.3, b"X")], 0),                     # ... starts over: a third is a first
    ([(0.0, b"X"), (1.2, b"X")], 0),                                   # too far apart
    ([(0.0, b"X"), (1.2, b"X"), (1.5, b"X")], 1),                      # ... the late one is a first X
    ([(0.0, b"X"), (0.2, b"F"), (0.4, b"X")], 0),                      # another command between
    ([(0.0, b"X"), (0.2, b"get a\n"), (0.4, b"X")], 0),               # a text line between
    ([(0.0, b"F"), (0.05, b"X"), (0.3, b"X")], 0),                     # the first X amid other commands
    ([(0.0, b"F"), (0.05, b"X"), (0.3, b"X"), (0.6, b"X")], 1),        # ... a second is a first
    ([(0.0, b"X"), (0.3, b"X"), (0.6, b"X")], 1),                      # a third press is a new first
    ([(0.0, b"X"), (0.3, b"X"), (0.6, b"X"), (0.9, b"X")], 2),
])
def test_arming_is_two_presses_on_an_idle_link(timeline, armed):
    rc = RcProtocol()
    assert arms(rc, timeline) == armed and rc.arm_gestures == armed
    assert rc.arm_presses == sum(data.count(b"X") for _, data in timeline)


def test_random_bytes_never_make_the_gesture():
    """Bursts of random bytes with silences between (seeded): thousands of X, no gesture."""
    rng = random.Random(17)
    rc, gestures, t_s = RcProtocol(), 0, 0.0
    for _ in range(20000):
        t_s += 0.01
        if rng.random() < 0.5:
            gestures += arms(rc, [(t_s, bytes(rng.randrange(256) for _ in range(rng.randrange(1, 17))))])
    assert gestures == 0 and rc.arm_presses > 300
    assert arms(rc, [(t_s + 0.2, b"S"), (t_s + 0.4, b"X"), (t_s + 0.5, b"S"), (t_s + 0.7, b"X")]) == 1


def test_speed_change_while_driving_is_an_event():
    rc = RcProtocol(speed=1.0)
    assert rc.feed(b"F", 0) == [("link", True), ("drive", 1.0)]
    assert rc.feed(b"3", 0) == [("drive", 0.3)]
    assert rc.feed(b"B", 0) == [("drive", -0.3)]
    assert rc.feed(b"S5", 0) == [("drive", 0.0)]  # stopped: a speed change alone does not move
    assert rc.drive_fraction() == 0 and rc.speed == 0.5


def test_steering_stays_inside_the_limits():
    rc = RcProtocol()
    rc.feed(b"R" * 80, 0)
    assert rc.steer_deg == 140
    rc.feed(b"L" * 200, 0)
    assert rc.steer_deg == 40
    rc.feed(b"J" * 30, 0)
    assert rc.steer_deg == 70 and rc.direction == -1


def test_unknown_bytes_are_ignored_and_counted():
    rc = RcProtocol()
    rc.feed(b"F", 0)
    rc.feed(b"\r\nZz?\x00\xff", 0)
    assert rc.unknown_bytes == 7 and rc.direction == 1 and rc.steer_deg == 90 and rc.bytes_seen == 8


def test_link_loss_after_silence_stops_the_drive_and_centres_the_bars():
    rc = RcProtocol(link_timeout_s=0.5)
    rc.feed(b"FRRR", 0)
    assert rc.check_link(500000) == []
    assert rc.check_link(500001) == [("drive", 0.0), ("steer_deg", 90.0), ("link", False)]
    assert rc.check_link(900000) == [] and rc.link_losses == 1
    assert rc.feed(b"R", 1000000) == [("link", True), ("steer_deg", 91.0)]
    assert rc.direction == 0  # the drive waits for a new F or B


def test_bad_settings():
    with pytest.raises(ConfigError, match="speed"):
        RcProtocol(speed=1.5)
    with pytest.raises(ConfigError, match="min_deg"):
        RcProtocol(min_deg=100)


def poll_until(link, n_bytes, timeout_s=5.0):
    events = []
    deadline = time.monotonic() + timeout_s
    while link.protocol.bytes_seen < n_bytes and time.monotonic() < deadline:
        events.extend(link.poll())
        time.sleep(0.001)
    return events


def test_commands_over_a_real_pty(pty_port):
    master, port = pty_port
    clock = VirtualClock()
    link = RcLink(port, clock, RcProtocol(link_timeout_s=0.5))
    assert link.poll() == []
    os.write(master, b"5FRRW")
    events = poll_until(link, 5)
    assert events == [("link", True), ("drive", 0.5), ("steer_deg", 91.0), ("steer_deg", 92.0),
                      ("front_lights", True)]
    clock.advance_us(400000)
    assert link.poll() == []
    clock.advance_us(200000)
    assert link.poll() == [("drive", 0.0), ("steer_deg", 90.0), ("link", False)]  # drive off, bars straight


def test_fuzz_over_the_pty_matches_direct_parsing(pty_port):
    master, port = pty_port
    data = bytes(random.Random(5).randrange(256) for _ in range(20000))
    link = RcLink(port, VirtualClock(), RcProtocol())
    for i in range(0, len(data), 1000):
        os.write(master, data[i:i + 1000])
        poll_until(link, i + 1000)
    direct = RcProtocol()
    direct.feed(data, 0)
    got = link.protocol
    assert got.bytes_seen == 20000
    assert (got.direction, got.speed, got.steer_deg, got.switches, got.unknown_bytes) == \
        (direct.direction, direct.speed, direct.steer_deg, direct.switches, direct.unknown_bytes)


def test_answers_from_any_thread_go_out_whole_at_the_next_poll(pty_port):
    """The tuner's worker answers `save` while the loop answers other lines: two writers on a pty that
    fills split a line inside another. Answers wait for the loop's poll, its only writer."""
    master, port = pty_port
    link = RcLink(port, VirtualClock(), RcProtocol())
    sent = {w: ["%s %d %s" % (w, i, "x" * 300) for i in range(40)] for w in ("loop", "worker")}
    threads = [threading.Thread(target=lambda w=w: [link.reply(t) for t in sent[w]], daemon=True)
               for w in sent]
    for t in threads:
        t.start()
    for t in threads:
        t.join(5)
    assert not any(t.is_alive() for t in threads)  # a reply never waits on the port
    assert not select.select([master], [], [], 0.05)[0]  # nothing written outside the poll
    received = bytearray()
    size = sum(len(text) + 2 for texts in sent.values() for text in texts)
    reader = threading.Thread(target=lambda: read_until(master, received, size))
    reader.start()
    link.poll()
    reader.join(10)
    lines = bytes(received).decode().split("\r\n")
    assert lines[-1] == "" and sorted(lines[:-1]) == sorted(sent["loop"] + sent["worker"])
    for w in sent:
        assert [line for line in lines if line.startswith(w)] == sent[w]  # each writer's order kept
    assert link.poll() == [] and not select.select([master], [], [], 0.05)[0]  # written once


def read_until(fd, into, n, timeout_s=10.0):
    deadline = time.monotonic() + timeout_s
    while len(into) < n and time.monotonic() < deadline:
        if select.select([fd], [], [], 0.1)[0]:
            into.extend(os.read(fd, 4096))


@pytest.fixture
def mock_pins():
    previous = Device.pin_factory
    Device.pin_factory = MockFactory(pin_class=MockPWMPin)
    yield Device.pin_factory
    Device.pin_factory.close()
    Device.pin_factory = previous


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_fuzz_never_moves_servo_or_drive_beyond_limits(mock_pins, seed):
    rng = random.Random(seed)
    clock = VirtualClock()
    servo = Servo(PWMOutputDevice(18, frequency=50), clock, rate_deg_s=200.0)
    drive = L293DChannel(PWMOutputDevice(13, frequency=1000), DigitalOutputDevice(23),
                         DigitalOutputDevice(24), clock, dead_time_us=100)
    rc = RcProtocol(link_timeout_s=0.2)
    board = Outputs(drive, servo, rc, max_drive_pwm=200)
    params = load_params()
    ride = RideControl(board, params, 6.0, 255)
    setpoint = Setpoint()
    top = params.ride.top_speed_m_s
    alphabet = b"FBLRGIHJSDqWwUuVvXx0123456789"
    servo_pin, enable_pin = mock_pins.pin(18), mock_pins.pin(13)
    directions = set()
    for _ in range(3000):
        if rng.random() < 0.5:
            chunk = bytes(rng.randrange(256) for _ in range(rng.randrange(1, 8)))
        else:
            chunk = bytes(rng.choice(alphabet) for _ in range(rng.randrange(1, 8)))
        dt_us = rng.choice((1000, 20000, 50000, 300000))
        clock.advance_us(dt_us)
        lost = ("link", False) in rc.check_link(clock.now_us())
        if lost:
            assert rc.drive_fraction() == 0 and rc.steer_deg == 90.0  # the drive stops, the bars straighten
        rc.feed(chunk, clock.now_us())
        previous_steer = setpoint.steer_rad
        ride.before(setpoint, dt_us * 1e-6)
        assert ride.target_steer_rad == pytest.approx(math.radians(rc.steer_deg - 90.0))
        ride.after(True, None)
        directions.add(rc.direction)
        assert abs(setpoint.speed_m_s) <= top * (1 + 1e-12)
        assert abs(setpoint.steer_rad) <= math.radians(50.0)
        assert (abs(setpoint.steer_rad - ride.target_steer_rad) <= abs(previous_steer - ride.target_steer_rad)
                + 1e-12)
        assert 40.0 <= servo.angle_deg <= 140.0
        assert 956.4 - 1e-6 <= servo_pin.state * 20000 <= 1987.6 + 1e-6
        assert abs(drive.pwm) <= 200 and enable_pin.state <= 200 / 255 + 1e-9
    assert directions == {-1, 0, 1} and rc.unknown_bytes > 1000 and rc.link_losses > 0


class Outputs:
    """A board with only the drive, the servo and the RC protocol (fed directly, no serial link)."""

    def __init__(self, drive_motor, steer_servo, protocol, max_drive_pwm):
        self.drive_motor, self.steer_servo, self.max_drive_pwm = drive_motor, steer_servo, max_drive_pwm
        self.commands = self
        self.protocol = protocol
        self.speed_sensor = None

    def poll(self):
        return []


class UartPort:
    """machine.UART's shape: any() says how many bytes it holds; read() on an empty port is an error here
    (on a Pico it costs ~1 ms), so the link must ask any() first."""

    def __init__(self, data):
        self.data = bytearray(data)
        self.reads = []

    def any(self):
        return len(self.data)

    def read(self, n):
        assert self.data, "read() of an empty UART: any() said 0"
        out, self.data = bytes(self.data[:n]), self.data[n:]
        self.reads.append(len(out))
        return out


def test_a_uart_is_read_only_for_what_any_says():
    clock = VirtualClock()
    data = b"5FRRW" * 30  # 150 bytes: more than one chunk
    uart = UartPort(data)
    link = RcLink(uart, clock, RcProtocol())
    events = link.poll()
    assert uart.reads == [64, 64, 22] and not uart.data
    direct = RcProtocol()
    assert events == direct.feed(data, clock.now_us()) + direct.check_link(clock.now_us())
    assert link.poll() == [] and uart.reads == [64, 64, 22]  # empty: no read at all
    clock.advance_us(600000)
    assert link.poll() == [("drive", 0.0), ("steer_deg", 90.0), ("link", False)]
