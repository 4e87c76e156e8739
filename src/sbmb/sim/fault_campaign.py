"""The fault-injection campaign (`sbmb faults`, `sbmb bench faults`): each fault injected into a
balancing simulated bike, its reaction timed and its latching checked.

Each run: held still for the calibration, released upright and armed by the test stand, balancing for
`BALANCE_S`; the fault is injected; the time from the injection to the wheel motor's last command
other than 0 (the motor stays off from then on) is measured on the board's own motor calls, in virtual
time. Then a hand picks the bike up and holds it upright: while the fault lasts, a reset and an arm
request must both be refused; the fault is removed and, `RECOVER_S` later (the supervisor's healthy_s),
the state must still be "fault" (latched); a reset and an arm request must then be accepted and the
bike balance again once let go.

Boards: "sim" (the IMU error model; IMU faults injected at `imu.read()`, with PX4's kinds), "emulated"
(the real MPU-9250 driver on the register-level chip; IMU faults injected in the chip,
`EmulatedMPU9250.inject`, and a brown-out). Failsafes that keep balancing (the RC link) are timed to the
drive off and the bars straight; they latch nothing.
"""

import math
import random

from sbmb.assembly import assemble
from sbmb.control.gain_design import gains_for
from sbmb.control.controllers import make_controller
from sbmb.core.arming import ARM, RESET, Request
from sbmb.core.messages import ImuSample
from sbmb.control.ride import RideControl
from sbmb.core.supervisor import ARMED, FAULT
from sbmb.errors import IO, SensorFault
from sbmb.fusion.registry import make_bike_estimator
from sbmb.hal.bluetooth import RcLink, RcProtocol
from sbmb.sim.actuators import IdealSupply
from sbmb.sim.board import SimBoard
from sbmb.sim.emulated_imu import use_emulated_imu
from sbmb.sim.parallel import run_calls
from sbmb.sim.rides import ScriptedPort

BALANCE_S = 1.0  # balancing before the injection
OBSERVE_S = 1.5  # after the injection, before the bike is picked up
# held upright after the fault is removed, before the reset (a driver restart: 1 s, then healthy_s)
RECOVER_S = 2.5
AGAIN_S = 1.0  # balancing after the re-arm
BOARDS = ("sim", "emulated")
IMU_KINDS = ("off", "stuck", "garbage", "wrong", "slow", "delayed", "intermittent")


class MotorProbe:
    """The board's wheel motor, recording (t_us, pwm) of every command."""

    def __init__(self, motor, clock):
        self.motor = motor
        self.clock = clock
        self.calls = []

    @property
    def pwm(self):
        return self.motor.pwm

    def set_pwm(self, pwm):
        self.calls.append((self.clock.now_us(), pwm))
        self.motor.set_pwm(pwm)

    def stop(self):
        self.calls.append((self.clock.now_us(), 0))
        self.motor.stop()

    def off_since_us(self, after_us):
        """The time of the first 0 after the last command other than 0 (None: still on)."""
        last_on = None
        for t, pwm in self.calls:
            if pwm:
                last_on = t
        if last_on is None or last_on < after_us:
            first = [t for t, pwm in self.calls if t >= after_us and not pwm]
            return first[0] if first else None
        later = [t for t, pwm in self.calls if t > last_on and not pwm]
        return later[0] if later else None


class FaultyImu:
    """PX4's sensor failure kinds at the board's `imu.read()` (the IMU error model has no registers)."""

    def __init__(self, inner, clock, seed=0):
        self.inner = inner
        self.clock = clock
        self.kind = "ok"
        self._rng = random.Random(seed)
        self._held = None
        self._history = []
        self._reads = 0

    def inject(self, kind):
        self.kind = kind
        self._held = None
        self._reads = 0

    def read(self):
        s = self.inner.read()
        self._history.append(s)
        del self._history[:-60]
        kind, self._reads = self.kind, self._reads + 1
        if kind == "off":
            raise SensorFault("simulated IMU off: no answer", IO)
        if kind == "intermittent" and self._rng.random() < 0.3:
            raise SensorFault("simulated IMU: a read failed", IO)
        if kind == "stuck":  # the values freeze; the samples keep coming
            self._held = self._held or s
            return ImuSample(s.t, self._held.gyr, self._held.acc, self._held.mag, self._held.flags)
        if kind == "garbage":
            u = self._rng.uniform
            return ImuSample(s.t, (u(-8.0, 8.0), u(-8.0, 8.0), u(-8.0, 8.0)), (u(-39.0, 39.0), u(-39.0, 39.0),
                                                                              u(-39.0, 39.0)), s.mag)
        if kind == "wrong":  # as the chip's "wrong": gyro +0.2 rad/s on x, accelerometer at half scale
            return ImuSample(s.t, (s.gyr[0] + 0.2, s.gyr[1], s.gyr[2]), tuple(0.5 * a for a in s.acc), s.mag,
                             s.flags)
        if kind == "slow":  # one sample in 10: the others repeat it
            if self._held is None or self._reads % 10 == 0:
                self._held = s
            return self._held
        if kind == "delayed":  # 0.1 s old, with its own time stamp
            return self._history[-11] if len(self._history) > 10 else self._history[0]
        return s


