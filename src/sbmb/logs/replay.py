"""Replay: the balancing step re-run on a recorded log's IMU samples.

A `ReplayBoard` stands in for the bike: its IMU returns each row's raw sample (a row without one is the
sensor fault it was), its encoder the recorded encoder reading, its clock the recorded loop times.
`BalanceLoop` runs unchanged on it, with the estimator and controller asked for, period by period, with
the recorded setpoints and forward speed (a ride's, `RecordedRide`), and the recorded parameter changes
(the rows' `param_change`) handed to `on_change(name, value)` at the period they were swapped in. What
it commands goes nowhere: the bike moved as recorded, so the model-based wheel-speed estimate is fed the
voltage the recorded run applied (the wheel really got it). With the recording's own settings, the
replayed commands are the recorded ones, bit for bit.
"""

import math

from sbmb.assembly import assemble
from sbmb.core.arming import ARM, RESET, SIM_TEST_STAND, Request
from sbmb.core.clock import VirtualClock
from sbmb.core.messages import ImuSample
from sbmb.core.supervisor import ARMED, DISARMED, FAULT
from sbmb.core.tunables import parse_changes
from sbmb.errors import SensorFault, UserError
from sbmb.logs.sinks import Recorder

RAW = ("gyr_raw_x_rad_s", "gyr_raw_y_rad_s", "gyr_raw_z_rad_s", "acc_raw_x_m_s2", "acc_raw_y_m_s2",
       "acc_raw_z_m_s2", "mag_raw_x_ut", "mag_raw_y_ut", "mag_raw_z_ut")
CALIBRATED = ("gyr_x_rad_s", "gyr_y_rad_s", "gyr_z_rad_s", "acc_x_m_s2", "acc_y_m_s2", "acc_z_m_s2",
              "mag_x_ut", "mag_y_ut", "mag_z_ut")


def _sample(row, names):
    if row.get(names[0]) is None:
        return None
    mag = None if row.get(names[6]) is None else (row[names[6]], row[names[7]], row[names[8]])
    return ImuSample(row["t_s"], (row[names[0]], row[names[1]], row[names[2]]),
                     (row[names[3]], row[names[4]], row[names[5]]), mag)


class _Imu:
    def __init__(self, board):
        self.board = board

    def read(self):
        sample = _sample(self.board.row, RAW)
        if sample is None:
            raise SensorFault("no IMU sample in the recorded row (the recording's sensor fault)")
        return sample


class _Motor:
    def __init__(self):
        self.pwm = 0

    def set_pwm(self, pwm):
        self.pwm = int(pwm)

    def stop(self):
        self.pwm = 0


class _Encoder:
    def __init__(self, board):
        self.board = board

    def read_rad_s(self):
        value = self.board.row.get("wheel_speed_enc_rad_s")
        if value is None:
            raise UserError("row at t = %.3f s has no encoder reading (the controller needs one)"
                            % self.board.row["t_s"])
        return value


class RecordedCalibration:
    """The calibration the recorded run applied, as its calibrated columns say."""

    def __init__(self, board):
        self.board = board

    def apply(self, sample):
        return _sample(self.board.row, CALIBRATED)


class ReplayBoard:
    """The board contract over a recorded log; `row` is the row being replayed."""

    simulated = True  # it drives nothing: the recording's arms are the test stand's (sbmb.core.arming)

    def __init__(self, encoder=False):
        self.clock = VirtualClock()
        self.imu = _Imu(self)
        self.wheel_motor = _Motor()
        self.drive_motor = None
        self.steer_servo = None
        self.wheel_encoder = _Encoder(self) if encoder else None
        self.commands = None
        self.row = None

    def close(self):
        self.wheel_motor.stop()


class RecordedActuation:
    """The controller, with the voltage the recorded run applied fed to its wheel-speed estimate."""

    def __init__(self, controller, board):
        self._controller = controller
        self._board = board

    def __getattr__(self, name):
        return getattr(self._controller, name)

    def observe_applied(self, voltage_v, lean_rate_rad_s, dt_s):
        recorded = self._board.row.get("voltage_v")
        self._controller.observe_applied(voltage_v if recorded is None else recorded, lean_rate_rad_s, dt_s)


