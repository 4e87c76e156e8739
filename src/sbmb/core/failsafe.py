"""Failsafe monitors: each watches one link between sensor and motor and names what is wrong
(MicroPython-safe: floats, tuples, math).

A check returns None when all is well, else (code, message). The supervisor (sbmb.core.supervisor)
latches what they report; the codes are stable names (telemetry, `sbmb faults`):

  imu_off        the IMU read failed (the driver raised SensorFault; with its reason, e.g.
                 imu_io, imu_stale, imu_link: imu_<reason>, sbmb.errors)
  imu_nonfinite  a NaN or infinite value in a sample (raw or calibrated)
  imu_saturated  a gyro axis at its configured full scale (or flagged GYR_CLIPPED by the driver, whose
                 own SaturationWatch usually raises first), or
                 the accelerometer clipped `acc_clip_samples` times in a row (a single clip, a knock,
                 only makes the estimator skip that sample)
  imu_stuck      the same sample, every axis bit for bit, `stuck_samples` times in a row (the MPU-9250
                 driver's own FIFO check usually raises first)
  imu_garbage    values no rigid bike on the ground makes: an accelerometer outside 0.75 ... 2 g on
                 average over half the window (a knock lasts far less),
                 or gyro jumps of a quarter of the range between samples, again and again
  imu_slow       fresh samples at less than half the loop rate (fresh: a new time stamp and, when the
                 stuck check is on, new values: a chip read faster than it samples repeats its registers;
                 one unbroken run of repeats is left to imu_stuck)
  imu_delayed    samples older than `max_age_s` (against the freshest seen: no common clock needed)
  imu_calibrated_range  a calibrated sample beyond twice the sensor's range (a bad calibration)
  estimate_nonfinite, output_nonfinite   a NaN or inf after the estimator or out of the controller
  setpoint_invalid  the rider's setpoint not finite, or a target lean beyond the backstop lean
  loop_stall     a period longer than `stall_s`
  wheel_no_load  the reaction wheel near its no-load speed: no torque left
  battery_low    the supply below its cut-off for `battery_cutoff_s`
  fell           the state left the capture region (or the backstop lean)
"""

import math

from sbmb import checks
from sbmb.core.finite import all_finite
from sbmb.core.messages import ACC_CLIPPED, GYR_CLIPPED, STALE
from sbmb.errors import ConfigError

G_M_S2 = 9.80665


