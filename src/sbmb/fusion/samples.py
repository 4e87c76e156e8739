"""Checks that decide whether a sample, or one sensor of it, is usable (MicroPython-safe).

Every estimator applies the same rules:
- dt not finite or <= 0: the whole sample is skipped.
- dt > max_dt: a gap in the data; the orientation restarts from this sample's accelerometer
  (and magnetometer), gyro bias kept.
- gyro not finite: the whole sample is skipped.
- accelerometer not finite, zero norm, or any axis at or beyond the saturation limit: no gravity
  update for this sample (gyro only).
- magnetometer None, not finite, zero norm or beyond the AK8963 range (overflow): no heading update.
"""

ACC_SATURATION = 156.9  # m/s^2 — 16 g, the MPU-9250's largest range
MAG_RANGE = 4912.0  # uT — AK8963 measurement range; larger means overflow


def dt_ok(dt):
    """True if dt [s] is a finite number > 0."""
    return dt > 0.0 and dt - dt == 0.0


def finite3(v):
    """True if v is three finite numbers."""
    return v[0] - v[0] == 0.0 and v[1] - v[1] == 0.0 and v[2] - v[2] == 0.0


def acc_ok(acc):
    """True if acc [m/s^2] can serve as a gravity reference (finite, non-zero, not saturated)."""
    if acc is None or not finite3(acc):
        return False
    ax, ay, az = acc
    if ax * ax + ay * ay + az * az <= 0.0:
        return False
    return abs(ax) < ACC_SATURATION and abs(ay) < ACC_SATURATION and abs(az) < ACC_SATURATION


def mag_ok(mag):
    """True if mag [uT] is a usable field sample (present, finite, non-zero, within range)."""
    if mag is None or not finite3(mag):
        return False
    mx, my, mz = mag
    if mx * mx + my * my + mz * mz <= 0.0:
        return False
    return abs(mx) < MAG_RANGE and abs(my) < MAG_RANGE and abs(mz) < MAG_RANGE

MAX_DT_DEFAULT = 1.0  # s — default for every estimator's max_dt setting
