"""Inertial-frame AHRS: gravity from the low-passed specific force in an almost-inertial frame.

The idea is vqf's (Laidig & Seel 2023); the formulation and code are ours. Three parts:
- Strapdown: q_i, body -> I, integrates the gyro less the bias estimate. I is almost inertial:
  it drifts only as fast as the gyro errors let it.
- Inclination: the specific force turned into I, R_i acc, is low-passed there (second order,
  acc_tau, sbmb.fusion.lowpass). In I a linear acceleration is the second derivative of a bounded
  position and averages out, while the drift of I is slow, so the low-passed force is gravity. The
  tilt correction q_t (I -> E, a rotation about a horizontal axis) is set each sample so that the
  low-passed force points up in E: 6D attitude q6 = q_t q_i, tilt error = low-pass residual only.
- Heading: q9 = q_z(delta) q6. delta follows the field's heading in E (first order, mag_tau; from
  the start the running mean of the undisturbed headings seen, gain 1 / n, until that is below
  mag_tau's gain: mag_init), with magnetic-disturbance rejection: the field's norm and dip in E,
  low-passed over mag_current_tau, must stay within mag_norm_tol / mag_dip_tol of the reference's
  for mag_min_undisturbed; a disturbed field is not fused for at most mag_max_reject_time, then with
  1 / mag_reject_factor of the gain; a steady new field becomes the reference after mag_new_time of
  turning in it. The first field seen is the reference (start away from magnets).
Gyro bias (body, a 3-state Kalman filter, scalar updates):
- in motion: the tilt correction is what the bias error turns I by; with the low-pass's delay
  modelled by low-passing R6 and R6 b alike, z = -c / dt + LP(R6 b) = LP(R6) b_true, for the two
  horizontal rows; the vertical component, unobservable from gravity, is pulled weakly towards 0
  (z = 0, noise / bias_vertical_forgetting);
- at rest (low-passed gyro and accelerometer still for rest_time, deviations below rest_gyr /
  rest_acc): z = LP(gyr) = b_true;
- the variance grows to (0.1 deg/s)^2 over bias_forgetting_time, never beyond bias_sigma_init^2;
  the measurement noise of each kind is set so that a steady stream of it holds the bias sigma at
  bias_sigma_motion / bias_sigma_rest. Innovations and the bias are clipped to bias_clip.
Gyro scale and misalignment (E, 9 entries: the gyro reads (I + E) w + b), learned in motion by a
normalised least-mean-squares step on the same tilt correction (time constant gyro_matrix_tau):
the drift that a wrong scale or axis causes grows with the rate, so it shows in fast turns, where
it is the largest error left (BROAD's fast trials); the gyro is integrated as (I - E)(gyr - b).
Rules for bad samples: sbmb.fusion.samples. MicroPython-safe: floats, tuples, math.
"""

import math

from sbmb.fusion import quaternion as quat
from sbmb.fusion.lowpass import VectorLowPass
from sbmb.fusion.samples import MAX_DT_DEFAULT, acc_ok, dt_ok, finite3, mag_ok
from sbmb.fusion.settings import resolve_settings

_DEG = math.pi / 180.0
_FORGET_SIGMA = 0.1 * _DEG  # rad/s: the bias variance grows to this squared over bias_forgetting_time


