"""MPU-9250 error model: what the chip reports for the true motion of the body.

Chain, per sample:
  body truth -> chip axes (mounting misalignment) -> scale, bias (gyro bias with random walk), white
  noise -> magnetometer hard/soft iron (chip axes) and the AK8963 axis swap -> 16-bit quantization at the
  configured full scale (saturating) -> counts.
`chip_values` stops before quantization (an emulated chip quantizes itself); `counts` quantizes;
`sample` converts the counts back to SI in the body frame, as a driver would, with nominal alignment.
Noise per sample: density * sqrt(rate / 2) (the output band up to Nyquist). Deterministic from the seed.
"""

import math

import numpy as np

from sbmb.core.messages import ImuSample
from sbmb.hal.imu_frames import (
    ACCEL_LSB_PER_G,
    G_M_S2,
    GYRO_LSB_PER_DPS,
    MAG_MAX_COUNTS,
    MAG_UT_PER_LSB_16BIT,
    ak8963_to_chip,
    chip_to_ak8963,
    rotate,
)

DEG = math.pi / 180.0
_NOISE_BLOCK = 1024


def rotation_xyz(angles_rad):
    """Rotation matrix Rz(c) Ry(b) Rx(a): the chip's axes in the body frame for mounting errors (a, b, c) [rad]."""
    a, b, c = angles_rad
    ca, sa, cb, sb, cc, sc = math.cos(a), math.sin(a), math.cos(b), math.sin(b), math.cos(c), math.sin(c)
    return (
        (cc * cb, cc * sb * sa - sc * ca, cc * sb * ca + sc * sa),
        (sc * cb, sc * sb * sa + cc * ca, sc * sb * ca - cc * sa),
        (-sb, cb * sa, cb * ca),
    )


def _transpose(m):
    return tuple(tuple(m[j][i] for j in range(3)) for i in range(3))


def _clip16(value):
    n = int(round(value))
    return -32768 if n < -32768 else 32767 if n > 32767 else n


