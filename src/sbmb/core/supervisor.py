"""Safety supervisor: explicit arming after pre-arm checks, faults that latch until an explicit reset,
failsafe reactions, and every state change with its reason (MicroPython-safe).

States: calibrating -> disarmed <-> armed; any fault -> fault (latched) -> reset -> disarmed; stopped
(the run ended: duration, signal) is final. The motor runs only while armed.

- An arm succeeds when every pre-arm check passes: calibrated, no latched fault, IMU healthy for
  `healthy_s`, the estimator and the accelerometer's own tilt agree within `arm_agree_deg`, upright
  (|lean - target| <= `arm_max_lean_deg`; a run's arming policy may leave this to a simulated test
  stand, sbmb.core.arming) and still (|rate| <= `arm_max_rate_deg_s` for `arm_still_s`), the board's
  link up, the battery above `battery_min_v`, no loop overrun for `healthy_s`.
- A disarm turns the motor off. A reset clears a latched fault once its cause is gone (the same checks
  as arming, except still and agreeing), the bike upright; it never arms.
  Each answers "" when done, else why it was refused (the live view shows it).
- Failsafes that keep balancing (`set_failsafe`): "rc_link_lost" turns the drive off and the bars
  straight (`drive_allowed`, `steer_straight`) and clears when the link is back.

The balancing loop (sbmb.core.balance) uses only LOOP_INTERFACE, each period in this order:
`begin_period`, `imu_failed` or `check_sample`, `check_calibrated`, `calibration_done`, `check_values`,
`needs_fresh_estimate`, `serve` (the period's requests), `update`, `check_setpoint`, `check_output`,
`check_step`, `set_failsafe`, `describe`; `latch` (the gyro calibration moved), `stop`; it reads
`state`, `calibrated`, `motor_enabled` and `armed_at_us`. Time is integer microseconds from the release (t_us,
dt_us: negative while calibrating); seconds are derived for messages only, so that a single-precision float
(the Pico's) never holds a time.

Every change goes to Python `logging` (logger "sbmb.supervisor"; absent under MicroPython) and to the
`events` list (t_us, state, message) that the telemetry row reads.
"""

import math

from sbmb.core.arming import ARM, DISARM, RIDER
from sbmb.core.failsafe import ImuMonitor, G_M_S2
from sbmb.core.finite import all_finite, is_finite

try:
    import logging

    _LOG = logging.getLogger("sbmb.supervisor")
except ImportError:  # MicroPython without micropython-lib's logging
    _LOG = None

CALIBRATING = "calibrating"
DISARMED = "disarmed"
ARMED = "armed"
FAULT = "fault"
STOPPED = "stopped"

LOOP_INTERFACE = ("begin_period", "imu_failed", "check_sample", "check_calibrated", "calibration_done",
                  "check_values", "needs_fresh_estimate", "serve", "update", "check_setpoint", "check_output",
                  "check_step", "set_failsafe", "describe", "latch", "stop", "state", "calibrated",
                  "motor_enabled", "armed_at_us")

# name -> (default, range, "unit - meaning"); range (lo, hi) is lo <= v <= hi, (lo, hi, "open") lo < v <= hi.
# The [supervisor] section of the bike configuration sets them (sbmb.params checks them by this table).
SETTINGS = {
    "arm_max_lean_deg": (3.0, (0.0, 45.0, "open"), "deg - arm and reset only this close to the target lean"),
    "arm_max_rate_deg_s": (5.0, (0.0, 90.0, "open"), "deg/s - still: lean rate below this ..."),
    "arm_still_s": (0.5, (0.0, 10.0), "s - ... for this long"),
    "arm_agree_deg": (5.0, (0.0, 45.0, "open"),
                      "deg - estimator and accelerometer tilt agree within this to arm"),
    "fall_lean_deg": (25.0, (0.0, 90.0, "open"),
                      "deg - backstop: motor off beyond this lean whatever the capture region says"),
    "capture_margin_deg": (1.5, (0.0, 45.0),
                           "deg - cut-off this far outside the capture region (estimate errors)"),
    "capture_max_speed_m_s": (0.2, (0.0, 100.0),
                              "m/s - the capture cut-off applies up to this forward speed (standing)"),
    "healthy_s": (1.0, (0.0, 10.0),
                  "s - IMU and loop timing without a problem this long before arming or a reset"),
    "stall_s": (0.2, (0.0, 5.0, "open"),
                "s - a loop period longer than this is a fault (the output watchdog's deadline)"),
    "imu_stuck_samples": (30, (0, 10000),
                          "samples - identical samples in a row that make a stuck IMU (0: off, for a "
                          "noise-free IMU)"),
    "imu_max_age_s": (0.05, (0.0, 5.0, "open"), "s - samples older than this are late"),
    "wheel_max_fraction": (0.9, (0.0, 1.0, "open"),
                           "1 - wheel speed beyond this fraction of the no-load speed is a fault"),
    "battery_min_v": (5.4, (0.0, 100.0),
                      "V - arming needs at least this supply voltage (boards that measure it)"),
    "battery_cutoff_v": (4.8, (0.0, 100.0), "V - supply below this ..."),
    "battery_cutoff_s": (1.0, (0.0, 60.0), "s - ... for this long is a fault"),
}


