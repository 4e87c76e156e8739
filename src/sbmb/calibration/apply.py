"""Applying a calibration in the loop (MicroPython-safe: floats, tuples, `json`, no numpy).

gyr = raw_gyr - bias                      [rad/s]
acc = M (raw_acc - B)                     [m/s^2]  thesis eq. 4.3 (Magneto's B and M)
mag = A (raw_mag - b)                     [uT]     thesis eq. 4.4 (magcal's A and b)

All vectors are in the body frame FRD, the frame `board.imu.read()` reports. A calibration file
(see `sbmb.calibration.calfile`) holds any of the three sections; a missing one means "no correction".
"""

import json

from sbmb.core.messages import ImuSample
from sbmb import checks
from sbmb.errors import ConfigError

FILE_FORMAT = "sbmb-calibration"
FILE_VERSION = 1

ZERO = (0.0, 0.0, 0.0)
IDENTITY = ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0))


def _affine(matrix, raw, offset):
    """matrix (raw - offset) for 3-vectors, summed left to right."""
    d0 = raw[0] - offset[0]
    d1 = raw[1] - offset[1]
    d2 = raw[2] - offset[2]
    r0, r1, r2 = matrix
    return (
        r0[0] * d0 + r0[1] * d1 + r0[2] * d2,
        r1[0] * d0 + r1[1] * d1 + r1[2] * d2,
        r2[0] * d0 + r2[1] * d1 + r2[2] * d2,
    )


class Calibration:
    """Corrections for one IMU: gyro bias [rad/s], accelerometer B [m/s^2] and M, magnetometer b [uT] and
    A."""

    def __init__(self, gyro_bias=ZERO, acc_bias=ZERO, acc_matrix=IDENTITY, mag_bias=ZERO,
                 mag_matrix=IDENTITY, sensor=None):
        self.gyro_bias = gyro_bias
        self.acc_bias = acc_bias
        self.acc_matrix = acc_matrix
        self.mag_bias = mag_bias
        self.mag_matrix = mag_matrix
        self.sensor = sensor

    def apply(self, sample):
        """Returns a new ImuSample with the corrections applied (mag stays None when absent)."""
        g = sample.gyr
        b = self.gyro_bias
        gyr = (g[0] - b[0], g[1] - b[1], g[2] - b[2])
        acc = _affine(self.acc_matrix, sample.acc, self.acc_bias)
        mag = None
        if sample.mag is not None:
            mag = _affine(self.mag_matrix, sample.mag, self.mag_bias)
        return ImuSample(sample.t, gyr, acc, mag, sample.flags)


# The largest correction a calibration may hold: a gyro bias [rad/s] at the 2000 deg/s range, an
# accelerometer offset [m/s^2] at 16 g, a magnetometer offset [uT] at the AK8963's 4912 uT; matrices
# whose elements stay within MATRIX_ELEMENT_MAX and whose determinant lies in DETERMINANT_RANGE (a
# scale error of 10x either way: beyond it the file is not a calibration of this sensor).
VECTOR_MAX = {"bias_rad_s": 35.0, "B_m_s2": 157.0, "b_ut": 4912.0}
MATRIX_ELEMENT_MAX = 10.0
DETERMINANT_RANGE = (1e-3, 1e3)


def _vector(section, key, where):
    if key not in section:
        raise ConfigError("%s: missing field %r" % (where, key))
    v = checks.numbers(section[key], 3, "%s.%s" % (where, key))
    limit = VECTOR_MAX[key]
    if max(abs(x) for x in v) > limit:
        raise ConfigError("%s.%s = %r is out of range: expected each within +-%g" % (where, key, v, limit))
    return v


def _matrix(section, key, where):
    if key not in section:
        raise ConfigError("%s: missing field %r" % (where, key))
    value = section[key]
    where = "%s.%s" % (where, key)
    rows = checks.matrix(value, 3, 3, where)
    (a, b, c), (d, e, f), (g, h, i) = rows
    if max(abs(x) for row in rows for x in row) > MATRIX_ELEMENT_MAX:
        raise ConfigError("%s: an element is out of range: expected each within +-%g"
                          % (where, MATRIX_ELEMENT_MAX))
    det = a * (e * i - f * h) - b * (d * i - f * g) + c * (d * h - e * g)
    lo, hi = DETERMINANT_RANGE
    if not lo <= det <= hi:
        raise ConfigError("%s: matrix has determinant %.3g; a correction matrix must be invertible, keep the "
                          "axes' handedness and scale by less than 10x (determinant %g ... %g)"
                          % (where, det, lo, hi))
    return rows


def _section(data, name, where):
    section = data.get(name)
    if section is None:
        return None
    if not isinstance(section, dict):
        raise ConfigError("%s: field %r must be an object, got %r" % (where, name, section))
    return section


def calibration_from_dict(data, source="calibration", sensor=None):
    """Builds a Calibration from the decoded file contents; `source` names the file in errors.

    `sensor`: the identity of the IMU it will be applied to; a file for another sensor is refused.
    """
    if not isinstance(data, dict):
        raise ConfigError("%s: expected a JSON object at the top level" % source)
    if data.get("format") != FILE_FORMAT:
        raise ConfigError("%s: field 'format' is %r, expected %r (not a calibration file?)"
                          % (source, data.get("format"), FILE_FORMAT))
    version = data.get("version")
    if version != FILE_VERSION or isinstance(version, bool):
        raise ConfigError("%s: calibration file version %r is unknown; this sbmb reads version %d"
                          % (source, version, FILE_VERSION))
    file_sensor = data.get("sensor")
    if not isinstance(file_sensor, str) or not file_sensor:
        raise ConfigError("%s: field 'sensor' must name the sensor (a non-empty string), got %r"
                          % (source, file_sensor))
    if sensor is not None and file_sensor != sensor:
        raise ConfigError("%s: this calibration is for sensor %r, not for %r; calibrate this sensor "
                          "(sbmb calibrate) or pass the file meant for it" % (source, file_sensor, sensor))
    cal = Calibration(sensor=file_sensor)
    gyro = _section(data, "gyro", source)
    if gyro is not None:
        cal.gyro_bias = _vector(gyro, "bias_rad_s", source + ": gyro")
    accel = _section(data, "accel", source)
    if accel is not None:
        cal.acc_bias = _vector(accel, "B_m_s2", source + ": accel")
        cal.acc_matrix = _matrix(accel, "M", source + ": accel")
    mag = _section(data, "mag", source)
    if mag is not None:
        cal.mag_bias = _vector(mag, "b_ut", source + ": mag")
        cal.mag_matrix = _matrix(mag, "A", source + ": mag")
    if gyro is None and accel is None and mag is None:
        raise ConfigError("%s: holds no 'gyro', 'accel' or 'mag' section" % source)
    return cal


def load_calibration(path, sensor=None):
    """Reads a calibration file; raises ConfigError naming the file and what is wrong."""
    try:
        with open(path) as f:
            text = f.read()
    except (OSError, ValueError) as exc:  # ValueError: not UTF-8
        raise ConfigError("%s: cannot read calibration file (%s)" % (path, exc))
    try:
        data = json.loads(text)
    except (ValueError, RuntimeError) as exc:  # RuntimeError: nested too deeply (RecursionError)
        raise ConfigError("%s: corrupt calibration file, not valid JSON (%s)" % (path, exc))
    return calibration_from_dict(data, path, sensor)
