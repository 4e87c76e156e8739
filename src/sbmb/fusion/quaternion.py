"""Quaternion helpers: (w, x, y, z) tuples, body->world (FRD->NED), Euler ZYX (yaw, pitch, roll) [rad].

MicroPython-safe: floats, tuples, math.
"""

import math

# |sin(pitch)| at or above this counts as gimbal lock (pitch within ~0.08 deg of +-90 deg).
GIMBAL_LOCK_SIN = 0.999999
_INF = float("inf")  # made once, not in every normalize


def multiply(a, b):
    """Hamilton product a * b."""
    aw, ax, ay, az = a
    bw, bx, by, bz = b
    return (aw * bw - ax * bx - ay * by - az * bz,
            aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw)


def conjugate(q):
    """Inverse of a unit quaternion."""
    return (q[0], -q[1], -q[2], -q[3])


def normalize(q):
    """q scaled to unit norm; the identity for a zero or non-finite quaternion."""
    n = math.sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3])
    if not (n > 0.0) or n == _INF:
        return (1.0, 0.0, 0.0, 0.0)
    return (q[0] / n, q[1] / n, q[2] / n, q[3] / n)


def from_rotation_vector(rx, ry, rz):
    """exp of a rotation vector [rad]: rotation by |r| about r/|r| (exact, no small-angle shortcut)."""
    angle = math.sqrt(rx * rx + ry * ry + rz * rz)
    if angle < 1e-12:
        return normalize((1.0, 0.5 * rx, 0.5 * ry, 0.5 * rz))
    s = math.sin(0.5 * angle) / angle
    return (math.cos(0.5 * angle), rx * s, ry * s, rz * s)


def to_rotation_vector(q):
    """log of a unit quaternion: rotation vector [rad] with angle in [0, pi]."""
    w, x, y, z = q
    if w < 0.0:
        w, x, y, z = -w, -x, -y, -z
    s = math.sqrt(x * x + y * y + z * z)
    if s < 1e-12:
        return (2.0 * x, 2.0 * y, 2.0 * z)
    k = 2.0 * math.atan2(s, w) / s
    return (x * k, y * k, z * k)


def integrate_gyro(q, gx, gy, gz, dt):
    """q advanced by a body rate (gx, gy, gz) [rad/s] held constant for dt [s]: q * exp(w dt)."""
    return normalize(multiply(q, from_rotation_vector(gx * dt, gy * dt, gz * dt)))


def rotate(q, v):
    """v from body to world: q v q*."""
    w, x, y, z = q
    vx, vy, vz = v
    # t = 2 (q_vec x v); v' = v + w t + q_vec x t
    tx = 2.0 * (y * vz - z * vy)
    ty = 2.0 * (z * vx - x * vz)
    tz = 2.0 * (x * vy - y * vx)
    return (vx + w * tx + y * tz - z * ty,
            vy + w * ty + z * tx - x * tz,
            vz + w * tz + x * ty - y * tx)


def rotate_inverse(q, v):
    """v from world to body: q* v q."""
    return rotate(conjugate(q), v)


def to_euler(q):
    """(roll, pitch, yaw) [rad], Euler ZYX, from a unit quaternion.

    At gimbal lock (|pitch| = 90 deg, within GIMBAL_LOCK_SIN) roll and yaw are not separable:
    roll is returned as 0 and the whole rotation about the vertical goes into yaw.
    """
    w, x, y, z = q
    sin_pitch = 2.0 * (w * y - x * z)
    if sin_pitch >= GIMBAL_LOCK_SIN or sin_pitch <= -GIMBAL_LOCK_SIN:
        pitch = math.copysign(0.5 * math.pi, sin_pitch)
        # roll = 0: R = Rz(yaw) Ry(+-90 deg), so R01 = -sin(yaw), R11 = cos(yaw).
        yaw = math.atan2(-2.0 * (x * y - w * z), 1.0 - 2.0 * (x * x + z * z))
        return (0.0, pitch, yaw)
    roll = math.atan2(2.0 * (w * x + y * z), 1.0 - 2.0 * (x * x + y * y))
    pitch = math.asin(sin_pitch)
    yaw = math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))
    return (roll, pitch, yaw)


def from_euler(roll, pitch, yaw):
    """Unit quaternion from Euler ZYX angles [rad]: qz(yaw) * qy(pitch) * qx(roll)."""
    cr, sr = math.cos(0.5 * roll), math.sin(0.5 * roll)
    cp, sp = math.cos(0.5 * pitch), math.sin(0.5 * pitch)
    cy, sy = math.cos(0.5 * yaw), math.sin(0.5 * yaw)
    return (cy * cp * cr + sy * sp * sr,
            cy * cp * sr - sy * sp * cr,
            cy * sp * cr + sy * cp * sr,
            sy * cp * cr - cy * sp * sr)


def heading_from_mag(roll, pitch, mx, my, mz):
    """Tilt-compensated magnetic heading [rad] (appendix V), NED: 0 when x points to magnetic north.

    The body field is levelled by roll and pitch; heading = atan2(-Yh, Xh). (The thesis's appendix V
    formula has the signs of its own axis convention; these are the FRD/NED ones.)
    """
    cr, sr = math.cos(roll), math.sin(roll)
    cp, sp = math.cos(pitch), math.sin(pitch)
    xh = mx * cp + (my * sr + mz * cr) * sp
    yh = my * cr - mz * sr
    return math.atan2(-yh, xh)


def to_matrix(q):
    """Rotation matrix (body->world) of a unit quaternion, row-major 9-tuple."""
    w, x, y, z = q
    xx, yy, zz = x * x, y * y, z * z
    xy, xz, yz = x * y, x * z, y * z
    wx, wy, wz = w * x, w * y, w * z
    return (1.0 - 2.0 * (yy + zz), 2.0 * (xy - wz), 2.0 * (xz + wy),
            2.0 * (xy + wz), 1.0 - 2.0 * (xx + zz), 2.0 * (yz - wx),
            2.0 * (xz - wy), 2.0 * (yz + wx), 1.0 - 2.0 * (xx + yy))


def from_acc_mag(acc, mag):
    """Orientation (body->world NED) from specific force acc [m/s^2] and field mag [uT] (or None: yaw 0)."""
    roll = math.atan2(-acc[1], -acc[2])
    pitch = math.atan2(acc[0], math.sqrt(acc[1] * acc[1] + acc[2] * acc[2]))
    yaw = 0.0 if mag is None else heading_from_mag(roll, pitch, mag[0], mag[1], mag[2])
    return from_euler(roll, pitch, yaw)


def wrap_angle(angle):
    """angle [rad] wrapped into [-pi, pi)."""
    return (angle + math.pi) % (2.0 * math.pi) - math.pi
