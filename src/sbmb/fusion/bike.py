"""Bike-aware AHRS: the 9D error-state filter (sbmb.fusion.ahrs) fed with the accelerometer minus
the accelerations the bike's own motion explains, so turns and leaning do not fool the gravity
reference.

The IMU sits `imu_height` [m] above the wheels' contact line (body (0, 0, -h), FRD). The point of the
frame on the contact line below it moves ahead at the forward speed v and turns at the yaw rate r,
so in the world frame it accelerates by  dv/dt * ahead + v * r * right  (ahead, right: horizontal
unit vectors of the bike's heading). The lever arm adds  dw/dt x p + w x (w x p)  (body frame,
w = gyro rate less bias, dw/dt its low-passed difference). The filter subtracts all of this.

Inputs: as every estimator, update(gyr, acc, mag, dt, speed): the forward speed v [m/s] (drive
command or wheel encoder; None when unknown) is the one this filter uses; the yaw
rate, rate derivative and tilt come from its own estimate.
Degrades: without speed (None, or never given) v = 0: only the lever-arm terms are removed and the
centripetal acceleration of turns fools it as much as the generic AHRS. A wrong imu_height leaves
part of the lever-arm acceleration; a speed error e leaves e * r of the centripetal one.
Rest: a balanced bike is nearly still but never at rest; the rest test (sbmb.fusion.ahrs) asks that
gravity, too, stay put in the body frame, over 10 s here (a parked bike), so a drift can pass for
bias only up to rest_tilt / rest_time (0.009 deg/s).
"""

import math

from sbmb.fusion.ahrs import ErrorStateAhrs


class BikeAhrs(ErrorStateAhrs):
    """Error-state AHRS with bike-kinematics compensation of the accelerometer."""

    SETTINGS = dict(ErrorStateAhrs.SETTINGS)
    SETTINGS.update({  # with the kinematics removed, the accelerometer needs no world-frame low-pass
        "gyro_noise": (0.003, ErrorStateAhrs.SETTINGS["gyro_noise"][1]),
        "acc_noise": (0.2, ErrorStateAhrs.SETTINGS["acc_noise"][1]),
        "acc_lowpass_tau": (0.0, ErrorStateAhrs.SETTINGS["acc_lowpass_tau"][1]),
        "acc_reject": (1.0, ErrorStateAhrs.SETTINGS["acc_reject"][1]),
        "p0_bias": (3e-4, "(rad/s)^2 — initial gyro-bias variance (1 deg/s; the clean gravity reference "
                    "learns it)"),
        "imu_height": (0.07,
                       "m — height of the IMU above the wheels' contact line (bike.toml [imu] height_m)"),
        "rate_tau": (0.02, "s — low-pass time constant of the gyro-rate derivative"),
        "speed_tau": (0.1, "s — low-pass time constant of the speed derivative"),
        "rest_time": (10.0, "s — ... for this long (a parked bike); then the gyro measures its own bias"),
        "rest_tilt": (0.0015, "rad — ... and the low-passed accelerometer turns less than this from where it "
                      "was when the timer started (0.086 deg: 5 sigma of the MPU-9250's noise there)"),
    })

    def reset(self):
        ErrorStateAhrs.reset(self)
        self.speed = 0.0  # m/s, last forward speed given
        self._has_speed = False
        self._dspeed = 0.0
        self._last_rate = None
        self._drate = (0.0, 0.0, 0.0)

    def update(self, gyr, acc, mag, dt, speed=None):
        """As ErrorStateAhrs.update; speed [m/s] is the bike's forward speed (None: unknown, 0)."""
        if dt > 0.0 and speed is not None and speed - speed == 0.0:
            if self._has_speed:
                k = dt / (self.settings["speed_tau"] + dt)
                self._dspeed += k * ((speed - self.speed) / dt - self._dspeed)
            self.speed = speed
            self._has_speed = True
        ErrorStateAhrs.update(self, gyr, acc, mag, dt)

    def _acc_for_gravity(self, acc, gyr, rot, dt):
        s = self.settings
        b = self.gyro_bias
        wx, wy, wz = gyr[0] - b[0], gyr[1] - b[1], gyr[2] - b[2]
        last = self._last_rate
        self._last_rate = (wx, wy, wz)
        if last is not None:
            k = dt / (s["rate_tau"] + dt)
            d = self._drate
            self._drate = (d[0] + k * ((wx - last[0]) / dt - d[0]), d[1] + k * ((wy - last[1]) / dt - d[1]),
                           d[2] + k * ((wz - last[2]) / dt - d[2]))
        ax_, ay_, az_ = self._drate
        h = s["imu_height"]
        # lever arm p = (0, 0, -h):  dw/dt x p = (-h ay, h ax, 0);  w x (w x p) = (-h wx wz, -h wy wz, h (wx^2
        # + wy^2))
        lever = (-h * (ay_ + wx * wz), h * (ax_ - wy * wz), h * (wx * wx + wy * wy))
        # contact point, world frame: dv/dt ahead + v r right; r = vertical component of R w
        fx, fy = rot[0], rot[3]  # body x in the world, horizontal part
        norm = math.sqrt(fx * fx + fy * fy)
        if norm > 1e-6:
            fx, fy = fx / norm, fy / norm
        v = self.speed
        yaw_rate = rot[6] * wx + rot[7] * wy + rot[8] * wz
        cx = self._dspeed * fx - v * yaw_rate * fy
        cy = self._dspeed * fy + v * yaw_rate * fx
        # world -> body: R^T c  (c has no vertical part)
        contact = (rot[0] * cx + rot[3] * cy, rot[1] * cx + rot[4] * cy, rot[2] * cx + rot[5] * cy)
        return (acc[0] - contact[0] - lever[0], acc[1] - contact[1] - lever[1],
                acc[2] - contact[2] - lever[2])