class ImuMonitor:
    """Health of the raw samples. `gyro_range_rad_s`, `accel_range_m_s2`: the configured full scales;
    `loop_period_s`: the period at which read() is called."""

    def __init__(self, gyro_range_rad_s, accel_range_m_s2, loop_period_s, stuck_samples=10, max_age_s=0.05,
                 window_s=0.5, saturation_fraction=0.98, acc_clip_samples=5):
        self.gyro_sat = saturation_fraction * gyro_range_rad_s
        self.acc_sat = saturation_fraction * accel_range_m_s2
        self.gyro_jump = 0.25 * gyro_range_rad_s
        self.period_s = loop_period_s
        self.stuck_samples = stuck_samples
        self.max_age_us = int(round(max_age_s * 1e6))
        self.acc_clip_samples = acc_clip_samples
        self.window = max(2, int(round(window_s / loop_period_s)))
        self.reset()

    def reset(self):
        # the last sample's gyr, acc; whether there was one
        self._last = [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, False]
        self._same = 0
        self._last_t_us = None
        self._fresh = []  # 1 for a fresh sample, 0 for a repeated time stamp, last `window` reads
        self._offset_us = None  # smallest (receive time - sample time) seen [us]
        self._norms = []
        self._jumps = []
        self._last_gyr = None
        self._acc_clipped = 0

    def check(self, now_us, sample):
        """`now_us`: the board's clock [us] when the sample was read."""
        gyr, acc, mag = sample.gyr, sample.acc, sample.mag
        if (not (all_finite(gyr) and all_finite(acc) and sample.t_us is not None)
            or (mag is not None and not all_finite(mag))):
            return ("imu_nonfinite", "IMU sample holds a non-finite value: gyr %r, acc %r, mag %r"
                    % (gyr, acc, mag))
        flags = sample.flags
        clipped = flags & ACC_CLIPPED
        for i in range(3):
            if abs(gyr[i]) >= self.gyro_sat or flags & GYR_CLIPPED:
                return ("imu_saturated", "gyro axis %s at %.0f deg/s: saturated (range +-%.0f deg/s)"
                        % ("xyz"[i], math.degrees(gyr[i]), math.degrees(self.gyro_sat / 0.98)))
            if abs(acc[i]) >= self.acc_sat:
                clipped = i + 1
        self._acc_clipped = self._acc_clipped + 1 if clipped else 0
        if self._acc_clipped >= self.acc_clip_samples:
            i = max(range(3), key=lambda k: abs(acc[k]))
            return ("imu_saturated",
                    "accelerometer axis %s at %.1f g: saturated %d samples in a row (range +-%.0f g)"
                    % ("xyz"[i], acc[i] / G_M_S2, self._acc_clipped, self.acc_sat / 0.98 / G_M_S2))
        run_before = self._same
        stuck = self._stuck(gyr, acc)
        repeats = self._same if self.stuck_samples else 0
        if self.stuck_samples and not repeats and run_before >= self.stuck_samples:
            self._fresh = []  # a stuck run ended: its repeats were imu_stuck's, not a slow chip's
        return stuck or self._timing(now_us, sample.t_us, flags & STALE, repeats) or self._garbage(gyr, acc)

    def _stuck(self, gyr, acc):
        last = self._last  # compared and kept value by value: no tuple per sample
        same = last[6] and gyr[0] == last[0] and gyr[1] == last[1] and gyr[2] == last[2] \
            and acc[0] == last[3] and acc[1] == last[4] and acc[2] == last[5]
        self._same = self._same + 1 if same else 0
        last[0], last[1], last[2], last[3], last[4], last[5] = gyr[0], gyr[1], gyr[2], acc[0], acc[1], acc[2]
        last[6] = True
        if self.stuck_samples and self._same >= self.stuck_samples:
            return ("imu_stuck", "IMU gives the same sample %d times in a row: stuck" % (self._same + 1))
        return None

    def _timing(self, now_us, t_us, stale, repeats=0):
        """`repeats`: this sample repeats the values of the last `repeats` ones (not fresh either)."""
        fresh = 0 if stale or repeats else 1 if self._last_t_us is None or t_us != self._last_t_us else 0
        self._last_t_us = t_us
        _push(self._fresh, fresh, self.window)
        if len(self._fresh) == self.window:
            rate = sum(self._fresh) / (self.window * self.period_s)
            # one unbroken run of repeats is the stuck check's to name
            if rate < 0.5 / self.period_s and self.window - sum(self._fresh) > repeats:
                return ("imu_slow", "IMU gives %.0f fresh samples per second, the loop needs %.0f"
                        % (rate, 1.0 / self.period_s))
        if fresh:
            lag = now_us - t_us
            if self._offset_us is None or lag < self._offset_us:
                self._offset_us = lag
            age = lag - self._offset_us
            if age > self.max_age_us:
                return ("imu_delayed", "IMU samples arrive %.0f ms late (limit %.0f ms)"
                        % (age / 1e3, self.max_age_us / 1e3))
        return None

    def _garbage(self, gyr, acc):
        norm = math.sqrt(acc[0] * acc[0] + acc[1] * acc[1] + acc[2] * acc[2])
        short = max(2, self.window // 2)
        _push(self._norms, norm, short)
        if len(self._norms) == short:
            mean = sum(self._norms) / short
            if not 0.75 * G_M_S2 <= mean <= 2.0 * G_M_S2:
                return ("imu_garbage", "accelerometer reads %.2f g on average over %.2f s, not gravity"
                        % (mean / G_M_S2, short * self.period_s))
        last = self._last_gyr
        jump = 0
        if last is not None:
            for i in range(3):
                if abs(gyr[i] - last[i]) > self.gyro_jump:
                    jump = 1
        self._last_gyr = gyr
        _push(self._jumps, jump, 10)
        if sum(self._jumps) >= 3:
            return ("imu_garbage", "gyro jumps by more than %.0f deg/s between samples, 3 times in 10 samples"
                    % math.degrees(self.gyro_jump))
        return None


def _push(window, value, size):
    window.append(value)
    if len(window) > size:
        window.pop(0)


class CaptureRegion:
    """The states from which full voltage can still stop a fall, designed offline
    (sbmb.control.capture_design.capture_table) and evaluated here by bilinear interpolation.

    The table holds, for a lean >= 0, the largest lean [rad] full voltage recovers at each lean rate
    [rad/s] (positive: falling further) and wheel speed [rad/s] (positive: the direction the recovering
    voltage spins it); a negative lean is the mirror image. Outside the table's rates and speeds the
    nearest edge holds."""

    def __init__(self, table, margin_rad=0.0):
        self.rates = table["lean_rate_rad_s"]
        self.wheels = table["wheel_speed_rad_s"]
        self.limits = table["lean_max_rad"]
        self.margin_rad = margin_rad

    def lean_limit_rad(self, lean_rad, rate_rad_s, wheel_rad_s):
        """The largest |lean| [rad] still captured at this rate and wheel speed (margin included)."""
        s = -1.0 if lean_rad < 0.0 or (lean_rad == 0.0 and rate_rad_s < 0.0) else 1.0
        i, fi = _cell(self.rates, s * rate_rad_s)
        j, fj = _cell(self.wheels, s * wheel_rad_s)
        t = self.limits
        low = t[i][j] + fj * (t[i][j + 1] - t[i][j])
        high = t[i + 1][j] + fj * (t[i + 1][j + 1] - t[i + 1][j])
        return low + fi * (high - low) + self.margin_rad

    def check(self, lean_rad, rate_rad_s, wheel_rad_s):
        limit = self.lean_limit_rad(lean_rad, rate_rad_s, wheel_rad_s)
        if abs(lean_rad) > limit:
            return ("fell",
                    "fell: lean %.1f deg at %.0f deg/s, wheel %.0f rad/s is outside the capture region "
                    "(limit %.1f deg at this rate and wheel speed)"
                    % (math.degrees(lean_rad), math.degrees(rate_rad_s), wheel_rad_s, math.degrees(limit)))
        return None


def _cell(grid, x):
    """(index i, fraction) with grid[i] <= x <= grid[i + 1], clamped to the grid's ends."""
    n = len(grid) - 1
    if x <= grid[0]:
        return 0, 0.0
    if x >= grid[n]:
        return n - 1, 1.0
    lo, hi = 0, n
    while hi - lo > 1:
        mid = (lo + hi) // 2
        if grid[mid] <= x:
            lo = mid
        else:
            hi = mid
    return lo, (x - grid[lo]) / (grid[lo + 1] - grid[lo])


def check_capture_table(table, where):
    """Raises ConfigError naming `where` unless table is a capture table: axes of finite numbers that
    increase strictly, one row of leans in 0 ... pi/2 rad per lean rate (sbmb.checks)."""
    if not isinstance(table, dict):
        raise ConfigError("%s: expected an object, got %r" % (where, table))
    for key in ("lean_rate_rad_s", "wheel_speed_rad_s", "lean_max_rad"):
        if key not in table:
            raise ConfigError("%s: missing %r" % (where, key))
    rates = _capture_axis(table["lean_rate_rad_s"], where + ".lean_rate_rad_s")
    wheels = _capture_axis(table["wheel_speed_rad_s"], where + ".wheel_speed_rad_s")
    limits = checks.matrix(table["lean_max_rad"], len(rates), len(wheels), where + ".lean_max_rad")
    for k in range(len(rates)):
        for j in range(len(wheels)):
            checks.number(limits[k][j], "%s.lean_max_rad[%d][%d]" % (where, k, j), 0.0, math.pi / 2)


def _capture_axis(axis, where):
    if not isinstance(axis, list) or len(axis) < 2:
        raise ConfigError("%s: expected a list of at least 2 numbers, got %r" % (where, axis))
    values = checks.numbers(axis, len(axis), where)
    for k in range(len(values) - 1):
        if not values[k] < values[k + 1]:
            raise ConfigError("%s: must increase strictly" % where)
    return values