def settings_refusal(s, prefix=""):
    """Why the settings `s` (every SETTINGS name) cannot work together, or ""; `prefix` goes before each
    name in the answer (the configuration's "supervisor.")."""
    if not s["arm_max_lean_deg"] < s["fall_lean_deg"]:
        return ("%sarm_max_lean_deg = %r must be below %sfall_lean_deg = %r (arming where the motor is cut)"
                % (prefix, s["arm_max_lean_deg"], prefix, s["fall_lean_deg"]))
    if not s["battery_cutoff_v"] <= s["battery_min_v"]:
        return "%sbattery_cutoff_v = %r must not exceed %sbattery_min_v = %r" % (
            prefix, s["battery_cutoff_v"], prefix, s["battery_min_v"])
    return ""

# Faults that latch whatever the state (every imu_* code too); the others (fell, wheel_no_load,
# output_nonfinite) only happen while armed.
_LATCH_WHILE_DISARMED = ("estimate_nonfinite", "loop_stall", "battery_low", "link_down", "calibration_moved")


def supervisor_settings(params):
    """The supervisor's settings from a configuration's [supervisor] section (None: the default)."""
    section = getattr(params, "supervisor", None)
    values = {}
    for name in SETTINGS:
        value = getattr(section, name, None) if section is not None else None
        values[name] = SETTINGS[name][0] if value is None else value
    return values


def _us(seconds):
    return int(round(seconds * 1e6))


