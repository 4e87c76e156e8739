"""Ellipsoid fits: an offset c and a symmetric matrix W with |W (raw - c)| = 1 for every sample.

Accelerometer (thesis eq. 4.3, Magneto's B and M): a = M (raw - B), M = g W, so |a| = g.
Magnetometer (eq. 4.4, magcal's A, b, expmfs): m = A (raw - b), A = W / det(W)^(1/3) (det A = 1)
and the expected field strength is det(W)^(-1/3), the radius the calibrated data lie on.

Kinds (magcal's 'eye', 'diag', 'sym', 'auto'):
  hard_iron  W = w I          offset and one scale (a sphere)            4 parameters
  diagonal   W diagonal       offset and a scale per axis                6 parameters
  full       W symmetric      offset, scales and cross-axis coupling     9 parameters
  auto       the kind with the lowest Bayesian information criterion on the same data.
A symmetric W is the unique positive-definite solution: a rotation of the output cannot be seen
from norms, so none is fitted (as in Magneto and magcal).

Method: an algebraic quadric fit (homogeneous linear least squares on normalised data) gives the start, then
Levenberg-Marquardt (scipy's least_squares, analytic Jacobian) minimises the calibrated-space distance
r_i = |W (raw_i - c)| - 1.
"""

import math

import numpy as np

from sbmb.calibration.quality import check_ellipsoid_data, check_fit, check_saturation, fit_quality
from sbmb.errors import UserError
from sbmb.hal.imu_frames import ACCEL_RANGES_G, G_M_S2, MAG_OVERFLOW_UT

KINDS = ("hard_iron", "diagonal", "full")
PARAMETER_COUNT = {"hard_iron": 4, "diagonal": 6, "full": 9}


def _matrix_basis(kind):
    """The 3x3 matrices E_k with W = sum q_k E_k for the kind's matrix parameters q."""
    if kind == "hard_iron":
        return np.eye(3)[None]
    basis = [np.diag(np.eye(3)[k]) for k in range(3)]
    if kind == "full":
        for j, k in ((0, 1), (0, 2), (1, 2)):
            e = np.zeros((3, 3))
            e[j, k] = e[k, j] = 1.0
            basis.append(e)
    return np.array(basis)


def _matrix_params(kind, w):
    if kind == "hard_iron":
        return np.array([np.trace(w) / 3.0])
    q = list(np.diag(w))
    if kind == "full":
        q += [w[0, 1], w[0, 2], w[1, 2]]
    return np.array(q)


def residuals_and_jacobian(kind, params, raw):
    """r_i = |W (raw_i - c)| - 1 and dr/d(c, q) for params = (c, q)."""
    basis = _matrix_basis(kind)
    c, q = params[:3], params[3:]
    w = np.tensordot(q, basis, axes=1)
    d = raw - c
    y = d @ w.T
    norm = np.linalg.norm(y, axis=1)
    u = y / norm[:, None]
    jac_c = -u @ w
    jac_q = np.einsum("ni,kij,nj->nk", u, basis, d)
    return norm - 1.0, np.hstack([jac_c, jac_q])


def _algebraic_start(kind, raw):
    """Offset and W from a linear quadric fit on normalised data; UserError if no ellipsoid fits."""
    centre0 = raw.mean(axis=0)
    scale0 = np.sqrt(((raw - centre0) ** 2).sum(axis=1).mean())
    x, y, z = ((raw - centre0) / scale0).T
    one = np.ones_like(x)
    if kind == "hard_iron":
        design = np.column_stack([x * x + y * y + z * z, 2 * x, 2 * y, 2 * z, one])
    elif kind == "diagonal":
        design = np.column_stack([x * x, y * y, z * z, 2 * x, 2 * y, 2 * z, one])
    else:
        design = np.column_stack([x * x, y * y, z * z, 2 * x * y, 2 * x * z, 2 * y * z, 2 * x, 2 * y, 2 * z,
                                  one])
    v = np.linalg.eigh(design.T @ design)[1][:, 0]  # the unit v minimising |design v|
    if kind == "hard_iron":
        quad = v[0] * np.eye(3)
    elif kind == "diagonal":
        quad = np.diag(v[:3])
    else:
        quad = np.array([[v[0], v[3], v[4]], [v[3], v[1], v[5]], [v[4], v[5], v[2]]])
    linear, constant = v[-4:-1], v[-1]
    if np.trace(quad) < 0:
        quad, linear, constant = -quad, -linear, -constant
    centre = -np.linalg.solve(quad, linear)
    level = centre @ quad @ centre - constant
    eigenvalues, vectors = np.linalg.eigh(quad / level)
    if level <= 0 or eigenvalues.min() <= 0:
        raise UserError("the data do not lie on an ellipsoid (the quadric through them is not closed): "
                        "record more orientations, all around, and hold the sensor away from magnets")
    w = vectors @ np.diag(np.sqrt(eigenvalues)) @ vectors.T
    return centre0 + scale0 * centre, w / scale0