class InertialAhrs:
    """9D inertial-frame AHRS (use_mag=False, or InertialAhrs6, for 6D)."""

    SETTINGS = {
        "use_mag": (True, "— fuse the magnetometer (9D); False: 6D, yaw from the gyro alone"),
        "acc_tau": (2.96, "s — low-pass time constant of the specific force in the inertial frame"),
        "mag_tau": (25.5, "s — time constant of the heading correction"),
        "bias_sigma_init": (0.5 * _DEG, "rad/s — gyro-bias uncertainty at start, and its ceiling"),
        "bias_forgetting_time": (100.0, "s — the bias variance grows by (0.1 deg/s)^2 in this time"),
        "bias_clip": (2.0 * _DEG, "rad/s — largest bias estimate and innovation"),
        "bias_sigma_motion": (0.1 * _DEG, "rad/s — bias sigma that estimation in motion holds"),
        "bias_vertical_forgetting": (1e-4, "1 — weight of the vertical row's prior relative to motion"),
        "bias_sigma_rest": (0.03 * _DEG, "rad/s — bias sigma that estimation at rest holds"),
        "rest_time": (1.5, "s — still this long counts as rest"),
        "rest_tau": (0.5, "s — low-pass time constant of the rest detector"),
        "rest_gyr": (2.0 * _DEG, "rad/s — at rest the gyro stays this close to its low-pass"),
        "rest_acc": (0.5, "m/s^2 — ... and the accelerometer this close to its low-pass"),
        "mag_current_tau": (0.05, "s — low-pass of the field's norm and dip before they are compared"),
        "mag_ref_tau": (20.0, "s — time constant of the reference norm/dip tracking"),
        "mag_norm_tol": (0.1, "1 — relative field-norm change treated as a disturbance"),
        "mag_dip_tol": (10.0 * _DEG, "rad — dip-angle change treated as a disturbance"),
        "mag_min_undisturbed": (0.5, "s — within the tolerances this long counts as undisturbed again"),
        "mag_max_reject_time": (60.0, "s — longest full rejection; then 1 / mag_reject_factor of the gain"),
        "mag_reject_factor": (2.0, "1 — gain divisor after mag_max_reject_time; undisturbed time pays the "
                                   "rejection time back this much faster"),
        "mag_init": (True, "— the heading correction starts as the running mean of the headings seen (gain "
                           "1 / n) until that falls below mag_tau's; False: mag_tau's gain from the start"),
        "mag_new_time": (20.0, "s — a steady new field is accepted after this much turning in it"),
        "mag_new_rate": (20.0 * _DEG, "rad/s — ... turning: the rest detector's low-passed rate above it"),
        "gyro_matrix_tau": (10.0, "s — time constant of the gyro scale/misalignment learning (0: off)"),
        "gyro_matrix_rate": (1.0, "rad/s — the learning step is normalised by the regressor energy plus "
                                  "this squared: slow turns teach little"),
        "gyro_matrix_clip": (0.02, "1 — largest learned scale/misalignment entry"),
        "max_dt": (MAX_DT_DEFAULT, "s — a longer step is a gap: restart from acc/mag"),
    }

    def __init__(self, **settings):
        self.settings = resolve_settings(type(self), settings)
        s = self.settings
        self._acc_lp = VectorLowPass(3, s["acc_tau"])
        self._rot_lp = VectorLowPass(9, s["acc_tau"])  # LP(R6), the bias filter's H
        self._rot_bias_lp = VectorLowPass(3, s["acc_tau"])  # LP(R6 b)
        self._rest_gyr_lp = VectorLowPass(3, s["rest_tau"])
        self._rest_acc_lp = VectorLowPass(3, s["rest_tau"])
        self._field_lp = VectorLowPass(2, s["mag_current_tau"])
        self._regressor_lp = VectorLowPass(18, s["acc_tau"])  # LP(R6_xi w_j), LP(R6_yi w_j)
        self._coeff_dt = None
        self.reset()

    def reset(self):
        for lp in (self._acc_lp, self._rot_lp, self._rot_bias_lp, self._rest_gyr_lp, self._rest_acc_lp,
                   self._field_lp, self._regressor_lp):
            lp.reset()
        self.quaternion = (1.0, 0.0, 0.0, 0.0)
        self.roll = self.pitch = self.yaw = 0.0
        self.gyro_bias = (0.0, 0.0, 0.0)
        self.gyro_matrix = [0.0] * 9  # learned error E (row-major): the gyro reads (I + E) w + b
        self._rate = (0.0, 0.0, 0.0)  # rad/s, the last corrected body rate
        self._bias_cov = [self.settings["bias_sigma_init"] ** 2, 0.0, 0.0,
                          0.0, self.settings["bias_sigma_init"] ** 2, 0.0,
                          0.0, 0.0, self.settings["bias_sigma_init"] ** 2]
        self._q_i = (1.0, 0.0, 0.0, 0.0)  # body -> I
        self._q_t = (1.0, 0.0, 0.0, 0.0)  # I -> E (tilt correction)
        self.delta = 0.0  # rad, heading of E9 relative to E
        self._mag_count = -1
        self.at_rest = False
        self._rest_time = 0.0
        self.mag_disturbed = False
        self._mag_ref = None  # (norm [uT], dip [rad])
        self._candidate = None  # (norm, dip, turning time [s])
        self._undisturbed_time = 0.0
        self._reject_time = 0.0
        self._started = False

    def _coefficients(self, dt):
        """Per-dt constants: bias process noise, the three measurement noises, heading and reference gains."""
        if dt == self._coeff_dt:
            return
        s = self.settings
        self._coeff_dt = dt
        v = _FORGET_SIGMA ** 2 * dt / s["bias_forgetting_time"]
        self._bias_v = v
        p_motion, p_rest = s["bias_sigma_motion"] ** 2, s["bias_sigma_rest"] ** 2
        # noise w such that P = P + v, then a unit measurement, is stationary at P = p: w = p^2 / v + p
        self._w_motion = p_motion * p_motion / v + p_motion
        self._w_vertical = self._w_motion / s["bias_vertical_forgetting"]
        self._w_rest = p_rest * p_rest / v + p_rest
        self._k_mag = _gain(s["mag_tau"], dt)
        self._k_ref = _gain(s["mag_ref_tau"], dt)

    def _start(self, acc, mag):
        use_mag = self.settings["use_mag"] and mag_ok(mag)
        self._q_i = quat.from_acc_mag(acc, mag if use_mag else None)
        self._q_t = (1.0, 0.0, 0.0, 0.0)
        self.delta = 0.0
        self._mag_count = 0 if self.settings["mag_init"] else -1  # fused samples so far; -1: warmed up
        if use_mag:
            self._mag_ref = _norm_dip(quat.rotate(self._q_i, mag))
        self._started = True
        self.quaternion = self._q_i

    def update(self, gyr, acc, mag, dt, speed=None):
        """One sample: gyr [rad/s], acc [m/s^2], mag [uT] or None, all body FRD; dt [s]."""
        if not dt_ok(dt) or not finite3(gyr):
            return
        if not self._started or dt > self.settings["max_dt"]:
            if acc_ok(acc):
                for lp in (self._acc_lp, self._rot_lp, self._rot_bias_lp):
                    lp.reset()
                self._start(acc, mag)
                self._publish()
            return
        self._coefficients(dt)
        s = self.settings
        rest_gyr = self._rest_gyr_lp.step(gyr, dt)
        dev = (gyr[0] - rest_gyr[0]) ** 2 + (gyr[1] - rest_gyr[1]) ** 2 + (gyr[2] - rest_gyr[2]) ** 2
        clip = s["bias_clip"]
        if dev >= s["rest_gyr"] ** 2 or max(abs(rest_gyr[0]), abs(rest_gyr[1]), abs(rest_gyr[2])) > clip:
            self._rest_time = 0.0
            self.at_rest = False
        b, e = self.gyro_bias, self.gyro_matrix
        wx, wy, wz = gyr[0] - b[0], gyr[1] - b[1], gyr[2] - b[2]
        w = (wx - e[0] * wx - e[1] * wy - e[2] * wz, wy - e[3] * wx - e[4] * wy - e[5] * wz,
             wz - e[6] * wx - e[7] * wy - e[8] * wz)  # (I - E) (gyr - b): first order in E
        self._rate = w
        self._q_i = quat.integrate_gyro(self._q_i, w[0], w[1], w[2], dt)
        q6 = quat.multiply(self._q_t, self._q_i)
        if acc_ok(acc):
            self._detect_rest(acc, dt)
            q6 = self._tilt_update(acc, dt)
        else:
            self._grow_bias_cov()
        if s["use_mag"] and mag_ok(mag):
            self._heading_update(q6, mag, dt)
        self.quaternion = _apply_heading(q6, self.delta) if s["use_mag"] else q6
        self._publish()

    def _detect_rest(self, acc, dt):
        s = self.settings
        lp = self._rest_acc_lp.step(acc, dt)
        dev = (acc[0] - lp[0]) ** 2 + (acc[1] - lp[1]) ** 2 + (acc[2] - lp[2]) ** 2
        if dev >= s["rest_acc"] ** 2:
            self._rest_time = 0.0
            self.at_rest = False
        else:
            self._rest_time += dt
            if self._rest_time >= s["rest_time"]:
                self.at_rest = True

    def _tilt_update(self, acc, dt):
        """Low-passes R_i acc in I, turns q_t so that it points up (-z, NED), updates the bias; returns q6."""
        f = self._acc_lp.step(quat.rotate(self._q_i, acc), dt)
        vx, vy, vz = quat.rotate(self._q_t, f)
        n = math.sqrt(vx * vx + vy * vy + vz * vz)
        if n > 0.0:
            vx, vy, vz = vx / n, vy / n, vz / n
            # the shortest rotation taking v to (0, 0, -1): axis v x (-z), quaternion (1 + v.(-z), v x (-z))
            if vz < 1.0 - 1e-12:
                corr = quat.normalize((1.0 - vz, -vy, vx, 0.0))
            else:  # upside down: any horizontal axis
                corr = (0.0, 1.0, 0.0, 0.0)
            self._q_t = quat.normalize(quat.multiply(corr, self._q_t))
        q6 = quat.multiply(self._q_t, self._q_i)
        r = quat.to_matrix(q6)
        self._bias_update(r, (vy, -vx), dt)
        if self.settings["gyro_matrix_tau"] > 0.0:
            self._matrix_update(r, (vy, -vx), dt)
        return q6

    def _grow_bias_cov(self):
        p, p0, v = self._bias_cov, self.settings["bias_sigma_init"] ** 2, self._bias_v
        for i in (0, 4, 8):
            if p[i] < p0:
                p[i] += v

    def _bias_update(self, r, corr_xy, dt):
        """Kalman update of the gyro bias from the tilt correction (motion) or the still gyro (rest).
        r: R6 (body -> E); corr_xy: minus the correction rotation [rad] about E's x and y over this step."""
        b = self.gyro_bias
        rb = (r[0] * b[0] + r[1] * b[1] + r[2] * b[2], r[3] * b[0] + r[4] * b[1] + r[5] * b[2],
              r[6] * b[0] + r[7] * b[1] + r[8] * b[2])
        h = self._rot_lp.step(r, dt)
        rb_lp = self._rot_bias_lp.step(rb, dt)
        self._grow_bias_cov()
        b = list(b)
        if self.at_rest:
            g = self._rest_gyr_lp.value
            rows = (((1.0, 0.0, 0.0), g[0], self._w_rest), ((0.0, 1.0, 0.0), g[1], self._w_rest),
                    ((0.0, 0.0, 1.0), g[2], self._w_rest))
        else:
            rows = (((h[0], h[1], h[2]), corr_xy[0] / dt + rb_lp[0], self._w_motion),
                    ((h[3], h[4], h[5]), corr_xy[1] / dt + rb_lp[1], self._w_motion),
                    ((h[6], h[7], h[8]), 0.0, self._w_vertical))
        clip = self.settings["bias_clip"]
        p = self._bias_cov
        for row, z, w in rows:
            hx, hy, hz = row
            e = z - (hx * b[0] + hy * b[1] + hz * b[2])
            e = clip if e > clip else (-clip if e < -clip else e)
            ph = (p[0] * hx + p[1] * hy + p[2] * hz, p[3] * hx + p[4] * hy + p[5] * hz,
                  p[6] * hx + p[7] * hy + p[8] * hz)  # P h (P symmetric)
            sv = hx * ph[0] + hy * ph[1] + hz * ph[2] + w
            k0, k1, k2 = ph[0] / sv, ph[1] / sv, ph[2] / sv
            b[0] += k0 * e
            b[1] += k1 * e
            b[2] += k2 * e
            p = [p[0] - k0 * ph[0], p[1] - k0 * ph[1], p[2] - k0 * ph[2],
                 p[3] - k1 * ph[0], p[4] - k1 * ph[1], p[5] - k1 * ph[2],
                 p[6] - k2 * ph[0], p[7] - k2 * ph[1], p[8] - k2 * ph[2]]
        self._bias_cov = p
        self.gyro_bias = tuple(clip if x > clip else (-clip if x < -clip else x) for x in b)

    def _matrix_update(self, r, corr_xy, dt):
        """Normalised least-mean-squares step of the gyro error matrix E in motion: the tilt correction
        rate is LP(R6 E_res w) + the bias part, so its regressors are LP(R6_ki w_j), k = x, y."""
        w0, w1, w2 = self._rate
        u = self._regressor_lp.step((r[0] * w0, r[0] * w1, r[0] * w2, r[1] * w0, r[1] * w1, r[1] * w2,
                                     r[2] * w0, r[2] * w1, r[2] * w2, r[3] * w0, r[3] * w1, r[3] * w2,
                                     r[4] * w0, r[4] * w1, r[4] * w2, r[5] * w0, r[5] * w1, r[5] * w2), dt)
        if self.at_rest:
            return
        s = self.settings
        energy = s["gyro_matrix_rate"] ** 2
        for x in u:
            energy += x * x
        step = dt / (s["gyro_matrix_tau"] * energy)
        ex, ey = step * corr_xy[0] / dt, step * corr_xy[1] / dt
        e, clip = self.gyro_matrix, s["gyro_matrix_clip"]
        for i in range(9):
            x = e[i] + ex * u[i] + ey * u[9 + i]
            e[i] = clip if x > clip else (-clip if x < -clip else x)

    def _heading_update(self, q6, mag, dt):
        s = self.settings
        m = quat.rotate(q6, mag)
        norm_dip = _norm_dip(m)
        if self._mag_ref is None:
            self._mag_ref = norm_dip
        k = self._k_mag
        if not self._field_is_reference(self._field_lp.step(norm_dip, dt), dt):
            if self._reject_time <= s["mag_max_reject_time"]:
                self._reject_time += dt
                k = 0.0
            else:
                k /= s["mag_reject_factor"]
        else:
            self._reject_time = max(0.0, self._reject_time - s["mag_reject_factor"] * dt)
        if k == self._k_mag and self._mag_count >= 0:  # start: the mean of the headings seen so far
            self._mag_count += 1
            if self._mag_count * k < 1.0:
                k = 1.0 / self._mag_count
            else:
                self._mag_count = -1
        if k > 0.0:  # the field in E9 must point north: heading error -atan2(m_y, m_x) - delta
            error = quat.wrap_angle(-math.atan2(m[1], m[0]) - self.delta)
            self.delta = quat.wrap_angle(self.delta + k * error)

    def _field_is_reference(self, lp, dt):
        """Disturbance detection on the low-passed (norm, dip) lp; updates mag_disturbed, the reference
        and the new-field candidate. True if the field may be fused."""
        s = self.settings
        ref = self._mag_ref
        if _within(lp, ref, s):
            self._undisturbed_time += dt
            if self._undisturbed_time >= s["mag_min_undisturbed"]:
                self.mag_disturbed = False
                k = self._k_ref
                self._mag_ref = (ref[0] + k * (lp[0] - ref[0]), ref[1] + k * (lp[1] - ref[1]))
        else:
            self._undisturbed_time = 0.0
            self.mag_disturbed = True
        cand = self._candidate
        if cand is None or not _within(lp, cand, s):
            self._candidate = (lp[0], lp[1], 0.0)
        else:
            g = self._rest_gyr_lp.value
            turning = g[0] * g[0] + g[1] * g[1] + g[2] * g[2] >= s["mag_new_rate"] ** 2
            k = self._k_ref
            cand = (cand[0] + k * (lp[0] - cand[0]), cand[1] + k * (lp[1] - cand[1]),
                    cand[2] + (dt if turning else 0.0))
            self._candidate = cand
            if self.mag_disturbed and cand[2] >= s["mag_new_time"]:
                self._mag_ref = (cand[0], cand[1])
                self.mag_disturbed = False
                self._undisturbed_time = s["mag_min_undisturbed"]
        return not self.mag_disturbed

    def _publish(self):
        self.roll, self.pitch, self.yaw = quat.to_euler(self.quaternion)