class ImuErrorModel:
    """Sensor errors of one simulated MPU-9250, from the [imu] and [sensor_model] config sections.

    ideal=True gives a perfect sensor (no noise, bias, scale, misalignment or iron; quantization kept).
    """

    def __init__(self, params, rate_hz, seed=0, ideal=False):
        imu, m = params.imu, params.sensor_model
        self.accel_full_scale_g = imu.accel_full_scale_g
        self.gyro_full_scale_dps = imu.gyro_full_scale_dps
        self._accel_lsb = ACCEL_LSB_PER_G[imu.accel_full_scale_g] / G_M_S2  # counts per m/s^2
        self._gyro_lsb = GYRO_LSB_PER_DPS[imu.gyro_full_scale_dps] / DEG  # counts per rad/s
        self._rng = np.random.Generator(np.random.PCG64(seed))
        self._noise = []
        dt = 1.0 / rate_hz
        band = math.sqrt(rate_hz / 2.0)
        k = 0.0 if ideal else 1.0
        self.accel_noise_m_s2 = k * m.accel_noise_ug_per_rt_hz * 1e-6 * G_M_S2 * band
        self.gyro_noise_rad_s = k * m.gyro_noise_dps_per_rt_hz * DEG * band
        self.mag_noise_ut = k * m.mag_noise_ut
        self.gyro_bias_rad_s = [k * b * DEG for b in m.gyro_bias_dps]
        self.gyro_walk_rad_s = k * m.gyro_bias_walk_dps_per_rt_s * DEG * math.sqrt(dt)
        self.accel_bias_m_s2 = tuple(k * b for b in m.accel_bias_m_s2)
        self.accel_scale = tuple(1.0 + k * (s - 1.0) for s in m.accel_scale)
        self.body_to_chip = _transpose(rotation_xyz(tuple(k * a * DEG for a in m.misalignment_deg)))
        self.mag_hard_iron_ut = tuple(k * h for h in m.mag_hard_iron_ut)
        eye = ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0))
        self.mag_soft_iron = tuple(
            tuple(eye[i][j] + k * (m.mag_soft_iron[i][j] - eye[i][j]) for j in range(3)) for i in range(3)
        )
        self.mag_field_ned_ut = m.mag_field_ut

    def _normals(self):
        if not self._noise:
            self._noise = self._rng.standard_normal((_NOISE_BLOCK, 12)).tolist()
        return self._noise.pop()

    def chip_values(self, gyr_body, acc_body, mag_body):
        """Noisy, unquantized (gyr [rad/s], acc [m/s^2]) in chip axes and mag [uT] in AK8963 axes."""
        n = self._normals()
        bias = self.gyro_bias_rad_s
        for i in range(3):
            bias[i] += self.gyro_walk_rad_s * n[9 + i]
        g = rotate(self.body_to_chip, gyr_body)
        a = rotate(self.body_to_chip, acc_body)
        mg = rotate(self.body_to_chip, mag_body)
        gyr = tuple(g[i] + bias[i] + self.gyro_noise_rad_s * n[i] for i in range(3))
        acc = tuple(
            self.accel_scale[i] * a[i] + self.accel_bias_m_s2[i] + self.accel_noise_m_s2 * n[3 + i] for i in range(3)
        )
        soft = rotate(self.mag_soft_iron, mg)
        mag = tuple(soft[i] + self.mag_hard_iron_ut[i] + self.mag_noise_ut * n[6 + i] for i in range(3))
        return gyr, acc, chip_to_ak8963(mag)

    def counts(self, gyr_chip, acc_chip, mag_ak):
        """16-bit counts; the magnetometer's overflow flag is set beyond its measurement range."""
        gyr = tuple(_clip16(v * self._gyro_lsb) for v in gyr_chip)
        acc = tuple(_clip16(v * self._accel_lsb) for v in acc_chip)
        mag_raw = tuple(int(round(v / MAG_UT_PER_LSB_16BIT)) for v in mag_ak)
        overflow = any(abs(v) > MAG_MAX_COUNTS for v in mag_raw)
        mag = tuple(max(-MAG_MAX_COUNTS, min(MAG_MAX_COUNTS, v)) for v in mag_raw)
        return gyr, acc, mag, overflow

    def sample(self, t_s, gyr_body, acc_body, mag_body):
        """An ImuSample in SI units and body axes (nominal alignment), as a driver would deliver it."""
        gyr_c, acc_c, mag_c, overflow = self.counts(*self.chip_values(gyr_body, acc_body, mag_body))
        gyr = tuple(v / self._gyro_lsb for v in gyr_c)
        acc = tuple(v / self._accel_lsb for v in acc_c)
        mag = None if overflow else ak8963_to_chip(tuple(v * MAG_UT_PER_LSB_16BIT for v in mag_c))
        return ImuSample(t_s, gyr, acc, mag)


def body_kinematics(lean_rad, lean_rate_rad_s, lean_acc_rad_s2, height_m, g_m_s2, mag_field_ned_ut):
    """True (gyr, specific force, mag) in the body frame of an IMU at height_m above the contact line.

    The frame leans about the contact line (body x, heading north): the IMU sees gravity plus the
    tangential (height * lean'') and centripetal (height * lean'^2) acceleration of its circle:
        f_body = (0, h lean'' - g sin(lean), h lean'^2 - g cos(lean))
    """
    s, c = math.sin(lean_rad), math.cos(lean_rad)
    gyr = (lean_rate_rad_s, 0.0, 0.0)
    acc = (0.0, height_m * lean_acc_rad_s2 - g_m_s2 * s, height_m * lean_rate_rad_s ** 2 - g_m_s2 * c)
    mn, me, md = mag_field_ned_ut
    mag = (mn, c * me + s * md, -s * me + c * md)
    return gyr, acc, mag