class Supervisor:
    """`loop_period_s`: the balancing period; `gyro_range_dps`, `accel_range_g`: the IMU's full scales;
    `wheel_no_load_rad_s`: the wheel's no-load speed at full voltage (None: not checked); `capture`: a
    sbmb.core.failsafe.CaptureRegion (None: the backstop lean alone); `arming`: the run's
    sbmb.core.arming.ArmingPolicy; settings: SETTINGS names."""

    def __init__(self, *, loop_period_s=0.01, gyro_range_dps=500, accel_range_g=4, wheel_no_load_rad_s=None,
                 capture=None, arming=RIDER, **settings):
        s = {}
        for name in SETTINGS:
            s[name] = settings.pop(name, SETTINGS[name][0])
        if settings:
            raise ValueError("unknown supervisor settings: %s" % ", ".join(sorted(settings)))
        refusal = settings_refusal(s)
        if refusal:
            raise ValueError(refusal)
        self.settings = s
        self.arming = arming
        rad = math.radians
        self.arm_max_lean_rad = rad(s["arm_max_lean_deg"])
        self.arm_max_rate_rad_s = rad(s["arm_max_rate_deg_s"])
        self.arm_agree_rad = rad(s["arm_agree_deg"])
        self.fall_lean_rad = rad(s["fall_lean_deg"])
        self.period_s = loop_period_s
        us = _us
        self._stall_us, self._overrun_us = us(s["stall_s"]), us(1.5 * loop_period_s)
        self._healthy_us, self._still_us = us(s["healthy_s"]), us(s["arm_still_s"])
        self._battery_cutoff_us = us(s["battery_cutoff_s"])
        self.wheel_limit_rad_s = ((s["wheel_max_fraction"] * wheel_no_load_rad_s) if wheel_no_load_rad_s
                                  else None)
        self.capture = capture
        if capture is not None:
            capture.margin_rad = rad(s["capture_margin_deg"])
        self.imu = ImuMonitor(rad(gyro_range_dps), accel_range_g * G_M_S2, loop_period_s,
                              s["imu_stuck_samples"], s["imu_max_age_s"])
        self._calibrated_gyr_max = 2.0 * (self.imu.gyro_sat / 0.98)  # twice the ranges (check_calibrated)
        self._calibrated_acc_max = 2.0 * (self.imu.acc_sat / 0.98)
        self.state = CALIBRATING
        self.calibrated = False
        self.fault = ""  # the latched fault's message; "" when none
        self.fault_code = ""
        self.reason = ""  # why the run ended (stopped) or the latched fault
        self.armed_at_us = None
        self.failsafes = {}  # active reactions that keep balancing: name -> message
        self.events = []  # (t_us, state, message), newest last; the caller may clear it
        self.t_us = 0
        self._problem = {}  # code -> message of the conditions present this period
        self._last_problem_us = None  # time of the last IMU or timing problem
        self._still_since_us = None
        self._low_battery_since_us = None
        self.lean_rad = 0.0
        self.target_rad = 0.0
        self.acc_lean_rad = None
        self.battery_v = None
        self.link_ok = None

    # --- what the loop tells it, once per period, in this order ---
    @property
    def armed_at_s(self):
        """When it last armed [s from the release], or None."""
        return None if self.armed_at_us is None else self.armed_at_us * 1e-6

    @property
    def t_s(self):
        """The period's time [s from the release], for messages."""
        return self.t_us * 1e-6

    def begin_period(self, t_us, dt_us):
        """A new period at t_us, dt_us after the last [us]: a stall beyond stall_s is a fault."""
        self.t_us = t_us
        if self._problem:
            self._problem.clear()  # the same dict each period: no new one to allocate
        if dt_us > self._stall_us:
            self._report("loop_stall", "loop stalled: %.0f ms between periods (limit %.0f ms)"
                         % (dt_us / 1e3, self.settings["stall_s"] * 1e3))
        elif dt_us > self._overrun_us:
            self._last_problem_us = t_us  # an overrun: timing not healthy for arming

    def imu_failed(self, message, reason="other"):
        """The IMU read raised SensorFault: `reason` (sbmb.errors: saturated, stuck, io...) names the
        fault code, imu_<reason> (imu_off for other)."""
        self._report("imu_off" if reason == "other" else "imu_" + reason, "sensor fault: %s" % message)

    def check_sample(self, sample, read_us):
        """True when the raw sample can be used (finite); reports what is wrong otherwise. `read_us`: the
        board's clock [us] when it was read (its age is measured against the sample's own time stamp)."""
        problem = self.imu.check(read_us, sample)
        if problem is not None:
            self._report(problem[0], problem[1])
            return problem[0] != "imu_nonfinite"
        return True

    def check_calibrated(self, sample):
        """True when the calibrated sample is finite and within twice the IMU's ranges (a calibration
        cannot make more of a reading than that); reports imu_nonfinite or imu_calibrated_range."""
        gyr, acc = sample.gyr, sample.acc
        if not (all_finite(gyr) and all_finite(acc)):  # the concatenation only to report: none per step
            return self.check_values("imu_nonfinite", "calibrated IMU sample", gyr + acc)
        g2, a2 = self._calibrated_gyr_max, self._calibrated_acc_max
        for i in range(3):
            if abs(gyr[i]) > g2 or abs(acc[i]) > a2:
                self._report("imu_calibrated_range",
                             "calibrated IMU sample beyond twice the sensor's range: gyr %r, "
                             "acc %r (check the calibration file)" % (sample.gyr, sample.acc))
                return False
        return True

    def check_setpoint(self, sp):
        """True when the setpoint (sbmb.core.messages.Setpoint) is finite and its target lean within the
        backstop lean; reports setpoint_invalid otherwise."""
        if not (is_finite(sp.lean_rad) and is_finite(sp.steer_rad) and is_finite(sp.speed_m_s)):
            values = (sp.lean_rad, sp.steer_rad, sp.speed_m_s)  # only to report: no tuple per period
            return self.check_values("setpoint_invalid", "setpoint (lean, steer, speed)", values)
        if abs(sp.lean_rad) > self.fall_lean_rad:
            self._report("setpoint_invalid", "target lean %.1f deg beyond the %.1f deg limit"
                         % (math.degrees(sp.lean_rad), math.degrees(self.fall_lean_rad)))
            return False
        return True

    def check_values(self, code, what, values):
        """True when every value is finite; else reports `code` naming `what`."""
        for v in values:
            if not is_finite(v):
                self._report(code, "%s is not finite: %r" % (what, tuple(values)))
                return False
        return True

    def check_step(self, took_us):
        """A step that took longer than stall_s (on the board's clock) is a loop_stall fault."""
        if took_us > self._stall_us:
            self.latch("loop_stall", "loop stalled: the step took %.0f ms (limit %.0f ms)"
                       % (took_us / 1e3, self.settings["stall_s"] * 1e3))

    def needs_fresh_estimate(self, rate_rad_s, lean_rad, acc_lean_rad):
        """True when the motor is off, the frame still and the estimate far from the accelerometer's tilt
        (a fall, a pick-up): the estimator should start again from the accelerometer."""
        return (acc_lean_rad is not None and self.state != ARMED
                and abs(rate_rad_s) <= self.arm_max_rate_rad_s
                and abs(acc_lean_rad - lean_rad) > self.arm_agree_rad)

    def calibration_done(self):
        if not self.calibrated:
            self.calibrated = True
            if self.state == CALIBRATING:
                self._set(DISARMED, "calibrated: disarmed, waiting to be armed")

    def update(self, t_us, lean_rad, lean_rate_rad_s, wheel_speed_rad_s=None, target_rad=0.0,
               acc_lean_rad=None, battery_v=None, link_ok=None, speed_m_s=None):
        """The period's state; returns True while the motor may run. The capture region is the standing
        bike's (the reaction wheel alone): a bike moving faster than `capture_max_speed_m_s` also
        balances by steering and leans into its turns, so then only the backstop lean applies."""
        self.lean_rad, self.target_rad, self.acc_lean_rad = lean_rad, target_rad, acc_lean_rad
        self.battery_v, self.link_ok = battery_v, link_ok
        s = self.settings
        if abs(lean_rate_rad_s) <= self.arm_max_rate_rad_s:
            if self._still_since_us is None:
                self._still_since_us = t_us
        else:
            self._still_since_us = None
        if link_ok is False:
            self._report("link_down", "the board's link is down")
        if battery_v is not None and battery_v < s["battery_cutoff_v"]:
            if self._low_battery_since_us is None:
                self._low_battery_since_us = t_us
            if t_us - self._low_battery_since_us >= self._battery_cutoff_us:
                self._report("battery_low", "battery at %.2f V, below %.2f V for %.1f s"
                             % (battery_v, s["battery_cutoff_v"], s["battery_cutoff_s"]))
        else:
            self._low_battery_since_us = None
        if self.state == ARMED:
            wheel = wheel_speed_rad_s if wheel_speed_rad_s is not None else 0.0
            if self.wheel_limit_rad_s is not None and abs(wheel) >= self.wheel_limit_rad_s:
                self._report("wheel_no_load",
                             "wheel at %.0f rad/s, %.0f %% of its no-load speed: no torque left"
                             % (wheel, 100.0 * abs(wheel) * s["wheel_max_fraction"] / self.wheel_limit_rad_s))
            elif abs(lean_rad) > self.fall_lean_rad:
                self._report("fell", "fell: lean %.1f deg beyond the %.1f deg limit at t = %.2f s"
                             % (math.degrees(lean_rad), math.degrees(self.fall_lean_rad), t_us * 1e-6))
            elif (self.capture is not None
                  and (speed_m_s is None or abs(speed_m_s) <= s["capture_max_speed_m_s"])):
                problem = self.capture.check(lean_rad, lean_rate_rad_s, wheel)
                if problem is not None:
                    self._report(problem[0], "%s at t = %.2f s" % (problem[1], t_us * 1e-6))
        return self.state == ARMED

    def check_output(self, voltage_v, steer_rad=None):
        """(voltage, steer) of the controller if finite, else (0, None) with an output_nonfinite fault."""
        if is_finite(voltage_v) and (steer_rad is None or is_finite(steer_rad)):
            return voltage_v, steer_rad
        self._report("output_nonfinite", "controller output is not finite: %r V, steer %r rad"
                     % (voltage_v, steer_rad))
        return 0.0, None

    # --- requests (sbmb.core.arming), served in the loop's thread ---
    def serve(self, request):
        """Does what the request (sbmb.core.arming.Request) asks; "" when done, else why not."""
        if request.action == ARM:
            return self.request_arm(request.by)
        if request.action == DISARM:
            return self.request_disarm(request.by)
        return self.request_reset()

    def request_arm(self, by="request"):
        if self.state == ARMED:
            return ""
        refusal = self._arm_refusal()
        if refusal:
            self._note("arm refused (%s): %s" % (by, refusal))
            return "arm refused: " + refusal
        self.armed_at_us = self.t_us
        self._set(ARMED, "armed by %s" % by)
        return ""

    def request_disarm(self, reason="request"):
        if self.state != ARMED:
            return "not armed (%s)" % self.state
        self._set(DISARMED, "disarmed: %s" % reason)
        return ""

    def request_reset(self):
        if self.state != FAULT:
            return "no fault to reset (%s)" % self.state
        refusal = self._reset_refusal()
        if refusal:
            self._note("reset refused: %s" % refusal)
            return "reset refused: " + refusal
        cleared = self.fault
        self.fault = self.fault_code = self.reason = ""
        self._set(DISARMED if self.calibrated else CALIBRATING, "fault reset (was: %s)" % cleared)
        return ""

    def set_failsafe(self, name, active, message=""):
        """A reaction that keeps balancing (e.g. "rc_link_lost"): on while active."""
        if active and name not in self.failsafes:
            self.failsafes[name] = message or name
            self._note("failsafe %s: %s" % (name, message or name), warning=True)
        elif not active and name in self.failsafes:
            del self.failsafes[name]
            self._note("failsafe %s cleared" % name)

    def stop(self, reason):
        """Ends the run for good (duration reached, signal); a latched fault stays the reason."""
        if self.state != STOPPED:
            if not self.reason:
                self.reason = reason
            self._set(STOPPED, reason)

    def latch(self, code, message):
        """Latches a fault found outside the period's checks (the gyro calibration moved, a stall)."""
        self._report(code, message)

    def describe(self, row):
        """The telemetry row's supervisor fields: fault, fault_code, failsafe and this period's event."""
        row["fault"] = self.fault
        row["fault_code"] = self.fault_code
        row["failsafe"] = " ".join(sorted(self.failsafes))
        events = self.events
        row["event"] = events[-1][2] if events and events[-1][0] == self.t_us else ""

    # --- what the outputs may do ---
    @property
    def motor_enabled(self):
        return self.state == ARMED

    @property
    def drive_allowed(self):
        """The drive motor may follow the rider: armed and no failsafe forbids it."""
        return self.state == ARMED and "rc_link_lost" not in self.failsafes

    @property
    def steer_straight(self):
        """The bars go straight (no rider's steer): not armed, or a failsafe says so."""
        return not self.drive_allowed

    def problems(self):
        """{code: message} of the conditions found this period."""
        return self._problem

    # --- inside ---
    def _report(self, code, message):
        self._problem[code] = message
        if code.startswith("imu_") or code == "loop_stall":
            self._last_problem_us = self.t_us
        if self.state == STOPPED or self.fault:
            return
        if self.state == ARMED or code.startswith("imu_") or code in _LATCH_WHILE_DISARMED:
            self.fault, self.fault_code, self.reason = message, code, message
            self._set(FAULT, "fault (%s): %s" % (code, message), warning=True)

    def _healthy_refusal(self):
        if self._problem:
            code = sorted(self._problem)[0]
            return "%s: %s" % (code, self._problem[code])
        if self.link_ok is False:  # what is wrong now before what was wrong a moment ago
            return "the board's link is down"
        last = self._last_problem_us
        if last is not None and self.t_us - last < self._healthy_us:
            return "IMU or loop timing had a problem %.2f s ago; needs %.1f s without" % (
                (self.t_us - last) * 1e-6, self.settings["healthy_s"])
        if self.battery_v is not None and self.battery_v < self.settings["battery_min_v"]:
            return "battery at %.2f V, needs %.2f V" % (self.battery_v, self.settings["battery_min_v"])
        return ""

    def _upright_refusal(self):
        off = self.lean_rad - self.target_rad
        if abs(off) > self.arm_max_lean_rad:
            return "not upright: lean %.1f deg, needs within %.1f deg" % (
                math.degrees(self.lean_rad), math.degrees(self.arm_max_lean_rad))
        return ""

    def _arm_refusal(self):
        if self.state == STOPPED:
            return "the run has ended"
        if self.state == FAULT:
            return "fault latched (%s): %s; reset first" % (self.fault_code, self.fault)
        if not self.calibrated:
            return "still calibrating the gyro"
        refusal = self._healthy_refusal()
        if refusal:
            return refusal
        if self.acc_lean_rad is not None and abs(self.acc_lean_rad - self.lean_rad) > self.arm_agree_rad:
            return "estimates disagree: lean %.1f deg, accelerometer %.1f deg" % (
                math.degrees(self.lean_rad), math.degrees(self.acc_lean_rad))
        if self.arming.upright:
            refusal = self._upright_refusal()
            if refusal:
                return refusal
        still = self._still_since_us
        if still is None or self.t_us - still < self._still_us:
            return "not still: needs |lean rate| <= %.1f deg/s for %.1f s" % (
                math.degrees(self.arm_max_rate_rad_s), self.settings["arm_still_s"])
        return ""

    def _reset_refusal(self):
        return self._healthy_refusal() or self._upright_refusal()

    def _set(self, state, message, warning=False):
        self.state = state
        self._note(message, warning)

    def _note(self, message, warning=False):
        self.events.append((self.t_us, self.state, message))
        if len(self.events) > 100:
            self.events.pop(0)
        if _LOG is not None:
            (_LOG.warning if warning else _LOG.info)("t = %.2f s: %s", self.t_s, message)