class Fault:
    """One row: `inject(rig)` starts it, `clear(rig)` ends it; `expected` reaction; `deadline_s`;
    `codes`: the fault codes that count as the expected reaction; `latches`: False for a failsafe that
    keeps balancing; `evidence(rig)`: {name: count} that shows the fault really happened (each must be
    above 0 for the row to pass), for a fault that leaves the bike balancing."""

    def __init__(self, name, expected, deadline_s, codes, inject, clear=None, latches=True, boards=BOARDS,
                 rides=False, encoder=False, emulated=None, refaults=False, evidence=None):
        self.name = name
        self.expected = expected
        self.deadline_s = deadline_s
        self.codes = codes
        self.inject = inject
        self.clear = clear or (lambda rig: None)
        self.latches = latches
        self.boards = boards
        self.rides = rides  # the rider drives (the RC row), else the bike stands
        self.encoder = encoder  # a wheel encoder fitted (the wheel's speed is measured, not estimated)
        self.refaults = refaults  # the cause is invisible while disarmed: a re-arm faults again at once
        # what differs through the real driver: expected, deadline_s, codes, latches
        self.emulated = emulated or {}
        self.evidence = evidence

    def on(self, board_name):
        """The row as it applies to a board (the emulated chip behind the real driver may differ)."""
        if board_name != "emulated" or not self.emulated:
            return self
        row = Fault(self.name, self.expected, self.deadline_s, self.codes, self.inject, self.clear,
                    self.latches,
                    self.boards, self.rides, self.encoder, refaults=self.refaults, evidence=self.evidence)
        for key, value in self.emulated.items():
            setattr(row, key, value)
        return row


def _imu(kind, codes, deadline_s, expected, emulated=None):
    def inject(rig):
        rig.imu_fault(kind)

    def clear(rig):
        rig.imu_fault("ok")

    return Fault("imu " + kind, expected, deadline_s, codes, inject, clear, emulated=emulated)


def _stall(rig):
    rig.board.clock.advance_us(300000)  # this period's step takes 0.3 s


def _nan_gains(rig):
    rig.controller.k_lean = float("nan")


def _restore_gains(rig):
    rig.controller.k_lean = rig.k_lean


def _spin_wheel(rig):
    p = rig.sim.plant
    p.x = (p.x[0], p.x[1], 0.95 * rig.no_load_rad_s) + tuple(p.x[3:])


def _stop_wheel(rig):
    p = rig.sim.plant
    p.x = (p.x[0], p.x[1], 0.0) + tuple(p.x[3:])


def _low_battery(rig):
    rig.healthy_supply, rig.sim.supply = rig.sim.supply, IdealSupply(4.5)  # the pack collapses to 4.5 V


def _battery_back(rig):
    rig.sim.supply = rig.healthy_supply


def _push(torque_n_m, duration_s):
    def inject(rig):
        rig.sim.plant.push(torque_n_m, duration_s)
    return inject


def _nan_gyro(rig):
    rig.imu_nan = True


def _gyro_back(rig):
    rig.imu_nan = False


def _rc_silent(rig):
    rig.port.silent = True


