"""`sbmb run` on the pi board built from emulated parts: faults stop every motor, the log is flushed,
Bluetooth drives only while balancing. The chip is held at a fixed 2 deg lean (open loop), so the
controller keeps the wheel motor on until something stops it. The RC app's X arms it at 1.2 s."""

import math
import os
import random
import time

import pytest
import serial
from gpiozero.pins.mock import MockFactory, MockPWMPin

from sysfs_fixtures import duty, make_pwm_root
from sbmb.boards import load_board_config
from sbmb.commands.run import StopFlag, ride
from sbmb.control.controllers import make_controller
from sbmb.control.gain_design import design_gains
from sbmb.core.clock import VirtualClock
from sbmb.core.telemetry import CsvLog
from sbmb.fusion.registry import make_estimator
from sbmb.hal.pi_board import open_pi_board
from sbmb.params import load_params
from sbmb.sim.emulated_mpu9250 import EmulatedMPU9250

G = 9.80665
LEAN = math.radians(2.0)
WHEEL_PINS = (5, 6)  # and EN on hardware PWM channel 0
DRIVE_PINS = (16, 20, 21)


class Rig:
    def __init__(self, tmp_path, events=()):
        """events: (t_s, action(rig)) run once when the chip is first read at or after t_s."""
        self.clock = VirtualClock()
        self.events = sorted(list(events) + [(1.2, send_arm), (1.5, send_arm)], key=lambda e: e[0])
        self.noise = random.Random(0)  # a still chip's white noise: every sample differs
        self.chip = EmulatedMPU9250(self.clock, self.source)
        self.factory = MockFactory(pin_class=MockPWMPin)
        self.master, slave = os.openpty()
        self.slave = slave
        self.port = serial.Serial(os.ttyname(slave), 9600, timeout=0)
        self.pwm_root = make_pwm_root(tmp_path)
        self.board = open_pi_board(load_board_config("pi"), i2c_bus=self.chip, pin_factory=self.factory,
                                   serial_port=self.port, clock=self.clock, pwm_root=self.pwm_root)
        self.t0_us = self.clock.now_us()
        self.log_path = str(tmp_path / "run.csv")
        self.stop_flag = StopFlag()
        self.wheel_duties = []

    def source(self, t_s):
        while self.events and t_s - getattr(self, "t0_us", 0) / 1e6 >= self.events[0][0]:
            self.events.pop(0)[1](self)
        if hasattr(self, "board"):
            self.wheel_duties.append(self.board.wheel_motor.enable.value)
        n = self.noise.gauss
        return ((0.003 * n(0, 1), 0.003 * n(0, 1), 0.003 * n(0, 1)),
                (G * math.sin(LEAN) + 0.05 * n(0, 1), 0.05 * n(0, 1), G * math.cos(LEAN) + 0.05 * n(0, 1)),
                (20.0, 5.0, -40.0))

    def ride(self, duration_s):
        params = load_params()
        log = CsvLog(self.log_path, flush_every=1)
        try:
            gains = design_gains(params)
            return ride(self.board, params, make_estimator("kalman2"),
                        make_controller("lqr-fast", params, gains),
                        [log], duration_s, stop_flag=self.stop_flag, gains=gains)
        finally:
            log.close()

    def pins_off(self, pins):
        wheel_enable_off = pins != WHEEL_PINS or duty(self.pwm_root, 0) == 0
        return wheel_enable_off and all(not self.factory.pin(p).state for p in pins)

    def close(self):
        self.board.close()
        os.close(self.master)
        os.close(self.slave)
        self.factory.close()


@pytest.fixture
def rig_factory(tmp_path):
    rigs = []

    def make(events=()):
        rigs.append(Rig(tmp_path, events))
        return rigs[-1]
    yield make
    for rig in rigs:
        rig.close()


def send(rig, data):
    """Bytes from the app through the pty; returns once the serial port has them."""
    os.write(rig.master, data)
    deadline = time.monotonic() + 5
    while rig.port.in_waiting < len(data) and time.monotonic() < deadline:
        time.sleep(0.001)


def send_forward(rig):
    send(rig, b"F")


def send_arm(rig):
    """One press of the app's X (the arm gesture is two: sbmb.hal.bluetooth)."""
    send(rig, b"X")


@pytest.mark.parametrize("fault, words", [
    (lambda rig: setattr(rig.chip, "oserror_every", 1), "errno 121"),
    (lambda rig: setattr(rig.chip, "hang_us", 1000000), "errno 110"),
    (lambda rig: setattr(rig.chip, "stuck_drdy", True), "no fresh data for 6 reads"),
    (lambda rig: rig.chip.inject("stuck"), "output stuck"),
    (lambda rig: rig.chip.inject("off"), "errno 121"),
    (lambda rig: setattr(rig.chip, "mag_overflow_samples", 10**6), "overflow"),
])
def test_a_persistent_fault_stops_every_motor(rig_factory, fault, words):
    drive_before = []
    rig = rig_factory([(1.8, send_forward), (1.95, lambda r: drive_before.append(r.factory.pin(16).state)),
                       (2.0, fault)])
    result = rig.ride(10.0)
    assert result["reason"].startswith("sensor fault") and words in result["reason"]
    assert max(rig.wheel_duties) > 0.1 and drive_before[0] > 0.1  # both motors ran before the fault
    assert rig.pins_off(WHEEL_PINS) and rig.pins_off(DRIVE_PINS)
    assert result["imu"]["faults"] >= 1  # the first stopped the motors; restarts once a second failed too


def test_intermittent_errors_are_ridden_through(rig_factory):
    rig = rig_factory([(1.5, lambda r: setattr(r.chip, "oserror_every", 7))])
    result = rig.ride(3.0)
    assert result["reason"] == "duration reached (3.0 s)"
    assert result["imu"]["io_recovered"] > 50 and result["imu"]["faults"] == 0
    assert rig.pins_off(WHEEL_PINS)


def test_telemetry_rows_are_on_disk_while_the_run_goes_on(rig_factory):
    seen = []
    rig = rig_factory([(1.5, lambda r: seen.append(open(r.log_path).read().count("\n")))])
    rig.ride(2.0)
    assert seen and seen[0] >= 150  # header + every row up to 1.5 s, nothing waiting in a buffer


def test_sigterm_flag_ends_the_run_with_motors_off(rig_factory):
    rig = rig_factory([(2.0, lambda r: r.stop_flag.set(15, None))])
    result = rig.ride(10.0)
    assert result["reason"] == "stopped by signal 15"
    assert rig.pins_off(WHEEL_PINS) and rig.pins_off(DRIVE_PINS)


def test_bluetooth_drives_only_while_armed(rig_factory):
    duties = {}

    def look(label):
        def action(r):
            r.board.commands.poll()
            duties[label] = (r.board.commands.protocol.direction, r.factory.pin(16).state)
        return action

    # The link times out after 0.5 s of silence, so each look follows a fresh "F" (once armed: an F
    # between the arm gesture's two presses would break it).
    rig = rig_factory([(0.7, send_forward), (0.8, look("calibrating")), (1.6, send_forward),
                       (1.8, look("armed")), (2.8, look("link lost"))])
    rig.ride(3.0)
    # armed, the speed command ramps up and the drive runs; the link lost, it ramps down to a stop
    assert duties["calibrating"] == (1, 0) and duties["link lost"] == (0, 0)
    assert duties["armed"][0] == 1 and duties["armed"][1] > 0.1
    assert rig.pins_off(DRIVE_PINS)
