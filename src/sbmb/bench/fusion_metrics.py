"""Error metrics of `sbmb bench fusion` (numpy), as the BROAD publication defines them.

Error quaternion in the world frame: q_err = q_est * q_true^-1. Inclination error: angle between the
true and estimated vertical, 2 acos(sqrt(w^2 + z^2)); heading error: rotation about the vertical,
2 atan(|z / w|), after removing the constant heading offset between the two reference frames (the
circular mean of the signed heading error). Roll and pitch errors: differences of Euler ZYX angles.
"""

import numpy as np


def quat_multiply(a, b):
    aw, ax, ay, az = a.T
    bw, bx, by, bz = b.T
    return np.stack([aw * bw - ax * bx - ay * by - az * bz, aw * bx + ax * bw + ay * bz - az * by,
                     aw * by - ax * bz + ay * bw + az * bx, aw * bz + ax * by - ay * bx + az * bw], axis=1)


def euler_zyx(q):
    """(roll, pitch, yaw) [rad] per row."""
    w, x, y, z = q.T
    roll = np.arctan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y))
    pitch = np.arcsin(np.clip(2 * (w * y - x * z), -1.0, 1.0))
    yaw = np.arctan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
    return np.stack([roll, pitch, yaw], axis=1)


def _rms_deg(x):
    return float(np.degrees(np.sqrt(np.mean(x ** 2))))


def errors(q_est, q_true, mask):
    """dict of RMS errors [deg] over rows where mask is True (and the truth is finite)."""
    q_est = q_est / np.linalg.norm(q_est, axis=1, keepdims=True)
    ok = mask & np.all(np.isfinite(q_true), axis=1) & np.all(np.isfinite(q_est), axis=1)
    q_est, q_true = q_est[ok], q_true[ok] / np.linalg.norm(q_true[ok], axis=1, keepdims=True)
    inverse = q_true * np.array([1.0, -1.0, -1.0, -1.0])
    q_err = quat_multiply(q_est, inverse)
    signed_heading = 2 * np.arctan2(q_err[:, 3], q_err[:, 0])
    offset = np.arctan2(np.mean(np.sin(signed_heading)), np.mean(np.cos(signed_heading)))
    half = -0.5 * offset
    unrotate = np.array([np.cos(half), 0.0, 0.0, np.sin(half)])
    q_err = quat_multiply(np.tile(unrotate, (len(q_err), 1)), q_err)
    heading = 2 * np.arctan(np.abs(q_err[:, 3] / q_err[:, 0]))
    inclination = 2 * np.arccos(np.clip(np.sqrt(q_err[:, 0] ** 2 + q_err[:, 3] ** 2), 0.0, 1.0))
    euler = euler_zyx(q_est) - euler_zyx(q_true)
    euler = (euler + np.pi) % (2 * np.pi) - np.pi
    return {"roll": _rms_deg(euler[:, 0]), "pitch": _rms_deg(euler[:, 1]),
            "inclination": _rms_deg(inclination), "heading": _rms_deg(heading)}
