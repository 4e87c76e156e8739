"""Synthetic calibration data with a known distortion, and the checks' independent formulas."""

import math

import numpy as np
from scipy.optimize import least_squares

FIELD_NED_UT = np.array([20.0, 1.0, 45.0])


def unit_directions(n, seed=0):
    """n directions spread uniformly over the sphere."""
    d = np.random.default_rng(seed).normal(size=(n, 3))
    return d / np.linalg.norm(d, axis=1)[:, None]


def distort(true, matrix, offset, noise, seed=1):
    """raw = matrix @ true + offset + white noise (std `noise`)."""
    rng = np.random.default_rng(seed)
    return np.asarray(true) @ np.asarray(matrix).T + offset + rng.normal(scale=noise, size=np.shape(true))


def symmetric_polar_factor(correction):
    """The symmetric positive-definite P with correction = R P (R a rotation): what a fit can recover."""
    values, vectors = np.linalg.eigh(correction.T @ correction)
    return vectors @ np.diag(np.sqrt(values)) @ vectors.T


def rotation_zyx(roll, pitch, yaw):
    cr, sr, cp, sp, cy, sy = (np.cos(roll), np.sin(roll), np.cos(pitch), np.sin(pitch), np.cos(yaw),
                              np.sin(yaw))
    return (np.array([[cy, -sy, 0], [sy, cy, 0],
                      [0, 0, 1]]) @ np.array([[cp, 0, sp], [0, 1, 0], [-sp, 0, cp]])
            @ np.array([[1, 0, 0], [0, cr, -sr], [0, sr, cr]]))


def ride(duration_s=40.0, rate_hz=100.0):
    """A ride: a full turn in 40 s, leaning +-15 deg (0.25 Hz), pitching +-3 deg. (t, roll, pitch, yaw)
    [rad]."""
    t = np.arange(0.0, duration_s, 1.0 / rate_hz)
    roll = np.radians(15.0) * np.sin(2 * np.pi * t / 4.0)
    pitch = np.radians(3.0) * np.sin(2 * np.pi * t / 7.0)
    yaw = 2 * np.pi * t / duration_s
    return t, roll, pitch, yaw


def heading(mag, roll, pitch):
    """Tilt-compensated magnetic heading [rad], NED/FRD: level the field, then atan2(-east, north)."""
    levelled = np.array([rotation_zyx(r, p, 0.0) @ m for m, r, p in zip(mag, roll, pitch)])
    return np.arctan2(-levelled[:, 1], levelled[:, 0])


def wrapped(angle):
    return (np.asarray(angle) + math.pi) % (2 * math.pi) - math.pi


def scipy_fit(raw, kind):
    """Independent solver: scipy least_squares on r_i = |W (raw_i - c)| - 1, W per kind, naive start."""
    raw = np.asarray(raw, float)

    def matrix(q):
        if kind == "hard_iron":
            return q[0] * np.eye(3)
        if kind == "diagonal":
            return np.diag(q)
        return np.array([[q[0], q[3], q[4]], [q[3], q[1], q[5]], [q[4], q[5], q[2]]])

    def residuals(p):
        return np.linalg.norm((raw - p[:3]) @ matrix(p[3:]).T, axis=1) - 1.0

    centre = raw.mean(axis=0)
    scale = 1.0 / np.sqrt(((raw - centre) ** 2).sum(axis=1).mean())
    q0 = {"hard_iron": [scale], "diagonal": [scale] * 3, "full": [scale] * 3 + [0.0] * 3}[kind]
    solution = least_squares(residuals, np.concatenate([centre, q0]), method="lm", xtol=1e-15, ftol=1e-15,
                             gtol=1e-15)
    return solution.x[:3], matrix(solution.x[3:])
