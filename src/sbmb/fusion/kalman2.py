"""Two-state Kalman filter per axis: angle and gyro bias (thesis appendix VI).

Prediction with the gyro rate w [rad/s] over dt [s]:
    x = [angle, bias];  F = [[1, -dt], [0, 1]];  B = [dt, 0]
    x- = F x + B w;     P- = F P F' + Q dt,   Q = diag(q_angle, q_bias)
Update with the accelerometer tilt angle z [rad]:
    K = P- H' / (H P- H' + R),  H = [1, 0];  x = x- + K (z - H x-);  P = P- - K H P-
"""

import math

from sbmb.fusion.samples import acc_ok, finite3
from sbmb.fusion.settings import resolve_settings
from sbmb.fusion.tilt import pitch_from_acc, roll_from_acc

_INF = float("inf")  # made once: float("inf") in the update would build it every sample


class AngleBiasKalman:
    """One axis: angle [rad] and gyro bias [rad/s]; covariance kept as its three distinct entries."""

    def __init__(self, q_angle, q_bias, r_angle, p0_angle, p0_bias):
        self.q_angle = q_angle
        self.q_bias = q_bias
        self.r_angle = r_angle
        self.p0_angle = p0_angle
        self.p0_bias = p0_bias
        self.reset()

    def reset(self, angle=0.0, bias=0.0):
        self.angle = angle
        self.bias = bias
        self.p00 = self.p0_angle
        self.p01 = 0.0
        self.p11 = self.p0_bias

    def predict(self, rate, dt):
        self.angle += dt * (rate - self.bias)
        p00, p01, p11 = self.p00, self.p01, self.p11
        # F P F' with F = [[1, -dt], [0, 1]], plus Q dt.
        self.p00 = p00 - dt * (2.0 * p01 - dt * p11) + self.q_angle * dt
        self.p01 = p01 - dt * p11
        self.p11 = p11 + self.q_bias * dt

    def correct(self, measured_angle, innovation=None):
        """Fuses an angle measurement; `innovation` may be given pre-wrapped (z - angle)."""
        y = measured_angle - self.angle if innovation is None else innovation
        s = self.p00 + self.r_angle
        k0 = self.p00 / s
        k1 = self.p01 / s
        self.angle += k0 * y
        self.bias += k1 * y
        p00, p01 = self.p00, self.p01
        self.p00 = p00 - k0 * p00
        self.p01 = p01 - k0 * p01
        self.p11 = self.p11 - k1 * p01


class Kalman2:
    """Roll and pitch, each an angle + gyro-bias Kalman filter fed by the accelerometer tilt."""

    SETTINGS = {
        "q_angle": (1e-6, "rad^2/s — angle process noise density (gyro white noise)"),
        "q_bias": (1e-8, "rad^2/s^3 — gyro bias random-walk density"),
        "r_angle": (1e-3, "rad^2 — variance of the accelerometer tilt angle"),
        "p0_angle": (1e-2, "rad^2 — initial angle variance"),
        "p0_bias": (3e-4, "(rad/s)^2 — initial bias variance (1 deg/s is 3e-4)"),
    }

    def __init__(self, **settings):
        self.settings = resolve_settings(Kalman2, settings)
        s = self.settings
        args = (s["q_angle"], s["q_bias"], s["r_angle"], s["p0_angle"], s["p0_bias"])
        self.roll_filter = AngleBiasKalman(*args)
        self.pitch_filter = AngleBiasKalman(*args)
        self.reset()

    def reset(self):
        self.roll_filter.reset()
        self.pitch_filter.reset()
        self.yaw = 0.0
        self._started = False

    @property
    def roll(self):
        return self.roll_filter.angle

    @property
    def pitch(self):
        return self.pitch_filter.angle

    @property
    def gyro_bias(self):
        return (self.roll_filter.bias, self.pitch_filter.bias, 0.0)

    @property
    def quaternion(self):
        cr, sr = math.cos(self.roll / 2), math.sin(self.roll / 2)
        cp, sp = math.cos(self.pitch / 2), math.sin(self.pitch / 2)
        return (cr * cp, sr * cp, cr * sp, -sr * sp)

    def update(self, gyr, acc, mag, dt, speed=None):
        """One sample: gyr (rad/s, body FRD), acc (m/s^2 specific force), mag ignored, dt [s].

        A zero or non-finite accelerometer vector, or dt <= 0, skips the sample.
        """
        if not acc_ok(acc) or not finite3(gyr) or dt != dt or dt == _INF:
            return  # rules for bad samples: sbmb.fusion.samples
        roll_acc = roll_from_acc(acc)
        pitch_acc = pitch_from_acc(acc)
        if not self._started:
            self.roll_filter.reset(roll_acc, self.roll_filter.bias)
            self.pitch_filter.reset(pitch_acc, self.pitch_filter.bias)
            self._started = True
            return
        if not dt > 0.0:
            return
        self.roll_filter.predict(gyr[0], dt)
        self.pitch_filter.predict(gyr[1], dt)
        self.roll_filter.correct(roll_acc)
        self.pitch_filter.correct(pitch_acc)
