"""MPU-9250 scale factors and axis conventions (MicroPython-safe).

The accelerometer and gyroscope share the chip's axes; the AK8963 magnetometer's axes differ:
x_mag = y_chip, y_mag = x_chip, z_mag = -z_chip. A board's alignment matrix maps chip axes to the body
frame (FRD): v_body = ALIGN * v_chip.
"""

import math

G_M_S2 = 9.80665
ACCEL_LSB_PER_G = {2: 16384.0, 4: 8192.0, 8: 4096.0, 16: 2048.0}
GYRO_LSB_PER_DPS = {250: 131.0, 500: 65.5, 1000: 32.8, 2000: 16.4}
MAG_UT_PER_LSB_16BIT = 0.15
MAG_MAX_COUNTS = 32760  # 16-bit AK8963 measurement range (+-4912 uT)


def ak8963_to_chip(m):
    """A vector in the AK8963's axes expressed in the accelerometer/gyro (chip) axes."""
    return (m[1], m[0], -m[2])


def chip_to_ak8963(v):
    """A vector in the chip axes expressed in the AK8963's axes (the inverse of ak8963_to_chip)."""
    return (v[1], v[0], -v[2])


def rotate(matrix, v):
    """matrix (3 rows of 3) times vector v."""
    r0, r1, r2 = matrix
    return (
        r0[0] * v[0] + r0[1] * v[1] + r0[2] * v[2],
        r1[0] * v[0] + r1[1] * v[1] + r1[2] * v[2],
        r2[0] * v[0] + r2[1] * v[1] + r2[2] * v[2],
    )


def accel_counts_to_m_s2(counts, full_scale_g):
    s = G_M_S2 / ACCEL_LSB_PER_G[full_scale_g]
    return (counts[0] * s, counts[1] * s, counts[2] * s)


def gyro_counts_to_rad_s(counts, full_scale_dps):
    s = math.pi / 180.0 / GYRO_LSB_PER_DPS[full_scale_dps]
    return (counts[0] * s, counts[1] * s, counts[2] * s)


def mag_counts_to_ut(counts, asa=(1.0, 1.0, 1.0)):
    """AK8963 16-bit counts to uT, with the fuse-ROM sensitivity adjustment factors asa."""
    s = MAG_UT_PER_LSB_16BIT
    return (counts[0] * s * asa[0], counts[1] * s * asa[1], counts[2] * s * asa[2])