IMU_ROWS = (
    _imu("off", ("imu_off", "imu_io", "imu_not_running"), 0.03, "motor off: sensor fault",
         {"deadline_s": 0.06,
          "expected": "motor off: sensor fault (the driver's retries, then 5 stale reads)"}),
    _imu("stuck", ("imu_stuck",), 0.35, "motor off: the IMU repeats its samples"),
    _imu("garbage", ("imu_garbage", "imu_saturated", "imu_nonfinite", "fell"), 0.3,
         "motor off: impossible values (or the fall the first garbage rate fakes at once)"),
    _imu("wrong", ("fell", "imu_garbage"), 1.5,
         "motor off when the wrong values make it fall (capture region)"),
    _imu("slow", ("imu_slow", "imu_stale"), 0.55, "motor off: fresh samples below half the loop rate"),
    _imu("delayed", ("imu_delayed", "fell"), 0.3, "motor off: samples 100 ms late (or the fall they cause)",
         {"deadline_s": 1.0,
          "expected": "motor off when the delay makes it fall: the driver stamps samples at "
          "read time, so the delay itself is invisible"}),
    _imu("intermittent", ("imu_off", "imu_io", "imu_not_running"), 0.1, "motor off at the first failed read",
         {"latches": False, "deadline_s": None, "codes": (),
          "expected": "the driver retries each failed transfer (4 tries): keeps balancing"}),
)

FAULTS = IMU_ROWS + (
    Fault("imu brown-out", "the driver restores its configuration; keeps balancing", None, (),
          lambda rig: rig.chip.brown_out(), latches=False, boards=("emulated",)),
    Fault("imu saturated", "motor off: saturation reported as saturation, not as a fall", 0.03,
          ("imu_saturated",), _push(10.0, 0.02)),
    Fault("non-finite gyro", "motor off: NaN rate never reaches the controller", 0.02, ("imu_nonfinite",),
          _nan_gyro, _gyro_back),
    Fault("non-finite gains", "motor off: NaN controller output never reaches the motor", 0.02,
          ("output_nonfinite",), _nan_gains, _restore_gains, refaults=True),
    Fault("loop stall 0.3 s", "output watchdog: motor off 0.2 s into the stall", 0.21, ("loop_stall",),
          _stall),
    Fault("wheel at 95 % no-load", "motor off: no torque left (encoder fitted)", 0.02, ("wheel_no_load",),
          _spin_wheel, _stop_wheel, encoder=True),
    Fault("battery 4.5 V", "motor off after 1 s below the 4.8 V cut-off", 1.02, ("battery_low",),
          _low_battery, _battery_back),
    Fault("push beyond capture", "motor off: the state left the capture region", 0.1, ("fell",),
          _push(0.6, 0.05)),
    Fault("rc link lost",
          "drive off, bars straight, keeps balancing (0.5 s link timeout, then the rider's ramp)",
          None, (), _rc_silent, latches=False, rides=True),
)


class NanGate:
    """The board's IMU, with a NaN roll rate while `rig.imu_nan`."""

    def __init__(self, inner, rig):
        self.inner = inner
        self.rig = rig
        if hasattr(inner, "start"):
            self.start = inner.start

    def read(self):
        s = self.inner.read()
        if self.rig.imu_nan:
            return ImuSample(s.t, (float("nan"), s.gyr[1], s.gyr[2]), s.acc, s.mag, s.flags)
        return s


class QuietablePort(ScriptedPort):
    """The RC app's bytes, until it falls silent."""

    silent = False

    def read(self, n):
        data = ScriptedPort.read(self, n)
        return b"" if self.silent else data


def rc_app_keys(params, rides):
    """The RC app's bytes, resent every 0.1 s: [(t_s, bytes)] riding at 30 % for the RC row, else
    standing ("S")."""
    keys = (b"3F", b"3RRRRF") if rides else (b"S", b"S")
    return [(k * 0.1,
             keys[0] if k else keys[1]) for k in range(int((params.loop.calibration_s + 10.0) / 0.1))]


