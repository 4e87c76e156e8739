"""Saturation of an IMU reading, the same rule for every board (MicroPython-safe).

A read with an axis at the 16-bit limit is flagged (ACC_CLIPPED / GYR_CLIPPED in `ImuSample.flags`:
the estimator must not take a clipped accelerometer for gravity) and counted (`accel_clipped`,
`gyro_clipped`); clipping on more than `accel_limit` / `gyro_limit` reads in a row is a
`SensorFault` with reason "saturated" naming the configured full scale, so the supervisor reports a
saturated sensor, never a fall it cannot see.
"""

from sbmb.core.messages import ACC_CLIPPED, GYR_CLIPPED
from sbmb.errors import SATURATED, SensorFault

ACCEL_LIMIT = 10  # reads: a knock may clip the accelerometer for a moment; it is left out meanwhile
GYRO_LIMIT = 0  # a clipped rate corrupts the integrated lean at once


class SaturationWatch:
    def __init__(self, name, accel_range_g, gyro_range_dps, counters, accel_limit=ACCEL_LIMIT,
                 gyro_limit=GYRO_LIMIT):
        self.name = name
        self.accel_range_g = accel_range_g
        self.gyro_range_dps = gyro_range_dps
        self.counters = counters
        self.accel_limit = accel_limit
        self.gyro_limit = gyro_limit
        counters.setdefault("accel_clipped", 0)
        counters.setdefault("gyro_clipped", 0)
        self._reads = {"accel": 0, "gyro": 0}

    def check(self, acc_clipped, gyr_clipped):
        """The flags for this read; raises SensorFault when the clipping has lasted too long."""
        flags = 0
        if self._count("accel", acc_clipped, self.accel_limit, "+-%d g" % self.accel_range_g,
                       "the reading is not the motion (a knock, vibration; a larger accel_range_g?)"):
            flags |= ACC_CLIPPED
        if self._count("gyro", gyr_clipped, self.gyro_limit, "+-%d deg/s" % self.gyro_range_dps,
                       "the rate is not measured (a larger gyro_range_dps?)"):
            flags |= GYR_CLIPPED
        return flags

    def _count(self, sensor, clipped, limit, full_scale, meaning):
        if not clipped:
            self._reads[sensor] = 0
            return False
        self.counters[sensor + "_clipped"] += 1
        n = self._reads[sensor] = self._reads[sensor] + 1
        if n > limit:
            name = "accelerometer" if sensor == "accel" else "gyroscope"
            raise SensorFault("%s %s saturated at its %s full scale (%s): %s"
                              % (self.name, name, full_scale, "1 read" if n == 1 else "%d reads in a row" % n,
                                 meaning), SATURATED)
        return True
