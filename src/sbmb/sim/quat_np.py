"""Quaternion arrays for the offline benchmarks (numpy): (..., 4) arrays, (w, x, y, z), Hamilton product.

The runtime's scalar version is sbmb.fusion.quaternion; these are its vectorised twins for data sets.
"""

import math

import numpy as np

S = math.sqrt(0.5)
Q_NED_ENU = np.array([0.0, S, S, 0.0])  # ENU world -> NED world: q_ned = Q_NED_ENU * q_enu
Q_NED_NWU = np.array([0.0, 1.0, 0.0, 0.0])  # NWU world -> NED world


def multiply(a, b):
    """a * b, broadcast over leading axes (one of them may be a single quaternion)."""
    aw, ax, ay, az = np.moveaxis(np.asarray(a, dtype=float), -1, 0)
    bw, bx, by, bz = np.moveaxis(np.asarray(b, dtype=float), -1, 0)
    return np.stack([aw * bw - ax * bx - ay * by - az * bz, aw * bx + ax * bw + ay * bz - az * by,
                     aw * by - ax * bz + ay * bw + az * bx, aw * bz + ax * by - ay * bx + az * bw], axis=-1)


def conjugate(q):
    return q * np.array([1.0, -1.0, -1.0, -1.0])


def normalized(q):
    return q / np.linalg.norm(q, axis=-1, keepdims=True)


def from_euler(roll, pitch, yaw):
    """qz(yaw) qy(pitch) qx(roll), Euler ZYX [rad]."""
    cr, sr = np.cos(roll / 2), np.sin(roll / 2)
    cp, sp = np.cos(pitch / 2), np.sin(pitch / 2)
    cy, sy = np.cos(yaw / 2), np.sin(yaw / 2)
    return np.stack([cy * cp * cr + sy * sp * sr, cy * cp * sr - sy * sp * cr,
                     cy * sp * cr + sy * cp * sr, sy * cp * cr - cy * sp * sr], axis=-1)


def to_euler(q):
    """(..., 3) roll, pitch, yaw [rad], Euler ZYX."""
    w, x, y, z = np.moveaxis(q, -1, 0)
    roll = np.arctan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y))
    pitch = np.arcsin(np.clip(2 * (w * y - x * z), -1.0, 1.0))
    yaw = np.arctan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
    return np.stack([roll, pitch, yaw], axis=-1)


def from_rotvec(r):
    angle = np.linalg.norm(r, axis=-1, keepdims=True)
    safe = np.where(angle > 1e-15, angle, 1.0)
    return np.concatenate([np.cos(angle / 2), r * np.where(angle > 1e-15, np.sin(angle / 2) / safe, 0.5)],
                          axis=-1)


def to_rotvec(q):
    q = np.where(q[..., :1] < 0, -q, q)
    s = np.linalg.norm(q[..., 1:], axis=-1, keepdims=True)
    k = np.where(s > 1e-15, 2 * np.arctan2(s, q[..., :1]) / np.where(s > 1e-15, s, 1.0), 2.0)
    return q[..., 1:] * k


def to_matrix(q):
    """(..., 3, 3) rotation matrices (body -> world)."""
    w, x, y, z = np.moveaxis(q, -1, 0)
    return np.stack([
        np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)], -1),
        np.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)], -1),
        np.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], -1)], -2)


def gyro_from_path(q, rate_hz):
    """Body rates [rad/s] that carry q[k-1] exactly to q[k] (the first sample repeats the second's)."""
    rel = multiply(conjugate(q[:-1]), q[1:])
    return np.vstack([to_rotvec(rel[:1]), to_rotvec(rel)]) * rate_hz


def continuous_sign(q):
    """q with each row's sign chosen to follow the previous row (cosmetic; same rotations)."""
    q = q.copy()
    signs = np.sign(np.sum(q[1:] * q[:-1], axis=1))
    q[1:] *= np.cumprod(np.where(signs == 0, 1.0, signs))[:, None]
    return q