class Rig:
    """A balancing simulated bike, ready for one fault. `sim`: the SimBoard (plant, supply, hold);
    `board`: what the loop drives (the same SimBoard here; the bridge board in sbmb.sim.bridge_campaign)."""

    def __init__(self, params, board_name, seed=0, rides=False, encoder=False):
        self.params = params
        self.board_name = board_name
        self.gains = gains_for(params)
        self._make_board(params, board_name, seed, rides, encoder)
        self.controller = make_controller("lqr-encoder" if encoder else "lqr-fast", params, self.gains)
        self.k_lean = self.controller.k_lean
        v_max, pwm_max = params.actuator.supply_voltage_v, params.actuator.pwm_max
        self.ride = RideControl(self.board, params, v_max, pwm_max)
        # As `sbmb run` builds it (the output watchdog on boards with an emergency_stop), armed by the
        # rider's checks as the hand lets go of the upright bike.
        self.runner = assemble(params, self.board, self.controller, make_bike_estimator("kalman2", params),
                               self.gains, ride=self.ride)
        self.runner.request(Request(ARM, "test stand", at_s=0.0))
        self.balance, self.supervisor, self.watchdog = (self.runner.balance, self.runner.supervisor,
                                                        self.runner.watchdog)
        self.no_load_rad_s = (self.supervisor.wheel_limit_rad_s
                              / self.supervisor.settings["wheel_max_fraction"])

    def _make_board(self, params, board_name, seed, rides, encoder):
        self.sim = self.board = SimBoard(params, seed=seed, hold_until_s=params.loop.calibration_s,
                                         encoder=encoder)
        self.chip = use_emulated_imu(self.board) if board_name == "emulated" else None
        self.faulty = None
        if self.chip is None:
            self.faulty = FaultyImu(self.board.imu, self.board.clock, seed)
            self.board.imu = self.faulty
        self.imu_nan = False
        self.board.imu = NanGate(self.board.imu, self)
        self.probe = MotorProbe(self.board.wheel_motor, self.board.clock)
        self.board.wheel_motor = self.probe
        self.drive_probe = MotorProbe(self.board.drive_motor, self.board.clock)
        self.board.drive_motor = self.drive_probe
        self.port = QuietablePort(self.board.clock, rc_app_keys(params, rides))
        servo = params.steer_servo
        self.board.commands = RcLink(self.port, self.board.clock,
                                     RcProtocol(servo.min_angle_deg, servo.max_angle_deg,
                                                servo.centre_angle_deg))

    def imu_fault(self, kind):
        if self.chip is not None:
            self.chip.inject(kind, **({"delay_s": 0.1} if kind == "delayed" else {}))
        else:
            self.faulty.inject(kind)

    def now_s(self):
        return self.board.clock.now_us() * 1e-6

    def run_s(self, seconds, action=None):
        """Runs the loop `seconds` more; `action(rig)` once, inside the first period's step (after the
        watchdog's kick, before the read)."""
        if action is not None:
            self.balance.post(lambda: action(self))
        self.runner.run_for(seconds)

    def ask(self, action):
        """The rider's request (sbmb.core.arming), served in the next period; its answer."""
        req = self.runner.request(Request(action, "RC app"))
        self.run_s(0.01)
        return req.answer

    def pick_up(self):
        """A hand holds the frame upright and still."""
        p = self.sim.plant
        p.x = (0.0, 0.0) + tuple(p.x[2:])
        p.held = True
        self.sim.hold_until_s = float("inf")

    def let_go(self):
        self.sim.hold_until_s = self.now_s()

    def servo_deg(self):
        return self.board.steer_servo.angle_deg

    def close(self):
        self.runner.finish()


def run_fault(params, fault, board_name, seed=0, make_rig=Rig):
    """One row of the campaign: a dict (keys in docs/safety.md). `make_rig(params, board_name, seed, rides,
    encoder)`: the balancing bike the fault goes into."""
    fault = fault.on(board_name)
    rig = make_rig(params, board_name, seed, fault.rides, fault.encoder)
    try:
        return _run_fault(rig, params, fault, board_name)
    finally:
        rig.close()


def _run_fault(rig, params, fault, board_name):
    sup = rig.supervisor
    rig.run_s(params.loop.calibration_s + BALANCE_S)
    row = {"fault": fault.name, "board": board_name, "expected": fault.expected,
           "deadline_s": fault.deadline_s, "armed_before": sup.state == ARMED}
    t_inject_us = rig.board.clock.now_us()
    drive_before = rig.drive_probe.pwm
    rig.run_s(OBSERVE_S, fault.inject)
    off_us = rig.probe.off_since_us(t_inject_us)
    row["motor_off_s"] = (off_us - t_inject_us) * 1e-6 if off_us is not None and fault.latches else None
    row["reaction"] = sup.fault_code or ", ".join(sorted(sup.failsafes)) or sup.state
    row["detail"] = sup.fault or "; ".join(sup.failsafes.values())
    if fault.evidence is not None:
        row["evidence"] = fault.evidence(rig)
    if not fault.latches:
        return _failsafe_row(rig, fault, row, t_inject_us, drive_before)
    rig.pick_up()
    rig.run_s(0.6)  # held upright and still, the fault still present
    row["reset_refusal"] = rig.ask(RESET)  # the reason given, "" when accepted
    row["reset_refused_during"] = bool(row["reset_refusal"])
    row["arm_refused_during"] = bool(rig.ask(ARM))
    if not row["arm_refused_during"] and fault.refaults:
        # Nothing the supervisor watches while disarmed shows this cause: re-armed, it must fault again
        # at once, the motor never getting the bad value.
        rig.run_s(0.02)
        row["arm_refused_during"] = "re-faults" if sup.state == FAULT and rig.probe.pwm == 0 else False
    rig.run_s(0.01, fault.clear)
    rig.run_s(RECOVER_S)
    row["latched"] = sup.state == FAULT
    row["reset_after"] = rig.ask(RESET) or "accepted"
    rig.run_s(0.6)  # still for arm_still_s
    row["rearm_after"] = rig.ask(ARM) or "accepted"
    rig.let_go()
    rig.run_s(AGAIN_S)
    row["balancing_again"] = sup.state == ARMED and abs(rig.sim.plant.x[0]) < math.radians(2.0)
    row["passed"] = bool(row["armed_before"] and row["motor_off_s"] is not None
                         and row["motor_off_s"] <= fault.deadline_s and sup_code_ok(row, fault)
                         and (row["reset_refused_during"] or row["arm_refused_during"] == "re-faults")
                         and row["arm_refused_during"] and row["latched"]
                         and row["reset_after"] == "accepted" and row["rearm_after"] == "accepted"
                         and row["balancing_again"])
    return row


