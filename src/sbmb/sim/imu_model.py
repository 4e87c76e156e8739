"""MPU-9250 error model: what the chip reports for the true motion of the body.

Chain, per sample:
  body truth -> chip axes (the 90-degree mounting, `mounting`, then the small misalignment) -> scale, bias
  (gyro bias with random walk), white noise -> magnetometer hard/soft iron (chip axes) and the AK8963 axis
  swap -> 16-bit quantization at the configured full scale (saturating) -> counts.
`chip_values` stops before quantization (an emulated chip quantizes itself); `counts` quantizes;
`sample` converts the counts back to SI in the body frame as a driver would, through the configured
`alignment` (the board file's [imu] alignment: right when it equals the mounting), and flags clipped
axes (ImuSample.flags). Both alignments are parsed (sbmb.hal.alignment); None: the chip's axes are the
body's.
Noise per sample: density * sqrt(rate / 2) (the output band up to Nyquist). Deterministic from the seed.
"""

import math
import random

from sbmb.core.messages import ACC_CLIPPED, GYR_CLIPPED, ImuSample
from sbmb.hal.alignment import body_to_chip, chip_to_body
from sbmb.hal.imu_frames import (
    ACCEL_LSB_PER_G,
    COUNT_MAX,
    COUNT_MIN,
    G_M_S2,
    GYRO_LSB_PER_DPS,
    MAG_MAX_COUNTS,
    MAG_UT_PER_LSB_16BIT,
    ak8963_to_chip,
    chip_to_ak8963,
    clipped,
    rotate,
)

DEG = math.pi / 180.0
_TWO_PI = 2.0 * math.pi  # as random.Random.gauss scales its uniform draw


def rotation_xyz(angles_rad):
    """Rotation matrix Rz(c) Ry(b) Rx(a): the chip's axes in the body frame for mounting errors (a, b, c)
    [rad]."""
    a, b, c = angles_rad
    ca, sa, cb, sb, cc, sc = math.cos(a), math.sin(a), math.cos(b), math.sin(b), math.cos(c), math.sin(c)
    return (
        (cc * cb, cc * sb * sa - sc * ca, cc * sb * ca + sc * sa),
        (sc * cb, sc * sb * sa + cc * ca, sc * sb * ca - cc * sa),
        (-sb, cb * sa, cb * ca),
    )


def _transpose(m):
    return tuple(tuple(m[j][i] for j in range(3)) for i in range(3))


def _normal_pairs(rand):
    """12 standard normal draws from the uniform draws rand() gives, as random.Random.gauss makes them."""
    sqrt, log, cos, sin = math.sqrt, math.log, math.cos, math.sin
    out = []
    for _ in range(6):
        x2pi = rand() * _TWO_PI
        g2rad = sqrt(-2.0 * log(1.0 - rand()))
        out.append(0.0 + cos(x2pi) * g2rad)
        out.append(0.0 + sin(x2pi) * g2rad)
    return out


def _clip16(value):
    n = round(value)
    return COUNT_MIN if n < COUNT_MIN else COUNT_MAX if n > COUNT_MAX else n


