"""Quaternion AHRS: error-state Kalman filter with gyro-bias states, 6D (acc) or 9D (acc + mag).

The reference model is MATLAB's ahrsfilter (the thesis's 3-D Kalman filter), which has 12 error
states. So has this one, all in the world frame NED except the bias:
    dtheta (3) attitude error, rad:   R_true = (I + [dtheta]x) R_est
    db     (3) gyro bias error, rad/s (body)
    a      (3) linear acceleration, m/s^2 (first-order Gauss-Markov: std lin_acc_std, time lin_acc_tau)
    d      (3) magnetic disturbance, uT (Gauss-Markov: std mag_dist_std, time mag_dist_tau)
The attitude and bias errors share a full 6x6 covariance; the cross-covariances between them and the
two disturbance processes are neglected (each disturbance keeps its own per-axis variance), so the
disturbances act as adaptive, coloured measurement noise and the update costs O(6^2), not O(12^2).

Predict:  q <- q * exp((w - b) dt);   dtheta <- dtheta - R db dt  (F = [[I, -R dt], [0, I]]).
Gravity:  z = LP(R acc) - (0, 0, -g) = (g dtheta_y + a_x, -g dtheta_x + a_y, a_z) + noise, fused as
          scalar updates (x, y) — each H has a single attitude entry, so the updates are cheap.
          LP: a first-order low-pass (acc_lowpass_tau) of the specific force in the estimated world
          frame, turned along with every correction; linear accelerations average out there.
          Linear-acceleration rejection: the LP, the linear-acceleration state (it takes its share of
          each innovation), an innovation beyond `gate` sigmas down-weighted to the gate (a knock
          moves the estimate a little, not a lot) and, if acc_reject > 0, noise growing with
          (|acc| - g)^2 (the bike filter uses that against motor vibration).
Heading:  only about the vertical: the field in the world frame, less the disturbance estimate,
          must point north: z = B_h * atan2(m_y, m_x) = -B_h dtheta_z + d_y + noise.
          Magnetic-disturbance rejection (as vqf does it, Laidig & Seel 2023): the field's norm and
          dip, low-passed, must stay within mag_norm_tol / mag_dip_tol of the reference's for
          mag_min_undisturbed to count as undisturbed; a disturbed field is rejected (gyro only) for
          at most mag_max_reject_time, then fused with more noise (mag_reject_factor); a new field is
          accepted only after mag_new_time of turning in it (a magnet on the sensor changes as the
          sensor turns, a homogeneous new field does not).
Rest:     when the low-passed rate (bias removed) and the accelerometer stay still for rest_time, the
          low-passed gyro measures the bias directly (z = w_lp - b = db + noise), as vqf does.
          "Still" includes gravity: the low-passed accelerometer's direction (knocks left out) must
          stay within rest_tilt of where it was when the rest timer started. A slow turn (a balanced
          bike recovering from a push) passes the rate test and would be learned as bias; the tilt
          test bounds what can pass for bias to about rest_tilt / rest_time (0.08 deg/s; BROAD's
          rests last a few seconds, so rest_time stays short here; the bike filter waits 10 s).
Noise settings are densities, so the filter behaves the same at 100 Hz and 1 kHz.
Rules for bad samples: sbmb.fusion.samples.
"""

import math

from sbmb.fusion import mat3
from sbmb.fusion import quaternion as quat
from sbmb.fusion.samples import MAX_DT_DEFAULT, acc_ok, dt_ok, finite3, mag_ok
from sbmb.fusion.settings import resolve_settings

_ZERO3 = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)