class InertialAhrs6(InertialAhrs):
    """6D inertial-frame AHRS (gyro + accelerometer); yaw from the gyro alone."""

    SETTINGS = dict(InertialAhrs.SETTINGS)
    SETTINGS["use_mag"] = (False, InertialAhrs.SETTINGS["use_mag"][1])


def _gain(tau, dt):
    """Per-step gain of a first-order filter with time constant tau [s] (0: none, k = 0)."""
    return 1.0 - math.exp(-dt / tau) if tau > 0.0 else 0.0


def _norm_dip(m):
    """(norm [uT], dip [rad], positive down) of a field m in a NED-like frame."""
    n = math.sqrt(m[0] * m[0] + m[1] * m[1] + m[2] * m[2])
    return (n, math.asin(max(-1.0, min(1.0, m[2] / n))) if n > 0.0 else 0.0)


def _within(lp, ref, s):
    return abs(lp[0] - ref[0]) < s["mag_norm_tol"] * ref[0] and abs(lp[1] - ref[1]) < s["mag_dip_tol"]


def _apply_heading(q, delta):
    """q_z(delta) q: q turned about the world's vertical by delta [rad]."""
    c, s = math.cos(0.5 * delta), math.sin(0.5 * delta)
    return (c * q[0] - s * q[3], c * q[1] - s * q[2], c * q[2] + s * q[1], c * q[3] + s * q[0])
