"""The balancing step, the same on every board (MicroPython-safe):

    posted functions -> [rider's commands, forward speed] -> IMU sample (checked) -> calibration ->
    gyro-bias removal -> estimator (checked) -> arm/disarm/reset requests -> supervisor -> controller
    (output checked) -> PWM -> [drive, servo, yaw-rate check of the speed] -> one telemetry row to
    every sink

The bracketed parts run when the loop has a `ride` (sbmb.control.ride.RideControl): the board drives
and steers; the forward speed goes to the estimator (`update(..., speed)`) and the controller
(`Measured.speed_m_s`); without one the speed is unknown (None). Of the RC app's events it polled, a
lost link is the supervisor's failsafe rc_link_lost, and arm (a reset while a fault is latched) and
disarm are requests like any other; while armed, a speed estimate the gyro's yaw rate contradicts is
the failsafe speed_implausible (a warning: the ride goes on).

Every arm, disarm and reset, whoever asks, is a sbmb.core.arming.Request handed to `request(req)` and
served at one place in the step, with the supervisor's checks (sbmb.core.supervisor, whose loop
interface is all the step uses).

At start the bike is held still for `calibration_s`: the gyro bias is averaged (the estimator sees the
bias-corrected rates meanwhile and settles on the accelerometer's lean). A frame that moved more than
`max_calibration_motion_rad_s` meanwhile latches a fault and the calibration starts again.

Nothing ends the loop but `stop()`: after a fall or a fault the motor is off and the supervisor waits
for a reset and an arm request (sbmb.core.supervisor). A failed IMU read is retried every period; a
driver with `start()` is restarted once a second while it fails. When the supervisor arms, a board
with `arm_outputs()` (the bridge: the Nano disarms itself when its watchdog fires) arms its outputs.
"""

import math

from sbmb.core.arming import ARM, DISARM, RESET, Request
from sbmb.core.finite import is_finite, safe_pwm
from sbmb.core.messages import ACC_CLIPPED, CHANGE_SEPARATOR, Measured, Setpoint
from sbmb.core.supervisor import FAULT, STOPPED
from sbmb.errors import SensorFault
from sbmb.fusion.tilt import roll_from_acc

IMU_RESTART_US = 1000000


