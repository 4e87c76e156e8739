"""How each kind of board is opened and its bus probed for a bring-up (the board file's factory says
which): the simulated bike with its simulated hand and phone, the Pi, the bridge.

`make_bringup(board, params, person, ...)` returns the sequence's shared state (sbmb.bringup.sequence.
Bringup). `hardware` goes to the board's factory (tests hand in the emulated chip, mock pins, a pty).
"""

import os

from sbmb.boards import board_path, load_board_config
from sbmb.bringup import imu_checks
from sbmb.bringup.result import Result
from sbmb.bringup.sequence import Bringup
from sbmb.errors import SensorFault, UserError

SIM = "sbmb.sim.board:open_sim_board"
PI = "sbmb.hal.pi_board:open_pi_board"
BRIDGE = "sbmb.hal.bridge.board:open_bridge_board"
PI_I2C_PINS = {1: ("GPIO2 (header pin 3)", "GPIO3 (header pin 5)"), 0: ("GPIO0 (pin 27)", "GPIO1 (pin 28)")}
HELD_S = 1e9  # the simulated bike stays in the person's hands until a step sets it down


def is_simulated(config):
    return config.get("factory") == SIM


class SimPhone:
    """The phone's end of the simulated RC link: a real pty, its board side a pyserial port."""

    def __init__(self):
        import serial

        self._master, self._slave = os.openpty()
        self.port = serial.Serial(os.ttyname(self._slave), 9600, timeout=0)

    def send(self, data):
        os.write(self._master, data)

    def close(self):
        self.port.close()
        os.close(self._master)
        os.close(self._slave)


def _sim_parts(params, hand, phone):
    from sbmb.hal.bluetooth import RcLink, RcProtocol
    from sbmb.sim.board import open_sim_board

    def open_board(config):
        board = open_sim_board(config, params=params, lean_deg=0.0, hold_s=HELD_S)
        servo = config.get("steer_servo", {})
        protocol = RcProtocol(servo.get("min_deg", 40.0), servo.get("max_deg", 140.0),
                              servo.get("centre_deg", 90.0))
        board.commands = RcLink(phone.port, board.clock, protocol)
        hand.attach(board)
        return board

    def probe_bus(ctx):
        from sbmb.core.clock import VirtualClock
        from sbmb.sim.emulated_mpu9250 import EmulatedMPU9250
        from sbmb.sim.imu_model import ImuErrorModel
        from sbmb.sim.wiring import read_wiring

        where = ctx.config.get("_path", "sim board")
        sim = ctx.config.get("sim", {})
        wiring = read_wiring(sim.get("wiring") if isinstance(sim, dict) else None, params, where)
        model = ImuErrorModel(params, 1000.0, ideal=True, mounting=wiring.imu_alignment)
        rest = model.chip_values((0.0, 0.0, 0.0), (0.0, 0.0, -params.bike.g_m_s2), model.mag_field_ned_ut)
        chip = EmulatedMPU9250(VirtualClock(), lambda t_s: rest, address=wiring.imu_address)
        return imu_checks.probe_i2c(chip, ctx.section("imu"), ("SDA", "SCL"))

    from sbmb.sim.wiring import SECTIONS

    def check(config):
        from sbmb.sim.board import read_sim_board

        read_sim_board(config, params)

    return open_board, probe_bus, None, SECTIONS, check


def _pi_parts(hardware, opened):
    from sbmb.hal.i2c_smbus import SMBusI2C
    from sbmb.hal.pi_board import open_pi_board, read_sections

    def open_board(config):
        return opened(open_pi_board(config, **hardware))

    def probe_bus(ctx):
        s = read_sections(ctx.config)
        bus = hardware.get("i2c_bus")
        if bus is None:
            try:
                bus = SMBusI2C(s["i2c"]["bus"], s["i2c"]["timeout_ms"])
            except UserError as exc:
                return Result(False, "%s: enable I2C (raspi-config, or dtparam=i2c_arm=on in config.txt)"
                              % exc, stop=True)
        try:
            return imu_checks.probe_i2c(bus, s["imu"], PI_I2C_PINS.get(s["i2c"]["bus"], ("SDA", "SCL")))
        finally:
            if "i2c_bus" not in hardware:
                bus.close()

    def has_magnetometer(ctx):
        return read_sections(ctx.config)["imu"]["mag"]

    from sbmb.hal.pi_board import SECTIONS

    return open_board, probe_bus, has_magnetometer, SECTIONS, read_sections


def _bridge_parts(hardware, opened):
    from sbmb.hal.bridge import protocol as P
    from sbmb.hal.bridge.board import open_bridge_board

    def open_board(config):
        return opened(open_bridge_board(config, **hardware))

    def probe_bus(ctx):
        try:
            board = ctx.board
        except SensorFault as exc:
            return Result(False,
                          "%s: check the MPU-9250's wiring to the Nano (VCC 3.3 V, GND, SDA A4, SCL A5, AD0 "
                          "to GND: the firmware talks to 0x68)" % exc, stop=True)
        return imu_checks.bridge_status(board)

    def has_magnetometer(ctx):
        return bool(ctx.board.link.status["flags"] & P.FLAG_MAG_OK)

    from sbmb.hal.bridge.board import SECTIONS, read_sections

    return open_board, probe_bus, has_magnetometer, SECTIONS, read_sections


def make_bringup(board, params, person, hardware=None, hand=None, phone=None, opened=None, **options):
    """A Bringup for the board name or path; `hand` and `phone` (SimPhone) serve a simulated board,
    `hardware` the others' factories; `opened(board)` is called with each board opened (a rig's wiring
    of it) and returns it; options go to Bringup."""
    opened = opened or (lambda b: b)
    path = board_path(board)
    config = load_board_config(board)
    with open(path, encoding="utf-8") as f:
        text = f.read()
    factory = config["factory"]
    if factory == SIM:
        parts = _sim_parts(params, hand, phone)
    elif factory == PI:
        parts = _pi_parts(dict(hardware or {}), opened)
    elif factory == BRIDGE:
        parts = _bridge_parts(dict(hardware or {}), opened)
    else:
        raise UserError("%s: bring-up knows the sim, pi and bridge boards, not factory %r" % (path, factory))
    open_board, probe_bus, has_magnetometer, defaults, check = parts
    check(config)  # a bad board file is one line before anything runs
    return Bringup(path, text, config, open_board, probe_bus, person, params,
                   has_magnetometer=has_magnetometer, defaults=defaults, **options)


def simulated_bringup(board, params, start=None, end=None, yes=True, fallback=None, say=None, **options):
    """(report, hand): a bring-up of a simulated board (name or path) with the simulated hand and phone;
    options go to Bringup (out_path, calibration_path, ...)."""
    from sbmb.bringup.sequence import run_steps
    from sbmb.sim.hand import SimulatedHand

    phone = SimPhone()
    try:
        hand = SimulatedHand(params, yes=yes, fallback=fallback, phone=phone.send)
        ctx = make_bringup(board, params, hand, hand=hand, phone=phone, yes=yes,
                           say=say or (lambda text: None), **options)
        try:
            return run_steps(ctx, start=start, end=end), hand
        finally:
            ctx.close()
    finally:
        phone.close()
