"""Gyroscope integration on the quaternion: q <- q * exp((w - b) dt), exact for a rate constant over dt.

Starts from the first usable accelerometer (and magnetometer) sample, then never looks at them
again: any gyro bias left in `gyro_bias` [rad/s] makes it drift without bound.
"""

from sbmb.fusion import quaternion as quat
from sbmb.fusion.samples import MAX_DT_DEFAULT, acc_ok, dt_ok, finite3, mag_ok
from sbmb.fusion.settings import resolve_settings


class GyroIntegration:
    """Strapdown attitude from the gyro alone."""

    SETTINGS = {
        "bias_x": (0.0, "rad/s — known gyro bias, subtracted (body x)"),
        "bias_y": (0.0, "rad/s — known gyro bias, subtracted (body y)"),
        "bias_z": (0.0, "rad/s — known gyro bias, subtracted (body z)"),
        "max_dt": (MAX_DT_DEFAULT, "s — a longer step is a gap: restart from acc/mag"),
    }

    def __init__(self, **settings):
        self.settings = resolve_settings(GyroIntegration, settings)
        self.reset()

    def reset(self):
        s = self.settings
        self.gyro_bias = (s["bias_x"], s["bias_y"], s["bias_z"])
        self.quaternion = (1.0, 0.0, 0.0, 0.0)
        self.roll = self.pitch = self.yaw = 0.0
        self._started = False

    def update(self, gyr, acc, mag, dt, speed=None):
        """One sample: gyr [rad/s]; acc, mag only to start. Rules for bad samples: sbmb.fusion.samples."""
        if not dt_ok(dt) or not finite3(gyr):
            return
        if not self._started or dt > self.settings["max_dt"]:
            if acc_ok(acc):
                self.quaternion = quat.from_acc_mag(acc, mag if mag_ok(mag) else None)
                self._started = True
                self.roll, self.pitch, self.yaw = quat.to_euler(self.quaternion)
            return
        b = self.gyro_bias
        self.quaternion = quat.integrate_gyro(self.quaternion, gyr[0] - b[0], gyr[1] - b[1], gyr[2] - b[2],
                                              dt)
        self.roll, self.pitch, self.yaw = quat.to_euler(self.quaternion)
