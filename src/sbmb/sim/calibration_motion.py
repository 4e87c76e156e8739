"""Calibration on the simulated board: the IMU carried through a motion script, as a person would.

The simulated bike only leans about its contact line, so calibration moves the sensor model
(`sbmb.sim.imu_model.ImuErrorModel`) directly: a script is a list of target orientations (roll,
pitch, yaw in degrees, ZYX), each reached by a constant-rate rotation in `move_s` seconds and then
held for `hold_s` seconds. The IMU sits at the centre of rotation: it senses the body rate, gravity
and the earth's field, with the model's errors and distortion.
"""

import bisect
import itertools
import math

import numpy as np

from sbmb.core.clock import VirtualClock
from sbmb.sim.imu_model import ImuErrorModel

# A distortion to try calibration with (`sbmb calibrate --board sim --demo-distortion`):
# accelerometer bias and scale, magnetometer hard and (symmetric) soft iron, in chip axes.
DEMO_DISTORTION = {
    "sensor_model__accel_bias_m_s2": [0.25, -0.18, 0.40],
    "sensor_model__accel_scale": [1.02, 0.985, 1.03],
    "sensor_model__mag_hard_iron_ut": [18.0, -32.0, 9.0],
    "sensor_model__mag_soft_iron": [[1.08, 0.04, -0.03], [0.04, 0.93, 0.05], [-0.03, 0.05, 1.01]],
}


def _rotation_zyx(roll, pitch, yaw):
    """Body-to-world rotation Rz(yaw) Ry(pitch) Rx(roll) [rad]."""
    cr, sr, cp, sp, cy, sy = (math.cos(roll), math.sin(roll), math.cos(pitch), math.sin(pitch), math.cos(yaw),
                              math.sin(yaw))
    rx = np.array([[1, 0, 0], [0, cr, -sr], [0, sr, cr]])
    ry = np.array([[cp, 0, sp], [0, 1, 0], [-sp, 0, cp]])
    rz = np.array([[cy, -sy, 0], [sy, cy, 0], [0, 0, 1]])
    return rz @ ry @ rx


def _exp(rotation_vector):
    """Rodrigues: the rotation matrix of a rotation vector [rad]."""
    angle = float(np.linalg.norm(rotation_vector))
    if angle < 1e-12:
        return np.eye(3)
    k = rotation_vector / angle
    kx = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.eye(3) + math.sin(angle) * kx + (1 - math.cos(angle)) * kx @ kx


def _log(rotation):
    """The rotation vector [rad] of a rotation matrix (a half turn picks one of its two axes)."""
    cosine = np.clip((np.trace(rotation) - 1.0) / 2.0, -1.0, 1.0)
    angle = math.acos(cosine)
    if angle < 1e-12:
        return np.zeros(3)
    if angle > math.pi - 1e-6:  # R = 2 k k^T - I: k from the largest column of (R + I) / 2
        kk = (rotation + np.eye(3)) / 2.0
        column = kk[:, int(np.argmax(np.diag(kk)))]
        return column / np.linalg.norm(column) * angle
    axis = np.array([rotation[2, 1] - rotation[1, 2], rotation[0, 2] - rotation[2, 0],
                     rotation[1, 0] - rotation[0, 1]])
    return axis / (2.0 * math.sin(angle)) * angle


class MotionScript:
    """Orientation and body rate over time from (roll_deg, pitch_deg, yaw_deg, move_s, hold_s) steps."""

    def __init__(self, steps):
        self._starts = []
        self._segments = []  # (t0, R0 body->world, body rate [rad/s])
        t = 0.0
        current = np.eye(3)
        for roll, pitch, yaw, move_s, hold_s in steps:
            target = _rotation_zyx(math.radians(roll), math.radians(pitch), math.radians(yaw))
            if move_s > 0:
                rate = _log(current.T @ target) / move_s
                self._add(t, current, rate)
                t += move_s
            current = target
            self._add(t, current, np.zeros(3))
            t += hold_s
        self.duration_s = t

    def _add(self, t0, rotation, rate):
        self._starts.append(t0)
        self._segments.append((t0, rotation, rate))

    def at(self, t_s):
        """(R body->world, body rate (x, y, z) [rad/s]) at time t_s."""
        i = max(bisect.bisect_right(self._starts, t_s) - 1, 0)
        t0, rotation, rate = self._segments[i]
        return rotation @ _exp(rate * (t_s - t0)), rate


def gyro_script(hold_s=5.0):
    """Set the sensor down slightly tilted and leave it."""
    return MotionScript([(3.0, -2.0, 30.0, 1.0, hold_s)])


def accel_script(move_s=1.0, hold_s=2.0):
    """26 static orientations: gravity along each face, edge and corner direction of a cube."""
    steps = []
    for d in itertools.product((-1, 0, 1), repeat=3):
        if d == (0, 0, 0):
            continue
        f = np.array(d, float) / np.linalg.norm(d)   # sensed specific force direction, body frame
        pitch = math.degrees(math.asin(f[0]))
        roll = math.degrees(math.atan2(-f[1], -f[2]))
        steps.append((roll, pitch, 0.0, move_s, hold_s))
    return MotionScript(steps)


def mag_script(step_s=2.0):
    """Full turns in quarter steps about the vertical at ten tilts, so the field sweeps the sphere."""
    tilts = [(0, 0), (60, 0), (120, 0), (180, 0), (-120, 0), (-60, 0), (0, 60), (0, -60), (90, 45),
             (-90, -45)]
    steps = []
    for roll, pitch in tilts:
        for quarter in range(5):
            steps.append((roll, pitch, 90.0 * quarter, step_s, 0.0))
    return MotionScript(steps)


SCRIPTS = {"gyro": gyro_script, "accel": accel_script, "mag": mag_script}


class ScriptedImu:
    """An IMU with `read() -> ImuSample` carried through a MotionScript as the clock advances."""

    def __init__(self, model, script, clock, g_m_s2, field_ned_ut):
        self.model = model
        self.script = script
        self.clock = clock
        self._gravity = np.array([0.0, 0.0, -g_m_s2])   # specific force at rest, world NED
        self._field = np.array(field_ned_ut, float)

    def read(self):
        t = self.clock.now_us() / 1e6
        rotation, rate = self.script.at(t)
        acc = rotation.T @ self._gravity
        mag = rotation.T @ self._field
        return self.model.sample(t, tuple(rate.tolist()), tuple(acc.tolist()), tuple(mag.tolist()))


def scripted_imu(params, sensor, seed=0, model=None):
    """(imu, clock, rate_hz, duration_s) for calibrating `sensor` (gyro, accel, mag) on the sim board;
    `model`: the board's sensor model (its mounting and alignment) instead of a new one from params."""
    rate_hz = params.loop.rate_hz
    clock = VirtualClock()
    script = SCRIPTS[sensor]()
    model = model if model is not None else ImuErrorModel(params, rate_hz, seed=seed)
    imu = ScriptedImu(model, script, clock, params.bike.g_m_s2, params.sensor_model.mag_field_ut)
    return imu, clock, rate_hz, script.duration_s