class ImuErrorModel:
    """Sensor errors of one simulated MPU-9250, from the [imu] and [sensor_model] config sections.

    ideal=True gives a perfect sensor (no noise, bias, scale, misalignment or iron; quantization kept).
    `mounting`: how the chip truly sits on the frame; `alignment`: what the driver is told (both parsed).
    """

    def __init__(self, params, rate_hz, seed=0, ideal=False, mounting=None, alignment=None):
        imu, m = params.imu, params.sensor_model
        self.accel_full_scale_g = imu.accel_full_scale_g
        self.gyro_full_scale_dps = imu.gyro_full_scale_dps
        self._accel_lsb = ACCEL_LSB_PER_G[imu.accel_full_scale_g] / G_M_S2  # counts per m/s^2
        self._gyro_lsb = GYRO_LSB_PER_DPS[imu.gyro_full_scale_dps] / DEG  # counts per rad/s
        self._rng = random.Random(seed)
        k = 0.0 if ideal else 1.0
        self._densities = (k * m.accel_noise_ug_per_rt_hz * 1e-6 * G_M_S2,
                           k * m.gyro_noise_dps_per_rt_hz * DEG, k * m.gyro_bias_walk_dps_per_rt_s * DEG)
        self.set_rate_hz(rate_hz)
        self.mag_noise_ut = k * m.mag_noise_ut
        self.gyro_bias_rad_s = [k * b * DEG for b in m.gyro_bias_dps]
        self.accel_bias_m_s2 = tuple(k * b for b in m.accel_bias_m_s2)
        self.accel_scale = tuple(1.0 + k * (s - 1.0) for s in m.accel_scale)
        self.body_to_chip = _transpose(rotation_xyz(tuple(k * a * DEG for a in m.misalignment_deg)))
        self.mag_hard_iron_ut = tuple(k * h for h in m.mag_hard_iron_ut)
        eye = ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0))
        self.mag_soft_iron = tuple(
            tuple(eye[i][j] + k * (m.mag_soft_iron[i][j] - eye[i][j]) for j in range(3)) for i in range(3)
        )
        self.mag_field_ned_ut = m.mag_field_ut
        self.mounting = mounting
        self.alignment = alignment

    def set_rate_hz(self, rate_hz):
        """Per-sample noise and bias walk for samples taken at rate_hz (an emulated chip samples at 1 kHz)."""
        accel, gyro, walk = self._densities
        band = math.sqrt(rate_hz / 2.0)
        self.accel_noise_m_s2 = accel * band
        self.gyro_noise_rad_s = gyro * band
        self.gyro_walk_rad_s = walk * math.sqrt(1.0 / rate_hz)

    def set_noise_bands_hz(self, gyro_hz, accel_hz):
        """Per-sample white noise over these noise bandwidths [Hz] (sbmb.sim.timing: what one read sees)."""
        accel, gyro, _ = self._densities
        self.accel_noise_m_s2 = accel * math.sqrt(accel_hz)
        self.gyro_noise_rad_s = gyro * math.sqrt(gyro_hz)

    def _normals(self):
        """12 standard normal draws: the values random.Random.gauss(0, 1) gives, made in its pairs in one
        call (its per-draw method call is half the IMU model's time)."""
        rng = self._rng
        if rng.gauss_next is not None:  # a pair half used: only gauss itself continues it
            gauss = rng.gauss
            return [gauss(0.0, 1.0) for _ in range(12)]
        return _normal_pairs(rng.random)

    def chip_values(self, gyr_body, acc_body, mag_body):
        """Noisy, unquantized (gyr [rad/s], acc [m/s^2]) in chip axes and mag [uT] in AK8963 axes."""
        n = self._normals()
        bias, walk = self.gyro_bias_rad_s, self.gyro_walk_rad_s
        bias[0] += walk * n[9]
        bias[1] += walk * n[10]
        bias[2] += walk * n[11]
        mounting = self.mounting
        if mounting is not None:
            gyr_body, acc_body = body_to_chip(mounting, gyr_body), body_to_chip(mounting, acc_body)
            mag_body = body_to_chip(mounting, mag_body)
        g = rotate(self.body_to_chip, gyr_body)
        a = rotate(self.body_to_chip, acc_body)
        m = rotate(self.mag_soft_iron, rotate(self.body_to_chip, mag_body))
        sg, sa, sm = self.gyro_noise_rad_s, self.accel_noise_m_s2, self.mag_noise_ut
        scale, ab, hi = self.accel_scale, self.accel_bias_m_s2, self.mag_hard_iron_ut
        gyr = (g[0] + bias[0] + sg * n[0], g[1] + bias[1] + sg * n[1], g[2] + bias[2] + sg * n[2])
        acc = (scale[0] * a[0] + ab[0] + sa * n[3], scale[1] * a[1] + ab[1] + sa * n[4],
               scale[2] * a[2] + ab[2] + sa * n[5])
        mag = (m[0] + hi[0] + sm * n[6], m[1] + hi[1] + sm * n[7], m[2] + hi[2] + sm * n[8])
        return gyr, acc, chip_to_ak8963(mag)

    def counts(self, gyr_chip, acc_chip, mag_ak):
        """16-bit counts; the magnetometer's overflow flag is set beyond its measurement range."""
        kg, ka, km = self._gyro_lsb, self._accel_lsb, 1.0 / MAG_UT_PER_LSB_16BIT
        gyr = (_clip16(gyr_chip[0] * kg), _clip16(gyr_chip[1] * kg), _clip16(gyr_chip[2] * kg))
        acc = (_clip16(acc_chip[0] * ka), _clip16(acc_chip[1] * ka), _clip16(acc_chip[2] * ka))
        mag = (round(mag_ak[0] * km), round(mag_ak[1] * km), round(mag_ak[2] * km))
        overflow = max(abs(mag[0]), abs(mag[1]), abs(mag[2])) > MAG_MAX_COUNTS
        if overflow:
            mag = tuple(max(-MAG_MAX_COUNTS, min(MAG_MAX_COUNTS, v)) for v in mag)
        return gyr, acc, mag, overflow

    def sample(self, t_s, gyr_body, acc_body, mag_body):
        """An ImuSample in SI units and body axes (through the configured alignment), as a driver would
        deliver it."""
        gyr_c, acc_c, mag_c, overflow = self.counts(*self.chip_values(gyr_body, acc_body, mag_body))
        kg, ka, km = 1.0 / self._gyro_lsb, 1.0 / self._accel_lsb, MAG_UT_PER_LSB_16BIT
        gyr = (gyr_c[0] * kg, gyr_c[1] * kg, gyr_c[2] * kg)
        acc = (acc_c[0] * ka, acc_c[1] * ka, acc_c[2] * ka)
        mag = None if overflow else ak8963_to_chip((mag_c[0] * km, mag_c[1] * km, mag_c[2] * km))
        alignment = self.alignment
        if alignment is not None:
            gyr, acc = chip_to_body(alignment, gyr), chip_to_body(alignment, acc)
            mag = None if mag is None else chip_to_body(alignment, mag)
        flags = (ACC_CLIPPED if clipped(acc_c) else 0) | (GYR_CLIPPED if clipped(gyr_c) else 0)
        return ImuSample(t_s, gyr, acc, mag, flags)