class BalanceLoop:
    """One `step(t_us)` per loop period; returns False once the run was stopped (`stop()`).

    `sinks`: objects with `write(row)` that get one telemetry row per period (a dict, every field
    documented in sbmb.core.telemetry.FIELDS; the board's truth appended). `timing`: the fixed-rate
    loop's LoopStats, for the row's lateness and step duration (None: left empty). `post(fn)` from any
    thread: fn() runs in the loop at the start of the next period (tunables). `request(req)` from any
    thread: an arm, disarm or reset request (sbmb.core.arming). `setpoint` (sbmb.core.messages.Setpoint)
    is what the rider asks for.
    """

    def __init__(self, board, estimator, controller, supervisor, voltage_max_v, pwm_max=255,
                 calibration_s=1.0, calibration=None, sinks=(), truth=None,
                 max_calibration_motion_rad_s=0.05, ride=None):
        self.board = board
        self.estimator = estimator
        self.controller = controller
        self.supervisor = supervisor
        self.voltage_max_v = voltage_max_v
        self.pwm_max = pwm_max
        self.calibration_s = calibration_s
        self._calibration_us = int(round(calibration_s * 1e6))
        self.calibration = calibration
        self.sinks = list(sinks)
        self.ride = ride
        self.truth = truth  # optional callable returning extra telemetry values (the sim's true state)
        self.timing = None
        self.max_calibration_motion_rad_s = max_calibration_motion_rad_s
        self.setpoint = Setpoint()
        self.measured = Measured()
        self.steer_cmd_rad = None  # servo angle relative to straight the controller wants; None: not steering
        self._posted = []
        self._changes = []  # this period's parameter changes (note_change), for the row's param_change
        self._requests = []
        self.gyro_bias = (0.0, 0.0, 0.0)
        self._bias_sum = [0.0, 0.0, 0.0]
        self._bias_n = 0
        self._rate_min = [1e9, 1e9, 1e9]
        self._rate_max = [-1e9, -1e9, -1e9]
        self._t0_us = None
        self._last_us = None
        self.lean_rad = 0.0
        self.lean_rate_rad_s = 0.0
        self.pwm = 0
        self.voltage_v = 0.0
        self._raw = self._sample = None
        self._stepped = False
        self._controller_armed_at_us = None  # the arm the controller was last reset for
        self.acc_lean_rad = None
        self._imu_failed_at_us = None
        self._calibration_ends_us = 0  # time counts from the end of the calibration

    def request(self, req):
        """Hands an arm, disarm or reset request (sbmb.core.arming.Request) to the loop (safe to call
        from another thread); returns req."""
        self._requests.append(req)
        return req

    def post(self, fn):
        """Runs fn() in the loop at the start of the next period (safe to call from another thread)."""
        self._posted.append(fn)

    def note_change(self, text):
        """Records a parameter change made in this period (a posted function's, in the loop thread): the
        row's `param_change`, so that the log says what ran from when."""
        self._changes.append(text)

    def _run_posted(self):
        posted = self._posted
        while posted:
            posted.pop(0)()

    def step(self, t_us):
        self._run_posted()
        if self._t0_us is None:
            self._t0_us = t_us
        # Time from the release (negative while calibrating) in integer microseconds: a single-precision
        # float would lose the microsecond after 16 s. Seconds only as the period's dt and for the row.
        rel_us = t_us - self._t0_us - self._calibration_us
        dt_us = t_us - self._last_us if self._last_us is not None else 0
        dt_s = dt_us * 1e-6
        self._last_us = t_us
        sup = self.supervisor
        sup.begin_period(rel_us, dt_us)
        ride = self.ride
        if ride is not None:
            self.measured.speed_m_s = ride.before(self.setpoint, dt_s)
            self._rc_events(getattr(ride, "events", ()))
        self._raw = self._sample = None
        sample = self._read(rel_us)
        estimated = False
        if sample is not None:
            if self.calibration is not None:
                sample = self.calibration.apply(sample)
            self._sample = sample
            if sup.check_calibrated(sample):
                estimated = self._estimate(rel_us, dt_s, sample)
        self._serve_requests(rel_us)
        enabled = estimated and self._supervise(rel_us)
        if enabled and not sup.check_setpoint(self.setpoint):
            enabled = False
        if enabled:
            voltage, self.steer_cmd_rad = self.controller.step(self.measured, self.setpoint, dt_s)
            voltage, self.steer_cmd_rad = sup.check_output(voltage, self.steer_cmd_rad)
            sup.check_step(self.board.clock.now_us() - t_us)
            enabled = sup.motor_enabled
        if enabled and not self._stepped:
            arm_outputs = getattr(self.board, "arm_outputs", None)  # a board whose outputs disarm themselves
            if arm_outputs is not None:
                arm_outputs()
        self._stepped = enabled
        if enabled:
            self._apply(voltage)
        else:
            self.board.wheel_motor.stop()
            self.pwm, self.voltage_v = 0, 0.0
            self.steer_cmd_rad = None
        if ride is not None:
            ride.after(enabled, self.steer_cmd_rad)
            m = self.measured
            warning = ride.check_speed(m.yaw_rate_rad_s, m.lean_rad, dt_s) if enabled else ""
            sup.set_failsafe("speed_implausible", bool(warning), warning)
        if sample is not None:
            self.controller.observe_applied(self.voltage_v, self.lean_rate_rad_s, dt_s)
        if self.sinks:
            self._publish(t_us, (t_us - self._t0_us) * 1e-6 - self.calibration_s)
        if self._changes:
            self._changes = []
        return sup.state != STOPPED

    def _read(self, t_us):
        """The board's sample if it could be read and is usable, else None (the supervisor knows why)."""
        imu = self.board.imu
        try:
            sample = self._raw = imu.read()
        except SensorFault as exc:
            self.supervisor.imu_failed(str(exc), getattr(exc, "reason", "other"))
            failed = self._imu_failed_at_us
            if hasattr(imu, "start") and failed is not None and t_us - failed >= IMU_RESTART_US:
                self._imu_failed_at_us = t_us
                try:
                    imu.start()
                except SensorFault as again:
                    self.supervisor.imu_failed("restart: %s" % again)
            elif failed is None:
                self._imu_failed_at_us = t_us
            return None
        self._imu_failed_at_us = None
        return sample if self.supervisor.check_sample(sample, self.board.clock.now_us()) else None

    def _rc_events(self, events):
        """The RC app's events (sbmb.hal.bluetooth): the arm gesture (X twice) asks to arm, or to reset a
        latched fault (the gesture again arms); x asks to disarm; a lost link turns the drive off and the
        bars straight, balancing on."""
        sup = self.supervisor
        for name, value in events:
            if name == "arm":
                if not value:
                    self.request(Request(DISARM, "RC app x"))
                else:
                    self.request(Request(RESET if sup.state == FAULT else ARM, "RC app"))
            elif name == "link":
                sup.set_failsafe("rc_link_lost", not value,
                                 "RC link silent: drive off, bars straight, balancing on")

    def _serve_requests(self, t_us):
        """Serves the waiting requests in the order they came; a scripted one (`at_s`) waits for its time
        and, to arm, for the end of the calibration."""
        sup, waiting = self.supervisor, self._requests
        for _ in range(len(waiting)):
            req = waiting.pop(0)
            scripted = req.at_s is not None
            if scripted and (not _due(t_us, req.at_s) or (req.action == ARM and not sup.calibrated)):
                waiting.append(req)
            elif req.take():
                req.answer = sup.serve(req)
                if req.on_answer is not None:
                    req.on_answer(req)

    def _estimate(self, t_us, dt_s, sample):
        """Gyro calibration and estimator for one usable sample; True when the estimate can be used."""
        sup = self.supervisor
        if t_us < self._calibration_ends_us:
            self._accumulate_bias(sample.gyr, t_us)
        else:
            sup.calibration_done()
        gx, gy, gz = sample.gyr
        bx, by, bz = self.gyro_bias
        rates = (gx - bx, gy - by, gz - bz)
        # clipped: not gravity, the estimator skips it
        acc = None if self._raw.flags & ACC_CLIPPED else sample.acc
        self.estimator.update(rates, acc, sample.mag, dt_s, self.measured.speed_m_s)
        self.lean_rad = self.estimator.roll
        bias = self.estimator.gyro_bias  # once: an estimator may build it on each read
        self.lean_rate_rad_s = rates[0] - bias[0]
        if not (is_finite(self.lean_rad) and is_finite(self.lean_rate_rad_s)) and not sup.check_values(
                "estimate_nonfinite", "estimated lean and rate", (self.lean_rad, self.lean_rate_rad_s)):
            self.estimator.reset()
            self.lean_rad = self.lean_rate_rad_s = 0.0
            return False
        self.acc_lean_rad = roll_from_acc(acc) if acc is not None else None
        if sup.needs_fresh_estimate(rates[0], self.lean_rad, self.acc_lean_rad):
            self.estimator.reset()
            bias = self.estimator.gyro_bias
        m = self.measured
        m.lean_rad, m.lean_rate_rad_s = self.lean_rad, self.lean_rate_rad_s
        m.yaw_rate_rad_s = rates[2] - bias[2]
        encoder = self.board.wheel_encoder
        m.wheel_speed_rad_s = encoder.read_rad_s() if encoder is not None else None
        return m.wheel_speed_rad_s is None or is_finite(m.wheel_speed_rad_s) or sup.check_values(
            "estimate_nonfinite", "encoder wheel speed", (m.wheel_speed_rad_s,))

    def _supervise(self, t_us):
        """The supervisor's checks of this period's estimate; True when the motor may run."""
        sup, m = self.supervisor, self.measured
        wheel = m.wheel_speed_rad_s
        if wheel is None:
            wheel = getattr(self.controller, "wheel_speed_rad_s", None)
        battery = getattr(self.board, "battery_voltage_v", None)
        link = getattr(self.board, "link_ok", None)
        enabled = sup.update(t_us, self.lean_rad, self.lean_rate_rad_s, wheel, self.setpoint.lean_rad,
                             self.acc_lean_rad, battery() if battery is not None else None,
                             link() if link is not None else None, m.speed_m_s)
        if enabled and sup.armed_at_us != self._controller_armed_at_us:
            # armed since the last step, by whatever asked (script, RC app, live view)
            self.controller.reset()
            self._controller_armed_at_us = sup.armed_at_us
        return enabled

    def stop(self, reason):
        """Ends the run (duration reached, user request): motors off, reason recorded."""
        self.board.wheel_motor.stop()
        if self.ride is not None:
            self.ride.stop()
        self.pwm, self.voltage_v = 0, 0.0
        self.supervisor.stop(reason)

    def _apply(self, voltage_v):
        pwm = safe_pwm(voltage_v / self.voltage_max_v * self.pwm_max, self.pwm_max)
        self.board.wheel_motor.set_pwm(pwm)
        self.pwm = pwm
        self.voltage_v = pwm * self.voltage_max_v / self.pwm_max

    def _accumulate_bias(self, gyr, t_us):
        for i in range(3):
            self._bias_sum[i] += gyr[i]
            self._rate_min[i] = min(self._rate_min[i], gyr[i])
            self._rate_max[i] = max(self._rate_max[i], gyr[i])
        self._bias_n += 1
        n = self._bias_n
        self.gyro_bias = (self._bias_sum[0] / n, self._bias_sum[1] / n, self._bias_sum[2] / n)
        spread = max(self._rate_max[i] - self._rate_min[i] for i in range(3))
        if spread > self.max_calibration_motion_rad_s:
            self.supervisor.latch(
                "calibration_moved",
                "moved during gyro calibration: rate spread %.3f deg/s exceeds %.3f deg/s; hold the bike "
                "still" % (math.degrees(spread), math.degrees(self.max_calibration_motion_rad_s)))
            self._bias_sum, self._bias_n = [0.0, 0.0, 0.0], 0
            self._rate_min, self._rate_max = [1e9, 1e9, 1e9], [-1e9, -1e9, -1e9]
            self._calibration_ends_us = t_us + self._calibration_us

    def _publish(self, t_us, t_s):
        """One telemetry row to every sink at t_s, counted from the end of the calibration (negative
        before). Fields and units: sbmb.core.telemetry.FIELDS."""
        raw, cal, est, sp, m = self._raw, self._sample, self.estimator, self.setpoint, self.measured
        deg = math.degrees
        row = {  # sim.csv's first columns, in the order docs/simulation.md lists them
            "t_s": t_s, "state": self.supervisor.state,
            "lean_deg": deg(self.lean_rad), "lean_rate_deg_s": deg(self.lean_rate_rad_s),
            "target_deg": deg(sp.lean_rad),
            "wheel_speed_est_rad_s": getattr(self.controller, "wheel_speed_rad_s", 0.0),
            "pwm": self.pwm, "voltage_v": self.voltage_v,
        }
        if self.truth is not None:
            row.update(self.truth())
        timing = self.timing
        row["t_us"] = t_us
        row["lateness_us"] = timing.last_lateness_us if timing is not None else None
        row["step_us"] = timing.last_step_us if timing is not None else None
        row["overruns"] = timing.overruns if timing is not None else None
        self.supervisor.describe(row)
        _put3(row, ("gyr_raw_x_rad_s", "gyr_raw_y_rad_s", "gyr_raw_z_rad_s"), raw.gyr if raw else None)
        _put3(row, ("acc_raw_x_m_s2", "acc_raw_y_m_s2", "acc_raw_z_m_s2"), raw.acc if raw else None)
        _put3(row, ("mag_raw_x_ut", "mag_raw_y_ut", "mag_raw_z_ut"), raw.mag if raw else None)
        calibrated = cal if self.calibration is not None else None  # else the same as raw: not repeated
        _put3(row, ("gyr_x_rad_s", "gyr_y_rad_s", "gyr_z_rad_s"), calibrated.gyr if calibrated else None)
        _put3(row, ("acc_x_m_s2", "acc_y_m_s2", "acc_z_m_s2"), calibrated.acc if calibrated else None)
        _put3(row, ("mag_x_ut", "mag_y_ut", "mag_z_ut"), calibrated.mag if calibrated else None)
        row["wheel_speed_enc_rad_s"] = m.wheel_speed_rad_s if cal is not None else None
        row["speed_m_s"] = m.speed_m_s
        row["acc_lean_deg"] = deg(roll_from_acc(cal.acc)) if cal else None
        q = est.quaternion
        row["qw"], row["qx"], row["qy"], row["qz"] = q[0], q[1], q[2], q[3]
        b, eb = self.gyro_bias, est.gyro_bias
        row["gyro_bias_x_rad_s"] = b[0] + eb[0]
        row["gyro_bias_y_rad_s"] = b[1] + eb[1]
        row["gyro_bias_z_rad_s"] = b[2] + eb[2]
        row["steer_cmd_deg"] = deg(sp.steer_rad)
        row["speed_cmd_m_s"] = sp.speed_m_s
        terms = getattr(self.controller, "TERMS", ())
        values = self.controller.terms if self._stepped and terms else None
        for i in range(len(terms)):
            row[terms[i]] = values[i] if values is not None else None
        drive = self.board.drive_motor
        row["drive_pwm"] = getattr(drive, "pwm", None) if drive is not None else None
        steer = self.steer_cmd_rad if self.steer_cmd_rad is not None else sp.steer_rad
        row["steer_deg"] = deg(steer)
        row["drive_voltage_v"] = self.ride.drive_voltage_v if self.ride is not None else None
        row["param_change"] = CHANGE_SEPARATOR.join(self._changes)
        for sink in self.sinks:
            sink.write(row)


def _due(t_us, at_s):
    """True when t_us [us] is at or after at_s [s] (inf: never, -inf: always)."""
    if not is_finite(at_s):
        return at_s < 0
    return t_us >= int(round(at_s * 1e6))


def _put3(row, names, values):
    if values is None:
        row[names[0]] = row[names[1]] = row[names[2]] = None
    else:
        row[names[0]], row[names[1]], row[names[2]] = values[0], values[1], values[2]