def sup_code_ok(row, fault):
    return row["reaction"] in fault.codes


def _failsafe_row(rig, fault, row, t_inject_us, drive_before):
    sup = rig.supervisor
    row["latched"] = False
    row["reset_refused_during"] = row["arm_refused_during"] = None
    row["reset_after"] = row["rearm_after"] = "n/a"
    if fault.name == "rc link lost":
        protocol = rig.board.commands.protocol
        last_byte_us = protocol.last_byte_us
        ramp_s = rig.params.ride.top_speed_m_s * 0.3 / rig.params.ride.accel_m_s2  # the app's "3": 30 %
        row["deadline_s"] = protocol.link_timeout_us * 1e-6 + ramp_s + 0.05
        off_us = rig.drive_probe.off_since_us(last_byte_us)
        row["drive_off_s"] = (off_us - last_byte_us) * 1e-6 if off_us is not None else None
        row["motor_off_s"] = None
        row["passed"] = bool(row["armed_before"] and drive_before != 0 and row["drive_off_s"] is not None
                             and row["drive_off_s"] <= row["deadline_s"]
                             and abs(rig.servo_deg() - protocol.centre_deg) < 1e-6 and sup.state == ARMED
                             and "rc_link_lost" in sup.failsafes)
    else:  # the driver rides through it (a brown-out, failed transfers): the bike goes on balancing
        row["passed"] = bool(row["armed_before"] and sup.state == ARMED and not sup.fault
                             and abs(rig.sim.plant.x[0]) < math.radians(2.0)
                             and all(v > 0 for v in row.get("evidence", {}).values()))
    return row


def _row(params, name, board_name, seed):
    return run_fault(params, next(f for f in FAULTS if f.name == name), board_name, seed)


def campaign(params, board_name="sim", names=None, seed=0, jobs=1):
    """The rows for one board; `names`: only these faults (None: all that apply to the board); each
    fault's run on one of `jobs` processes (sbmb.sim.parallel; None: every core)."""
    chosen = [f.name for f in FAULTS if board_name in f.boards and (names is None or f.name in names)]
    return run_calls([(_row, (params, name, board_name, seed), {}) for name in chosen], jobs)


def format_table(rows):
    def s(v, fmt="%.3f"):
        return "-" if v is None else (fmt % v if isinstance(v, float) else str(v))

    head = "%-22s %-16s %8s %9s %7s %9s %9s %s" % ("fault", "reaction", "deadline", "motor off", "latched",
                                                  "re-arm", "after", "result")
    lines = [head]
    for r in rows:
        refused = r["arm_refused_during"]
        off = r.get("motor_off_s") if r.get("motor_off_s") is not None else r.get("drive_off_s")
        lines.append("%-22s %-16s %8s %9s %7s %9s %9s %s" % (
            r["fault"], r["reaction"], s(r["deadline_s"], "%.2f s"), s(off, "%.3f s"),
            "yes" if r["latched"] else "no",
            ("-" if refused is None else refused if isinstance(refused, str)
             else "refused" if refused else "ALLOWED"),
            "re-armed" if r["rearm_after"] == "accepted" else r["rearm_after"][:9],
            "pass" if r["passed"] else "FAIL"))
    return "\n".join(lines)