class EllipsoidFit:
    """Result of `fit_ellipsoid`: kind, offset c, matrix W, residuals r_i and the Jacobian at the solution."""

    def __init__(self, kind, offset, matrix, residuals, jacobian):
        self.kind = kind
        self.offset = offset
        self.matrix = matrix
        self.residuals = residuals
        self.jacobian = jacobian

    def calibrate(self, raw):
        """W (raw - c) for an (n, 3) array: points on the unit sphere."""
        return (np.asarray(raw, float) - self.offset) @ self.matrix.T

    def bic(self):
        """Bayesian information criterion n ln(RSS / n) + k ln n: lower is better, k the parameter count."""
        n = len(self.residuals)
        rss = max(float(self.residuals @ self.residuals), 1e-300)
        return n * math.log(rss / n) + PARAMETER_COUNT[self.kind] * math.log(n)


def _refine(kind, offset, matrix, raw):
    """Levenberg-Marquardt (scipy) on r_i = |W (raw_i - c)| - 1 from the algebraic start, with the
    analytic Jacobian, to machine precision."""
    from scipy.optimize import least_squares

    start = np.concatenate([offset, _matrix_params(kind, matrix)])
    solution = least_squares(lambda p: residuals_and_jacobian(kind, p, raw)[0], start,
                             jac=lambda p: residuals_and_jacobian(kind, p, raw)[1],
                             method="lm", xtol=1e-15, ftol=1e-15, gtol=1e-15)
    params = solution.x
    r, jac = residuals_and_jacobian(kind, params, raw)
    w = np.tensordot(params[3:], _matrix_basis(kind), axes=1)
    return EllipsoidFit(kind, params[:3], w, r, jac)


def fit_ellipsoid(raw, kind="full"):
    """Fits (n, 3) samples; kind is one of KINDS or "auto". Returns an EllipsoidFit."""
    raw = np.asarray(raw, dtype=float)
    if kind == "auto":
        fits = [fit_ellipsoid(raw, k) for k in KINDS]
        return min(fits, key=lambda fit: fit.bic())
    if kind not in KINDS:
        raise UserError("unknown fit kind %r; expected one of %s or auto" % (kind, ", ".join(KINDS)))
    offset, matrix = _algebraic_start(kind, raw)
    return _refine(kind, offset, matrix, raw)


GRAVITY_M_S2 = 9.81
ACCEL_FULL_SCALE_M_S2 = ACCEL_RANGES_G[0] * G_M_S2   # MPU-9250 at its power-on range, +-2 g
MAG_FULL_SCALE_UT = MAG_OVERFLOW_UT                  # AK8963 measurement range


def min_points(kind):
    """Twice the parameter count: the fit stays over-determined with a margin."""
    return 2 * PARAMETER_COUNT["full" if kind == "auto" else kind]


class AccelCalibration:
    """a = M (raw - B) [m/s^2]; `quality` as in `sbmb.calibration.quality.fit_quality`."""

    def __init__(self, bias, matrix, kind, gravity_m_s2, quality):
        self.bias = bias
        self.matrix = matrix
        self.kind = kind
        self.gravity_m_s2 = gravity_m_s2
        self.quality = quality

    def calibrate(self, raw):
        return (np.asarray(raw, float) - self.bias) @ self.matrix.T


class MagCalibration:
    """m = A (raw - b) [uT], det A = 1, |m| = field_strength_ut; `quality` as for AccelCalibration."""

    def __init__(self, hard_iron, soft_iron, field_strength_ut, kind, quality):
        self.hard_iron = hard_iron
        self.soft_iron = soft_iron
        self.field_strength_ut = field_strength_ut
        self.kind = kind
        self.quality = quality

    def calibrate(self, raw):
        return (np.asarray(raw, float) - self.hard_iron) @ self.soft_iron.T


def fit_accelerometer(static_means, kind="full", gravity_m_s2=GRAVITY_M_S2,
                      full_scale_m_s2=ACCEL_FULL_SCALE_M_S2):
    """Fits B and M to the mean accelerometer readings of many static orientations, (n, 3) [m/s^2]."""
    raw = np.asarray(static_means, float)
    check_saturation(raw, full_scale_m_s2, "m/s^2", "accelerometer")
    check_ellipsoid_data(raw, min_points(kind), "m/s^2", "accelerometer",
                         "hold the sensor still in more orientations (every face up and down, and between)")
    fit = fit_ellipsoid(raw, kind)
    matrix = gravity_m_s2 * fit.matrix
    calibrated = (raw - fit.offset) @ matrix.T
    quality = fit_quality(raw, calibrated, gravity_m_s2, fit)
    check_fit(quality, gravity_m_s2, "m/s^2", "accelerometer", fit.kind)
    return AccelCalibration(fit.offset, matrix, fit.kind, gravity_m_s2, quality)


def fit_magnetometer(raw, kind="auto", full_scale_ut=MAG_FULL_SCALE_UT):
    """Fits hard-iron b, soft-iron A (det 1) and the field strength to (n, 3) readings [uT]."""
    raw = np.asarray(raw, float)
    check_saturation(raw, full_scale_ut, "uT", "magnetometer")
    check_ellipsoid_data(raw, min_points(kind), "uT", "magnetometer",
                         "keep rotating the sensor through every orientation")
    fit = fit_ellipsoid(raw, kind)
    radius = float(np.linalg.det(fit.matrix) ** (-1.0 / 3.0))
    soft_iron = fit.matrix * radius
    calibrated = (raw - fit.offset) @ soft_iron.T
    quality = fit_quality(raw, calibrated, radius, fit)
    check_fit(quality, radius, "uT", "magnetometer", fit.kind)
    return MagCalibration(fit.offset, soft_iron, radius, fit.kind, quality)
