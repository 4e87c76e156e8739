"""Gyro bias: the average rate while the sensor stands still, refused if it moved.

Two motion checks, both in degrees so the message says how much it moved:
  turned  the largest angle the rate integrates to after removing its median (a bias estimate that
          a short movement does not shift), max_t |integral (gyr - median) dt|
  tilted  the largest angle between the accelerometer's direction in any tenth of the record
          and its overall mean direction
"""

import numpy as np

from sbmb.errors import UserError
from sbmb.hal.imu_frames import GYRO_RANGES_DPS

MIN_SAMPLES = 50
MIN_DURATION_S = 1.0
TURN_LIMIT_DEG = 1.0
TILT_LIMIT_DEG = 1.0
GYRO_FULL_SCALE_RAD_S = np.radians(GYRO_RANGES_DPS[0])   # MPU-9250 at its power-on range, +-250 deg/s


class GyroBias:
    """bias (x, y, z) [rad/s] and quality figures (a dict)."""

    def __init__(self, bias, quality):
        self.bias = bias
        self.quality = quality


def motion_deg(t, gyr, acc):
    """(turned, tilted) in degrees, as defined in the module docstring."""
    t = np.asarray(t, float)
    gyr = np.asarray(gyr, float)
    acc = np.asarray(acc, float)
    rate = gyr - np.median(gyr, axis=0)
    dt = np.diff(t)
    angle = np.vstack([np.zeros(3), np.cumsum(0.5 * (rate[1:] + rate[:-1]) * dt[:, None], axis=0)])
    turned = np.degrees(np.linalg.norm(angle, axis=1).max())
    mean_dir = acc.mean(axis=0)
    mean_dir /= np.linalg.norm(mean_dir)
    tilted = 0.0
    for part in np.array_split(acc, 10):
        d = part.mean(axis=0)
        cosine = np.clip(d @ mean_dir / np.linalg.norm(d), -1.0, 1.0)
        tilted = max(tilted, float(np.degrees(np.arccos(cosine))))
    return float(turned), tilted


def estimate_gyro_bias(t, gyr, acc, turn_limit_deg=TURN_LIMIT_DEG, tilt_limit_deg=TILT_LIMIT_DEG,
                       full_scale_rad_s=GYRO_FULL_SCALE_RAD_S):
    """Bias from a still record: t (n,) [s], gyr (n, 3) [rad/s], acc (n, 3) [m/s^2]."""
    t = np.asarray(t, float)
    gyr = np.asarray(gyr, float)
    acc = np.asarray(acc, float)
    duration = float(t[-1] - t[0]) if len(t) else 0.0
    if len(t) < MIN_SAMPLES or duration < MIN_DURATION_S:
        raise UserError("only %d gyro samples over %.2f s; hold the sensor still for at least %.0f s "
                        "(%d samples)" % (len(t), duration, MIN_DURATION_S, MIN_SAMPLES))
    if not (np.isfinite(gyr).all() and np.isfinite(acc).all()):
        raise UserError("gyro or accelerometer data contain NaN or infinite values")
    if np.any(np.diff(t) <= 0):
        raise UserError("time stamps must increase from sample to sample")
    saturated = np.abs(gyr) >= 0.995 * full_scale_rad_s
    if saturated.any():
        raise UserError("%d gyro samples are saturated (the full scale is %.0f deg/s): the sensor was "
                        "moved hard; hold it still"
                        % (int(saturated.any(axis=1).sum()), np.degrees(full_scale_rad_s)))
    turned, tilted = motion_deg(t, gyr, acc)
    if turned > turn_limit_deg or tilted > tilt_limit_deg:
        raise UserError("the sensor moved while the gyro bias was measured: it turned %.2f deg (limit %.2g) "
                        "and tilted %.2f deg (limit %.2g); hold it still and measure again"
                        % (turned, turn_limit_deg, tilted, tilt_limit_deg))
    bias = gyr.mean(axis=0)
    quality = {
        "samples": int(len(t)),
        "duration_s": duration,
        "noise_std_rad_s": [float(v) for v in gyr.std(axis=0)],
        "bias_uncertainty_rad_s": [float(v) for v in gyr.std(axis=0) / np.sqrt(len(t))],
        "turned_deg": turned,
        "tilted_deg": tilted,
    }
    return GyroBias(bias, quality)