class ErrorStateAhrs:
    """9D quaternion AHRS (set use_mag=False, or use Ahrs6, for 6D)."""

    SETTINGS = {
        "use_mag": (True, "— fuse the magnetometer (9D); False: 6D, yaw from the gyro alone"),
        "gravity": (9.81, "m/s^2 — local gravity"),
        "gyro_noise": (0.005, "rad/s/sqrt(Hz) — gyro white-noise density"),
        "gyro_bias_walk": (1e-4, "rad/s^2/sqrt(Hz) — gyro bias random-walk density"),
        "acc_noise": (0.16, "m/s^2/sqrt(Hz) — accelerometer noise density as a gravity reference"),
        "lin_acc_std": (0.15, "m/s^2 — linear-acceleration disturbance, standard deviation"),
        "lin_acc_tau": (0.05, "s — linear-acceleration disturbance, correlation time"),
        "acc_lowpass_tau": (1.0, "s — low-pass of the specific force in the world frame (0: off)"),
        "acc_reject": (0.0, "m/s^2 — ||acc| - g| at which the accelerometer noise is doubled (0: off)"),
        "gate": (3.0, "sigma — innovations beyond this are down-weighted to it"),
        "mag_noise": (2.0, "uT/sqrt(Hz) — magnetometer noise density"),
        "mag_dist_std": (1.0, "uT — magnetic disturbance, standard deviation"),
        "mag_dist_tau": (0.05, "s — magnetic disturbance, correlation time"),
        "mag_norm_tol": (0.1, "1 — relative field-norm change treated as a disturbance"),
        "mag_dip_tol": (0.35,
                        "rad — dip-angle change treated as a disturbance (20 deg; includes tilt error)"),
        "mag_current_tau": (0.05, "s — low-pass of the field's norm and dip before they are compared"),
        "mag_min_undisturbed": (0.5, "s — the field must be within the tolerances this long to count as "
                                "undisturbed again"),
        "mag_max_reject_time": (60.0, "s — longest full rejection; after it a disturbed field is fused with "
                                "mag_reject_factor x the noise"),
        "mag_reject_factor": (2.0, "1 — noise factor after mag_max_reject_time; undisturbed time pays the "
                              "rejection time back this much faster"),
        "mag_new_time": (20.0, "s — a steady new field is accepted after this much turning time in it"),
        "mag_new_rate": (0.35, "rad/s — ... turning means the low-passed rate (bias removed) above this (20 "
                         "deg/s)"),
        "mag_ref_tau": (30.0, "s — time constant of the reference field's norm/dip tracking"),
        "rest_rate": (0.035, "rad/s — at rest the low-passed rate (bias removed) stays below this (2 deg/s)"),
        "rest_acc": (0.2, "m/s^2 — ... and the accelerometer within this of its low-pass"),
        "rest_tilt": (0.002,
                      "rad — ... and the low-passed accelerometer (knocks left out) turns less than this "
                      "from where it was when the timer started (0.11 deg: 7 sigma of the MPU-9250's noise "
                      "there; less cuts short the rests between knocks)"),
        "rest_knock": (1.0, "m/s^2 — an accelerometer sample this far from its low-pass is a knock: left out "
                       "of that low-pass"),
        "rest_time": (1.5, "s — ... for this long; then the gyro measures its own bias"),
        "rest_tau": (0.5, "s — low-pass time constant of the rest detector"),
        "p0_attitude": (0.01, "rad^2 — initial attitude variance"),
        "p0_bias": (3e-5, "(rad/s)^2 — initial gyro-bias variance (0.3 deg/s: what is left after the "
                    "start-up gyro calibration)"),
        "max_dt": (MAX_DT_DEFAULT, "s — a longer step is a gap: restart from acc/mag"),
    }

    def __init__(self, **settings):
        self.settings = resolve_settings(type(self), settings)
        s = self.settings
        self._use_mag = s["use_mag"]
        self._g = s["gravity"]
        self.reset()

    def reset(self):
        s = self.settings
        self.quaternion = (1.0, 0.0, 0.0, 0.0)
        self.gyro_bias = (0.0, 0.0, 0.0)
        self.roll = self.pitch = self.yaw = 0.0
        self.lin_acc = (0.0, 0.0, 0.0)  # m/s^2, world NED
        self.mag_disturbance = (0.0, 0.0, 0.0)  # uT, world NED
        self.mag_disturbed = False
        self._p_lin = [s["lin_acc_std"] ** 2] * 3
        self._p_dist = [s["mag_dist_std"] ** 2] * 3
        self._cov_att = mat3.diagonal(s["p0_attitude"])
        self._cov_att_bias = _ZERO3
        self._cov_bias = mat3.diagonal(s["p0_bias"])
        self._f_lowpass = (0.0, 0.0, -self._g)  # m/s^2, world frame (estimated)
        self._mag_ref = None  # (horizontal, vertical) [uT] in the world frame
        self._candidate = None  # (norm [uT], dip [rad], turning time [s]) of a steady field, maybe a new one
        self._mag_lp = None  # (norm [uT], dip [rad]), low-passed
        self._undisturbed_time = 0.0  # s in a row within the tolerances
        self._reject_time = 0.0  # s of full rejection spent (paid back while undisturbed)
        self._markov_cache = {}
        self._rest_gyr = None  # low-passed gyro [rad/s] and acc [m/s^2] of the rest detector
        self._rest_acc = None
        self._rest_time = 0.0
        self._rest_gravity = None  # low-passed acc [m/s^2] without the knocks (the rest detector's gravity)
        self._rest_anchor = None  # ... where it was when the rest timer (re)started
        self.at_rest = False
        self._started = False

    def _start(self, acc, mag):
        use_mag = self._use_mag and mag_ok(mag)
        self.quaternion = quat.from_acc_mag(acc, mag if use_mag else None)
        if use_mag:
            self._adopt_mag_reference(quat.rotate(self.quaternion, mag))
        self._started = True

    def _adopt_mag_reference(self, m_world):
        self._mag_ref = (math.sqrt(m_world[0] ** 2 + m_world[1] ** 2), m_world[2])
        self._candidate = None
        self._undisturbed_time = self.settings["mag_min_undisturbed"]
        self.mag_disturbed = False

    def update(self, gyr, acc, mag, dt, speed=None):
        """One sample: gyr [rad/s], acc [m/s^2], mag [uT] or None, all body FRD; dt [s]."""
        if not dt_ok(dt) or not finite3(gyr):
            return
        if not self._started or dt > self.settings["max_dt"]:
            if acc_ok(acc):
                self._start(acc, mag)
                self._publish()
            return
        rot = self._predict(gyr, dt)
        correction = [0.0, 0.0, 0.0, 0.0, 0.0, 0.0]  # dtheta (world), db (body)
        gravity = acc_ok(acc)
        if gravity:
            self._gravity_update(rot, self._acc_for_gravity(acc, gyr, rot, dt), dt, correction)
        if self._use_mag and mag_ok(mag):
            self._heading_update(rot, mag, dt, correction)
        if gravity and self._detect_rest(gyr, acc, dt):
            self._rest_bias_update(dt, correction)
        self._inject(correction)
        self._publish()

    def _acc_for_gravity(self, acc, gyr, rot, dt):
        """The specific force to compare with gravity; the bike-aware filter removes kinematics here."""
        return acc

    def _predict(self, gyr, dt):
        s = self.settings
        b = self.gyro_bias
        self.quaternion = quat.integrate_gyro(self.quaternion, gyr[0] - b[0], gyr[1] - b[1], gyr[2] - b[2],
                                              dt)
        rot = quat.to_matrix(self.quaternion)
        g_mat = mat3.scaled(rot, -dt)  # d(dtheta)/d(db) over the step
        cross = self._cov_att_bias
        new_cross = _add(cross, mat3.mul(g_mat, self._cov_bias))
        # A' = A + G C^T + C' G^T  with C' = C + G B (= F P F^T, attitude block)
        x = mat3.mul_transposed(cross, g_mat)
        y = mat3.mul_transposed(new_cross, g_mat)
        q_att = s["gyro_noise"] ** 2 * dt
        a = self._cov_att
        self._cov_att = (a[0] + x[0] + y[0] + q_att, a[1] + x[3] + y[1], a[2] + x[6] + y[2],
                         a[3] + x[1] + y[3], a[4] + x[4] + y[4] + q_att, a[5] + x[7] + y[5],
                         a[6] + x[2] + y[6], a[7] + x[5] + y[7], a[8] + x[8] + y[8] + q_att)
        self._cov_att_bias = new_cross
        q_bias = s["gyro_bias_walk"] ** 2 * dt
        c = self._cov_bias
        self._cov_bias = (c[0] + q_bias, c[1], c[2], c[3], c[4] + q_bias, c[5], c[6], c[7], c[8] + q_bias)
        return rot

    def _gravity_update(self, rot, acc, dt, corr):
        s = self.settings
        g = self._g
        f = mat3.vec(rot, acc)  # specific force in the world frame
        norm_error = math.sqrt(f[0] * f[0] + f[1] * f[1] + f[2] * f[2]) - g
        tau = s["acc_lowpass_tau"]
        if tau > 0.0:  # linear accelerations average out in the world frame (velocity stays bounded)
            k = dt / (tau + dt)
            lp = self._f_lowpass
            f = (lp[0] + k * (f[0] - lp[0]), lp[1] + k * (f[1] - lp[1]), lp[2] + k * (f[2] - lp[2]))
            self._f_lowpass = f
        p_lin = self._p_lin
        lin = self._markov_predict("lin_acc", dt, self.lin_acc, p_lin)
        r = s["acc_noise"] ** 2 / dt
        if s["acc_reject"] > 0.0:
            r *= 1.0 + (norm_error / s["acc_reject"]) ** 2
        # x: z = g dtheta_y + a_x;  y: z = -g dtheta_x + a_y
        self._scalar_update(1, g, f[0] - lin[0], p_lin, 0, lin, r, corr)
        self._scalar_update(0, -g, f[1] - lin[1], p_lin, 1, lin, r, corr)
        # vertical: only the linear acceleration sees it (first order)
        innovation = f[2] + g - lin[2]
        k = p_lin[2] / (p_lin[2] + r)
        lin[2] += k * innovation
        p_lin[2] -= k * p_lin[2]
        self.lin_acc = (lin[0], lin[1], lin[2])

    def _heading_update(self, rot, mag, dt, corr):
        s = self.settings
        m = mat3.vec(rot, mag)  # field in the world frame
        if self._mag_ref is None:
            self._adopt_mag_reference(m)
        r = s["mag_noise"] ** 2 / dt
        if not self._field_is_reference(m, dt):
            if self._reject_time <= s["mag_max_reject_time"]:
                self._reject_time += dt
                return  # rejected: the gyro alone carries the heading
            r *= s["mag_reject_factor"] ** 2  # disturbed for too long: use it, slowly
        else:
            self._reject_time = max(0.0, self._reject_time - s["mag_reject_factor"] * dt)
        ref_h = self._mag_ref[0]
        p_dist = self._p_dist
        d = self._markov_predict("mag_dist", dt, self.mag_disturbance, p_dist)
        my, mx = m[1] - d[1], m[0] - d[0]
        innovation = ref_h * math.atan2(my, mx)
        self._scalar_update(2, -ref_h, innovation, p_dist, 1, d, r, corr)
        for i in (0, 2):  # along north and down only the disturbance sees it (heading-only update)
            ref = ref_h if i == 0 else self._mag_ref[1]
            k = p_dist[i] / (p_dist[i] + r)
            d[i] += k * (m[i] - ref - d[i])
            p_dist[i] -= k * p_dist[i]
        self.mag_disturbance = (d[0], d[1], d[2])

    def _field_is_reference(self, m, dt):
        """Disturbance detection on the world-frame field m [uT]: its norm and dip (low-passed over
        mag_current_tau) within mag_norm_tol / mag_dip_tol of the reference's, for mag_min_undisturbed
        in a row; then the reference follows it slowly (mag_ref_tau). Updates mag_disturbed; a new
        homogeneous field is accepted by _track_new_field."""
        s = self.settings
        horizontal = math.sqrt(m[0] * m[0] + m[1] * m[1])
        norm, dip = math.sqrt(horizontal * horizontal + m[2] * m[2]), math.atan2(m[2], horizontal)
        lp = self._mag_lp
        if lp is None:
            lp = (norm, dip)
        k = dt / (s["mag_current_tau"] + dt)
        lp = (lp[0] + k * (norm - lp[0]), lp[1] + k * (dip - lp[1]))
        self._mag_lp = lp
        ref_h, ref_v = self._mag_ref
        ref_norm = math.sqrt(ref_h * ref_h + ref_v * ref_v)
        if (abs(lp[0] - ref_norm) < s["mag_norm_tol"] * ref_norm
            and abs(lp[1] - math.atan2(ref_v, ref_h)) < s["mag_dip_tol"]):
            self._undisturbed_time += dt
            if self._undisturbed_time >= s["mag_min_undisturbed"]:
                self.mag_disturbed = False
                k_ref = dt / s["mag_ref_tau"]
                self._mag_ref = (ref_h + k_ref * (horizontal - ref_h), ref_v + k_ref * (m[2] - ref_v))
        else:
            self._undisturbed_time = 0.0
            self.mag_disturbed = True
        self._track_new_field(lp, dt)
        return not self.mag_disturbed

    def _detect_rest(self, gyr, acc, dt):
        """True once the low-passed rate (less bias) and the accelerometer have been still for
        rest_time, and gravity with them: the low-passed accelerometer, knocks left out (so they do
        not linger in it), must stay within rest_tilt of where it was when the timer started. Without
        the tilt test a slow turn (a balancing bike recovering from a push) passes for rest and its
        rate is learned as gyro bias; the gyro alone cannot tell, gravity can."""
        s = self.settings
        k = dt / (s["rest_tau"] + dt)
        g, a = self._rest_gyr, self._rest_acc
        if g is None:
            g, a = gyr, acc
        g = (g[0] + k * (gyr[0] - g[0]), g[1] + k * (gyr[1] - g[1]), g[2] + k * (gyr[2] - g[2]))
        a = (a[0] + k * (acc[0] - a[0]), a[1] + k * (acc[1] - a[1]), a[2] + k * (acc[2] - a[2]))
        self._rest_gyr, self._rest_acc = g, a
        b = self.gyro_bias
        rate2 = (g[0] - b[0]) ** 2 + (g[1] - b[1]) ** 2 + (g[2] - b[2]) ** 2
        jolt2 = (acc[0] - a[0]) ** 2 + (acc[1] - a[1]) ** 2 + (acc[2] - a[2]) ** 2
        u = self._rest_gravity or acc
        if jolt2 < s["rest_knock"] ** 2:
            u = (u[0] + k * (acc[0] - u[0]), u[1] + k * (acc[1] - u[1]), u[2] + k * (acc[2] - u[2]))
            self._rest_gravity = u
        if rate2 < s["rest_rate"] ** 2 and jolt2 < s["rest_acc"] ** 2 and self._rest_anchor is not None:
            self._rest_time += dt
            if _turned_beyond(u, self._rest_anchor, s["rest_tilt"]):  # gravity turned: start again
                self._rest_time = 0.0
                self._rest_anchor = u
        else:
            self._rest_time = 0.0
            self._rest_anchor = u
        self.at_rest = self._rest_time >= s["rest_time"]
        return self.at_rest

    def _rest_bias_update(self, dt, corr):
        """At rest the low-passed gyro is the bias: z_i = w_lp_i - b_i = db_i + noise, i = x, y, z."""
        r = self.settings["gyro_noise"] ** 2 / dt
        for i in range(3):
            a, c, bb = self._cov_att, self._cov_att_bias, self._cov_bias
            col_att = (c[i], c[3 + i], c[6 + i])
            col_bias = (bb[i], bb[3 + i], bb[6 + i])
            s_total = bb[4 * i] + r
            y = self._rest_gyr[i] - self.gyro_bias[i] - corr[3 + i]
            gain = y / s_total
            corr[0] += gain * col_att[0]
            corr[1] += gain * col_att[1]
            corr[2] += gain * col_att[2]
            corr[3] += gain * col_bias[0]
            corr[4] += gain * col_bias[1]
            corr[5] += gain * col_bias[2]
            f = 1.0 / s_total
            self._cov_att = mat3.minus_outer(a, col_att, col_att, f)
            self._cov_att_bias = mat3.minus_outer(c, col_att, col_bias, f)
            self._cov_bias = mat3.minus_outer(bb, col_bias, col_bias, f)

    def _markov_predict(self, name, dt, state, variances):
        """Predicts a 3-axis Gauss-Markov state over dt: returns the decayed state (a list) and
        updates its per-axis `variances` in place."""
        decay, walk = self._markov(name, dt)
        for i in range(3):
            variances[i] = decay * decay * variances[i] + walk
        return [decay * state[0], decay * state[1], decay * state[2]]

    def _markov(self, name, dt):
        """(decay, added variance) over dt of the Gauss-Markov process `name` (cached per dt)."""
        key = (name, dt)
        cached = self._markov_cache.get(key)
        if cached is None:
            s = self.settings
            decay = math.exp(-dt / s[name + "_tau"])
            cached = (decay, s[name + "_std"] ** 2 * (1.0 - decay * decay))
            if len(self._markov_cache) > 16:  # dt jitters: keep the cache small
                self._markov_cache = {}
            self._markov_cache[key] = cached
        return cached

    def _track_new_field(self, lp, dt):
        """A field whose norm and dip (lp) stay within the tolerances of a candidate's while the sensor
        turns (the low-passed rate above mag_new_rate) for mag_new_time in all becomes the reference:
        a homogeneous new field (indoors) does; a magnet on the sensor or moving iron, whose field
        changes as the sensor turns, does not; still phases do not count (a field there could be
        anything that happens to be steady)."""
        s = self.settings
        cand = self._candidate
        if (cand is None or abs(lp[0] - cand[0]) > s["mag_norm_tol"] * cand[0]
            or abs(lp[1] - cand[1]) > s["mag_dip_tol"]):
            self._candidate = (lp[0], lp[1], 0.0)
            return
        g, b = self._rest_gyr, self.gyro_bias
        turning = (g is not None
                   and (g[0] - b[0]) ** 2 + (g[1] - b[1]) ** 2 + (g[2] - b[2]) ** 2 >= s["mag_new_rate"] ** 2)
        k = dt / s["mag_ref_tau"]
        cand = (cand[0] + k * (lp[0] - cand[0]), cand[1] + k * (lp[1] - cand[1]),
                cand[2] + (dt if turning else 0.0))
        self._candidate = cand
        if self.mag_disturbed and cand[2] >= s["mag_new_time"]:
            self._mag_ref = (cand[0] * math.cos(cand[1]), cand[0] * math.sin(cand[1]))
            self.mag_disturbed = False
            self._undisturbed_time = s["mag_min_undisturbed"]
            self._candidate = None

    def _scalar_update(self, k, h, innovation, p_dist, dist_axis, dist, r, corr):
        """Fuses z = h dtheta_k + dist[dist_axis] + noise(r); accumulates the correction in corr."""
        a = self._cov_att
        c = self._cov_att_bias
        col_att = (a[k], a[3 + k], a[6 + k])
        col_bias = (c[3 * k], c[3 * k + 1], c[3 * k + 2])
        y = innovation - h * corr[k]
        p_d = p_dist[dist_axis]
        s_total = h * h * a[4 * k] + p_d + r
        gate = self.settings["gate"]
        if y * y > gate * gate * s_total:  # outlier: inflate the noise to put y at the gate
            s_total = y * y / (gate * gate)
        gain = h * y / s_total
        corr[0] += gain * col_att[0]
        corr[1] += gain * col_att[1]
        corr[2] += gain * col_att[2]
        corr[3] += gain * col_bias[0]
        corr[4] += gain * col_bias[1]
        corr[5] += gain * col_bias[2]
        dist[dist_axis] += p_d * y / s_total
        p_dist[dist_axis] = p_d - p_d * p_d / s_total
        f = h * h / s_total
        self._cov_att = mat3.minus_outer(a, col_att, col_att, f)
        self._cov_att_bias = mat3.minus_outer(c, col_att, col_bias, f)
        self._cov_bias = mat3.minus_outer(self._cov_bias, col_bias, col_bias, f)

    def _inject(self, corr):
        if corr[0] == 0.0 and corr[1] == 0.0 and corr[2] == 0.0 and corr[3] == 0.0:
            return
        dq = quat.from_rotation_vector(corr[0], corr[1], corr[2])
        self.quaternion = quat.normalize(quat.multiply(dq, self.quaternion))
        self._f_lowpass = quat.rotate(dq, self._f_lowpass)  # the filtered force turns with the frame
        b = self.gyro_bias
        self.gyro_bias = (b[0] + corr[3], b[1] + corr[4], b[2] + corr[5])

    def _publish(self):
        self.roll, self.pitch, self.yaw = quat.to_euler(self.quaternion)


def _add(a, b):
    return tuple([a[i] + b[i] for i in range(9)])


def _turned_beyond(u, v, angle):
    """True if the directions of vectors u and v differ by more than angle [rad, small]: sin^2 compared,
    without a division (a zero vector has turned by nothing)."""
    cx, cy, cz = u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2], u[0] * v[1] - u[1] * v[0]
    norms2 = (u[0] * u[0] + u[1] * u[1] + u[2] * u[2]) * (v[0] * v[0] + v[1] * v[1] + v[2] * v[2])
    return cx * cx + cy * cy + cz * cz > norms2 * angle * angle


class Ahrs6(ErrorStateAhrs):
    """6D quaternion AHRS (gyro + accelerometer); yaw from the gyro alone."""

    SETTINGS = dict(ErrorStateAhrs.SETTINGS)
    SETTINGS["use_mag"] = (False, ErrorStateAhrs.SETTINGS["use_mag"][1])