class RecordedRide:
    """The loop's ride part (sbmb.control.ride) as recorded: the forward speed the run measured goes to the
    estimator and the controller; the drive and servo outputs go nowhere."""

    def __init__(self, board):
        self._board = board
        self.drive_pwm = 0

    @property
    def drive_voltage_v(self):
        return self._board.row.get("drive_voltage_v")

    def before(self, setpoint, dt_s):
        return self._board.row.get("speed_m_s")

    def after(self, armed, steer_cmd_rad):
        """The bike drove and steered as recorded."""

    def check_speed(self, yaw_rate_rad_s, lean_rad, dt_s):
        """The yaw-rate check's verdict as recorded (the row's failsafe column)."""
        recorded = self._board.row.get("failsafe") or ""
        return "speed estimate implausible (as recorded)" if "speed_implausible" in recorded.split() else ""

    def stop(self):
        """Nothing to stop."""


def replay(log, params, estimator, controller, calibration=None, encoder=False, gains=None, on_change=None):
    """Re-runs the loop on the log's rows; returns the replayed rows (one per recorded row, until the
    replayed supervisor stops). calibration: None to use the recorded calibrated values (or
    the raw ones where the run had no calibration), or a calibration object to apply to the raw values.
    The arm and reset requests are the recording's: where it went armed, the replay asks to arm (as a
    test stand: the recorded lean is what it was); where its fault was reset, the replay asks to reset.
    `gains` carry the capture region of the supervisor's cut-off (default: the recorded gains').
    `on_change(name, value)`: applies one recorded parameter change (None: they are not replayed)."""
    if not log.has(RAW[0]):
        raise UserError("%s: no raw IMU columns (%s, ...): the log is older than sbmb's blackbox rows"
                        % (log.path, RAW[0]))
    for name in RAW[:6] + ("state",) + (CALIBRATED[:6] if log.has(CALIBRATED[0]) else ()):
        if name not in log.columns:
            raise UserError("%s: no %s column: cannot replay (a log the loop wrote has every raw IMU column)"
                            % (log.path, name))
    if not log.has("t_us"):
        raise UserError("%s: no t_us column (the loop's clock): cannot replay" % log.path)
    board = ReplayBoard(encoder=encoder)
    if calibration is None and log.has(CALIBRATED[0]):
        calibration = RecordedCalibration(board)
    recorder = Recorder()
    runner = assemble(params, board, RecordedActuation(controller, board), estimator,
                      gains if gains is not None else log.metadata.get("gains"), [recorder], calibration,
                      ride=RecordedRide(board), arming=SIM_TEST_STAND)
    balance, supervisor = runner.balance, runner.supervisor
    sp = balance.setpoint
    arm = None
    for index, row in enumerate(log.rows):
        board.row = row
        t_us = row["t_us"]
        if on_change is not None and row.get("param_change"):
            _apply_changes(log, index, row["param_change"], on_change)
        board.clock.sleep_until_us(t_us)
        sp.lean_rad = math.radians(row.get("target_deg") or 0.0)
        sp.steer_rad = math.radians(row.get("steer_cmd_deg") or 0.0)
        sp.speed_m_s = row.get("speed_cmd_m_s") or 0.0
        recorded_state = row.get("state")
        if recorded_state == DISARMED and supervisor.state == FAULT:
            runner.request(Request(RESET, "the recording"))  # where the recording's fault was reset
        if recorded_state == ARMED and supervisor.state != ARMED and (arm is None or arm.answer is not None):
            arm = runner.request(Request(ARM, "test stand", at_s=-math.inf))  # in this period, where it armed
        if not runner.step(t_us):
            break
    return recorder.rows


def _apply_changes(log, index, text, on_change):
    """The row's recorded changes through on_change; UserError naming the log and row when unreadable."""
    try:
        changes = parse_changes(text)
    except ValueError as exc:
        raise UserError("%s row %d: param_change: %s" % (log.path, index + 1, exc)) from None
    for name, value in changes:
        try:
            on_change(name, value)
        except UserError as exc:
            raise UserError("%s row %d: param_change: %s" % (log.path, index + 1, exc)) from None


def compare(recorded_rows, replayed_rows, names=("lean_deg", "voltage_v", "pwm", "wheel_speed_est_rad_s")):
    """Per field: RMS and largest |replayed - recorded| over the rows both have values for, and how many
    of those rows are bit-for-bit equal."""
    out = {}
    for name in names:
        diffs, equal = [], 0
        for a, b in zip(recorded_rows, replayed_rows):
            x, y = a.get(name), b.get(name)
            if x is None or y is None:
                continue
            diffs.append(y - x)
            equal += x == y
        n = len(diffs)
        out[name] = {
            "rows": n,
            "rms_diff": math.sqrt(sum(d * d for d in diffs) / n) if n else None,
            "max_abs_diff": max(abs(d) for d in diffs) if n else None,
            "equal_rows": equal,
        }
    return out
