"""Messages that cross module borders, with units in their field names' docs.

Plain classes: MicroPython-safe (no dataclasses, no typing).
"""


class ImuSample:
    """One IMU reading in the body frame FRD (x forward, y right, z down).

    t: time stamp [s]; gyr: (x, y, z) angular rate [rad/s]; acc: (x, y, z) specific force [m/s^2]
    (level and at rest: (0, 0, -9.81)); mag: (x, y, z) magnetic field [uT], or None when the
    magnetometer has no new sample.
    """

    __slots__ = ("t", "gyr", "acc", "mag")

    def __init__(self, t, gyr, acc, mag=None):
        self.t = t
        self.gyr = gyr
        self.acc = acc
        self.mag = mag

    def __repr__(self):
        return "ImuSample(t=%r, gyr=%r, acc=%r, mag=%r)" % (self.t, self.gyr, self.acc, self.mag)
