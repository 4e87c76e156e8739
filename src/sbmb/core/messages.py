"""Messages that cross module borders, with units in their field names' docs.

Plain classes: MicroPython-safe (no dataclasses, no typing).
"""

from sbmb.core.finite import is_finite


# ImuSample.flags bits
ACC_CLIPPED = 1  # an accelerometer axis reached the configured full scale: acc is not gravity + motion
GYR_CLIPPED = 2  # a gyroscope axis reached the configured full scale: the rate is larger than gyr says
STALE = 4  # no new sample since the last read: the values are the previous ones, held

# Between the tuning changes of one period in a telemetry row's `param_change` (sbmb.core.tunables)
CHANGE_SEPARATOR = "; "


class ImuSample:
    """One IMU reading in the body frame FRD (x forward, y right, z down).

    t_us: time stamp, integer microseconds on the board's clock (None: the stamp given was not finite);
    a board's driver passes it (t None) so that no time lives in a float, an offline source may give
    `t` [s] instead. `t`: the stamp in seconds, as given or from t_us. gyr: (x, y, z) angular rate
    [rad/s]; acc: (x, y, z) specific force [m/s^2] (level and at rest: (0, 0, -9.81)); mag: (x, y, z)
    magnetic field [uT], or None when the magnetometer has no new sample; flags: ACC_CLIPPED |
    GYR_CLIPPED | STALE (0: a fresh, unclipped sample).
    """

    __slots__ = ("t_us", "_t", "gyr", "acc", "mag", "flags")

    def __init__(self, t, gyr, acc, mag=None, flags=0, t_us=None):
        if t_us is None and t is not None and is_finite(t):
            t_us = int(round(t * 1e6))
        self.t_us = t_us
        self._t = t
        self.gyr = gyr
        self.acc = acc
        self.mag = mag
        self.flags = flags

    @property
    def t(self):
        return self._t if self._t is not None else self.t_us * 1e-6

    def __repr__(self):
        return "ImuSample(t=%r, gyr=%r, acc=%r, mag=%r, flags=%r)" % (self.t, self.gyr, self.acc, self.mag,
                                                                     self.flags)


class Measured:
    """What the controller knows of the bike this period (SI; None where the bike has no such sensor).

    lean_rad, lean_rate_rad_s: the estimator's roll and the bias-corrected roll rate; wheel_speed_rad_s:
    the reaction wheel relative to the frame from an encoder (None: the controller estimates it);
    speed_m_s: forward speed (sensor or estimate; None when unknown); yaw_rate_rad_s: body z rate.
    """

    __slots__ = ("lean_rad", "lean_rate_rad_s", "wheel_speed_rad_s", "speed_m_s", "yaw_rate_rad_s")

    def __init__(self, lean_rad=0.0, lean_rate_rad_s=0.0, wheel_speed_rad_s=None, speed_m_s=None,
                 yaw_rate_rad_s=0.0):
        self.lean_rad = lean_rad
        self.lean_rate_rad_s = lean_rate_rad_s
        self.wheel_speed_rad_s = wheel_speed_rad_s
        self.speed_m_s = speed_m_s
        self.yaw_rate_rad_s = yaw_rate_rad_s


class Setpoint:
    """What the rider (RC app, script) asks for: lean_rad, the target lean; steer_rad, the steer or turn
    command (+ = right); speed_m_s, the commanded forward speed."""

    __slots__ = ("lean_rad", "steer_rad", "speed_m_s")

    def __init__(self, lean_rad=0.0, steer_rad=0.0, speed_m_s=0.0):
        self.lean_rad = lean_rad
        self.steer_rad = steer_rad
        self.speed_m_s = speed_m_s
