"""Complementary filter on the lean (roll) and pitch angles, thesis eq. 4.5.

    phi[n+1] = alpha * phi_acc[n] + (1 - alpha) * (phi[n] + T * phi_dot_gyro[n])

alpha near 0 trusts the gyroscope; the accelerometer only corrects its drift.
"""

import math

from sbmb.fusion.samples import acc_ok, finite3
from sbmb.fusion.settings import resolve_settings
from sbmb.fusion.tilt import pitch_from_acc, roll_from_acc


class ComplementaryFilter:
    """Roll and pitch from gyro integration pulled towards the accelerometer tilt (eq. 4.5)."""

    SETTINGS = {
        "alpha": (0.02, "1 — weight of the accelerometer tilt per sample (thesis eq. 4.5)"),
    }

    def __init__(self, **settings):
        self.settings = resolve_settings(ComplementaryFilter, settings)
        self.alpha = self.settings["alpha"]
        self.reset()

    def reset(self):
        self.roll = 0.0
        self.pitch = 0.0
        self.yaw = 0.0
        self.gyro_bias = (0.0, 0.0, 0.0)
        self._started = False

    @property
    def quaternion(self):
        return _quaternion_from_roll_pitch(self.roll, self.pitch)

    def update(self, gyr, acc, mag, dt, speed=None):
        """One sample: gyr (rad/s, body FRD), acc (m/s^2 specific force), mag ignored, dt [s]."""
        if not acc_ok(acc) or not finite3(gyr) or not (dt > 0.0 or not self._started) or dt == float("inf"):
            return  # rules for bad samples: sbmb.fusion.samples
        roll_acc = roll_from_acc(acc)
        pitch_acc = pitch_from_acc(acc)
        if not self._started:
            self.roll, self.pitch, self._started = roll_acc, pitch_acc, True
            return
        if not dt > 0.0:
            return
        # alpha * acc + (1 - alpha) * gyro, written as a correction so that roll may cross +-180 deg.
        roll_gyro = self.roll + dt * gyr[0]
        pitch_gyro = self.pitch + dt * gyr[1]
        self.roll = _wrap(roll_gyro + self.alpha * _wrap(roll_acc - roll_gyro))
        self.pitch = pitch_gyro + self.alpha * (pitch_acc - pitch_gyro)


def _wrap(angle):
    """Angle wrapped into [-pi, pi)."""
    return (angle + math.pi) % (2.0 * math.pi) - math.pi


def _quaternion_from_roll_pitch(roll, pitch):
    cr, sr = math.cos(roll / 2), math.sin(roll / 2)
    cp, sp = math.cos(pitch / 2), math.sin(pitch / 2)
    return (cr * cp, sr * cp, cr * sp, -sr * sp)
