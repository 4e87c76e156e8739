"""`sbmb bringup` on the Pi board: the real drivers against the emulated MPU-9250 (register level) and
gpiozero's mock pins, the simulated bike behind them (its plant, its wiring, the simulated hand)."""

import os
import time

import serial
from gpiozero.pins.mock import MockFactory, MockPWMPin

from bringup_rig import PARAMS
from sbmb.boards import board_path, load_board_config
from sbmb.bringup.rig import make_bringup
from sbmb.bringup.sequence import run_steps
from sbmb.sim.board import SimBoard
from sbmb.sim.emulated_mpu9250 import EmulatedMPU9250
from sbmb.sim.hand import SimulatedHand
from sbmb.sim.wiring import Wiring
from sbmb.tomledit import set_values

PULSE_US_AT_0, US_PER_DEG = 544.0, 1856.0 / 180.0


class KeptPort:
    """The pty's pyserial port, kept open when a board closes it (the board is opened again after a fix)."""

    def __init__(self, port):
        self.port = port

    def read(self, n):
        return self.port.read(n)

    def write(self, data):
        return self.port.write(data)

    def close(self):
        pass


class PinCoupling:
    """Each millisecond: the L293D inputs and the servo pulse the Pi board drives on the mock pins become the
    simulated bike's motor commands and horn angle (its wiring then does the rest)."""

    def __init__(self, factory, sim, config):
        self.sim = sim
        self.wheel = [factory.pin(config["wheel_motor"][k]) for k in ("enable_pin", "in1_pin", "in2_pin")]
        self.drive = [factory.pin(config["drive_motor"][k]) for k in ("enable_pin", "in1_pin", "in2_pin")]
        self.servo = factory.pin(config["steer_servo"]["pin"])  # the factory keeps each pin for its lifetime
        self.wheel_peak = 0  # the largest |PWM| the wheel's pins carried

    def _pwm(self, pins):
        enable, in1, in2 = [p.state for p in pins]
        direction = 1 if in1 and not in2 else -1 if in2 and not in1 else 0
        return direction * int(round(enable * 255))

    def advance(self, t0_us, t1_us):
        wheel = self._pwm(self.wheel)
        self.wheel_peak = max(self.wheel_peak, abs(wheel))
        self.sim.wheel_motor.set_pwm(wheel)
        self.sim.drive_motor.set_pwm(self._pwm(self.drive))
        pulse_us = self.servo.state * 20000.0
        if pulse_us > 0:
            self.sim.steer_servo.horn_deg = (pulse_us - PULSE_US_AT_0) / US_PER_DEG


def pi_bike(tmp_path, wiring, name="pi.toml", **tables):
    """(board file path, SimBoard, hand, hardware options, closer) for a Pi board on mock pins and an emulated
    chip, the simulated bike wired as `wiring` says."""
    text = open(board_path("pi")).read()
    fixes = {"wheel_motor": {"hardware_pwm": False}, "steer_servo": {"hardware_pwm": False},
             "gpio": {"pin_factory": "mock"}}
    fixes.update(tables)
    path = str(tmp_path / name)
    open(path, "w").write(set_values(text, fixes))
    sim = SimBoard(PARAMS, seed=3, hold_until_s=1e9, wiring=wiring)
    sim.clock.max_step_us = 1000
    chip = EmulatedMPU9250(sim.clock, lambda t_s: sim.imu_model.chip_values(*sim.true_imu_motion()),
                           address=wiring.imu_address)
    sim.clock.add_listener(chip.advance)
    factory = MockFactory(pin_class=MockPWMPin)
    coupling = PinCoupling(factory, sim, load_board_config(path))
    sim.clock.add_listener(coupling.advance)
    master, slave = os.openpty()
    port = serial.Serial(os.ttyname(slave), 9600, timeout=0)
    hand = SimulatedHand(PARAMS, yes=True, phone=lambda data: phone(master, port, data))
    hand.attach(sim)
    hardware = {"i2c_bus": chip, "pin_factory": factory, "clock": sim.clock, "serial_port": KeptPort(port)}
    hand.coupling = coupling  # for the test's reader: what reached the pins

    def close():
        port.close()
        os.close(master)
        os.close(slave)
        factory.close()
    return path, sim, hand, hardware, close


def phone(master, port, data):
    """The phone's characters into the pty, returning once the board's port has them: the bring-up waits
    for them in simulated time, which runs at the CPU's pace while the kernel hands the bytes over at its
    own."""
    until = port.in_waiting + len(data)
    os.write(master, data)
    deadline = time.monotonic() + 10.0
    while port.in_waiting < until:
        assert time.monotonic() < deadline, "the pty did not deliver %r within 10 s" % data
        time.sleep(0.001)


def bring_up_pi(tmp_path, wiring, board=None, out=None, segments=((None, "rc_link"),)):
    """(steps, peak wheel |PWM| at the pins): the steps of each (start, end) segment in turn, on one bike,
    the reports' steps joined."""
    path, sim, hand, hardware, close = pi_bike(tmp_path, wiring)
    steps = []
    try:
        for start, end in segments:
            ctx = make_bringup(board or path, PARAMS, hand, hardware=hardware, out_path=out, yes=True,
                               say=lambda t: None)
            try:
                steps += run_steps(ctx, start=start, end=end)["steps"]
            finally:
                ctx.close()
    finally:
        close()
    return steps, hand.coupling.wheel_peak


def test_the_pi_board_finds_every_fault_and_the_fixed_file_passes_and_arms_limited(tmp_path):
    """The wiring steps through the real drivers (calibration and identify open their own board: on the
    sim board); the first arm on the fixed file keeps the wheel's pins within the reduced limit."""
    wiring = Wiring(imu_alignment=("+y", "-x", "+z"), imu_address=0x69, wheel_motor_reversed=True,
                    servo_reversed=True, servo_centre_deg=93.5)
    out = str(tmp_path / "fixed.toml")
    steps, _ = bring_up_pi(tmp_path, wiring, out=out)
    fixes = dict((s["name"], s["fix"]) for s in steps if s["fix"])
    assert fixes["bus"] == {"imu": {"address": 0x69}}
    assert fixes["mounting"] == {"imu": {"alignment": ["+y", "-x", "+z"]}}
    assert fixes["wheel_motor"] == {"wheel_motor": {"reverse": True}}
    assert fixes["servo_direction"] == {"steer_servo": {"reverse": True}}
    assert abs(fixes["servo_centre"]["steer_servo"]["centre_deg"] - 93.5) <= 0.5
    # the bars' travel is the bike's (40 ... 140 about its true centre): the low limit comes in
    assert set(fixes["servo_travel"]["steer_servo"]) == {"min_deg"}
    assert abs(fixes["servo_travel"]["steer_servo"]["min_deg"] - 43.5) <= 1.0
    assert "drive_motor" not in fixes and [s["name"] for s in steps if not s["passed"]] == list(fixes)
    assert ([s["name"] for s in steps][-1] == "rc_link"
            and steps[-1]["finding"].startswith("1 byte from the phone"))
    again, _ = bring_up_pi(tmp_path, wiring, board=out, segments=((None, "rc_link"),))
    assert all(s["passed"] and not s["fix"] for s in again), [s for s in again if not s["passed"]]
    armed, peak = bring_up_pi(tmp_path, wiring, board=out, segments=(("first_arm", "first_arm"),))
    assert armed[0]["passed"], armed[0]["finding"]
    assert 0 < peak <= 128  # half of pwm_max 255, at the L293D's pins
