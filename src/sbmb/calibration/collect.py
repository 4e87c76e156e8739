"""Turning a stream of ImuSamples into calibration data, with feedback on what to do next.

A collector takes samples one at a time (`add(sample)`), says how far it is (`progress()`, 0..1),
what the person holding the sensor should do (`advice()`: "hold still", "rotate about X", ...),
when it has enough (`done()`), and fits (`fit()`). The same collectors read a recorded log.
"""

import numpy as np

from sbmb.calibration.ellipsoid import fit_accelerometer, fit_magnetometer
from sbmb.calibration.gyro_bias import estimate_gyro_bias
from sbmb.calibration.quality import coverage_pct, missing_motion
from sbmb.errors import UserError

STILL_RATE_RAD_S = 0.1        # |gyr| below this (5.7 deg/s, above any turn-on bias) counts as still
STILL_ACC_M_S2 = 0.3          # ... and the accelerometer within this of the pose's running mean
POSE_HOLD_S = 1.0             # a pose is the mean of this long a still stretch
NEW_POSE_DEG = 10.0           # poses closer than this to an earlier one are not new
MAG_BLOCK = 10                # magnetometer samples averaged into one point (as MATLAB's 10-sample reads)
MAG_COVERAGE_PCT = 90.0       # mag collection is done at this sphere coverage ...
MAG_MIN_BLOCKS = 200          # ... and this many points


class GyroCollector:
    """Records `duration_s` from the first still sample on; fit() refuses if it moved after that."""

    def __init__(self, duration_s=5.0):
        self.duration_s = duration_s
        self.t, self.gyr, self.acc = [], [], []

    def add(self, sample):
        if not self.t and float(np.linalg.norm(sample.gyr)) >= STILL_RATE_RAD_S:
            return
        self.t.append(sample.t)
        self.gyr.append(sample.gyr)
        self.acc.append(sample.acc)

    def elapsed_s(self):
        return self.t[-1] - self.t[0] if self.t else 0.0

    def progress(self):
        return min(self.elapsed_s() / self.duration_s, 1.0)

    def advice(self):
        return "hold still" if self.t else "set the sensor down and hold still"

    def done(self):
        return self.elapsed_s() >= self.duration_s

    def fit(self):
        return estimate_gyro_bias(self.t, self.gyr, self.acc)


class PoseDetector:
    """Finds static poses: stretches of POSE_HOLD_S with no rotation and a steady accelerometer."""

    def __init__(self):
        self.poses = []          # mean accelerometer of each pose (x, y, z) [m/s^2]
        self._still = []
        self._t0 = None
        self.captured = False    # the current still stretch already gave a pose
        self.repeated = False    # ... but it was one already seen

    def add(self, sample):
        """True while the sensor is still."""
        acc = np.asarray(sample.acc, float)
        still = float(np.linalg.norm(sample.gyr)) < STILL_RATE_RAD_S
        if still and self._still:
            still = float(np.abs(acc - np.mean(self._still, axis=0)).max()) < STILL_ACC_M_S2
        if not still:
            self._still, self._t0 = [], None
            self.captured = self.repeated = False
            return False
        if self._t0 is None:
            self._t0 = sample.t
        self._still.append(acc)
        if not self.captured and sample.t - self._t0 >= POSE_HOLD_S:
            self.captured = True
            self._capture(np.mean(self._still, axis=0))
        return True

    def _capture(self, pose):
        direction = pose / np.linalg.norm(pose)
        for earlier in self.poses:
            cosine = direction @ earlier / np.linalg.norm(earlier)
            if cosine > np.cos(np.radians(NEW_POSE_DEG)):
                self.repeated = True
                return
        self.poses.append(pose)


class AccelCollector:
    """Collects `poses` static orientations, then fits B and M."""

    def __init__(self, poses=24, kind="full", gravity_m_s2=9.81, full_scale_m_s2=None):
        self.target = poses
        self.kind = kind
        self.gravity_m_s2 = gravity_m_s2
        self.full_scale_m_s2 = full_scale_m_s2
        self.detector = PoseDetector()
        self._still = False

    def add(self, sample):
        self._still = self.detector.add(sample)

    def progress(self):
        return min(len(self.detector.poses) / self.target, 1.0)

    def advice(self):
        poses = self.detector.poses
        if self._still and not self.detector.captured:
            return "hold still"
        if self.detector.repeated:
            return "seen this orientation already: turn to a new one"
        hint = missing_motion(poses, "up") if poses else None
        return "turn to a new orientation and hold still" + (" (%s)" % hint if hint else "")

    def done(self):
        return len(self.detector.poses) >= self.target

    def fit(self):
        kwargs = {} if self.full_scale_m_s2 is None else {"full_scale_m_s2": self.full_scale_m_s2}
        return fit_accelerometer(np.array(self.detector.poses).reshape(-1, 3), self.kind, self.gravity_m_s2,
                                 **kwargs)


class MagCollector:
    """Averages blocks of MAG_BLOCK samples while the sensor turns; done at MAG_COVERAGE_PCT coverage."""

    def __init__(self, kind="auto", full_scale_ut=None):
        self.kind = kind
        self.full_scale_ut = full_scale_ut
        self.points = []
        self._block = []
        self._coverage = 0.0
        self._progress = 0.0

    def add(self, sample):
        if sample.mag is None:
            return
        self._block.append(sample.mag)
        if len(self._block) == MAG_BLOCK:
            self.points.append(np.mean(self._block, axis=0))
            self._block = []
            if len(self.points) >= 2:
                self._coverage = coverage_pct(self._directions())

    def _directions(self):
        """Points about the centre of their bounding box (a hard-iron guess before any fit)."""
        p = np.array(self.points)
        return p - (p.max(axis=0) + p.min(axis=0)) / 2.0

    def coverage(self):
        return self._coverage

    def progress(self):
        """Never goes back, though the coverage estimate may (its centre moves as points come in)."""
        now = min(self.coverage() / MAG_COVERAGE_PCT, len(self.points) / MAG_MIN_BLOCKS, 1.0)
        self._progress = max(self._progress, now)
        return self._progress

    def advice(self):
        if len(self.points) < 2:
            return "turn the sensor slowly through every orientation"
        return missing_motion(self._directions()) or "keep turning through orientations not yet covered"

    def done(self):
        return len(self.points) >= MAG_MIN_BLOCKS and self.coverage() >= MAG_COVERAGE_PCT

    def fit(self):
        kwargs = {} if self.full_scale_ut is None else {"full_scale_ut": self.full_scale_ut}
        return fit_magnetometer(np.array(self.points).reshape(-1, 3), self.kind, **kwargs)


def collect(imu, clock, collector, rate_hz, limit_s, report=None):
    """Reads `imu` at `rate_hz` on `clock` until the collector is done or `limit_s` passes.

    `report(collector)` is called after every sample (progress display). Returns the collector;
    running out of time is a UserError carrying the collector's advice.
    """
    period_us = int(round(1e6 / rate_hz))
    start_us = deadline_us = clock.now_us()
    while not collector.done():
        if clock.now_us() - start_us > limit_s * 1e6:
            raise UserError("not enough calibration data after %.0f s (%.0f%% done): %s"
                            % (limit_s, 100 * collector.progress(), collector.advice()))
        collector.add(imu.read())
        if report is not None:
            report(collector)
        deadline_us += period_us
        clock.sleep_until_us(deadline_us)
    return collector
