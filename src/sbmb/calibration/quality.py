"""Fit quality figures and the degenerate-data checks that say which motion is missing.

Figures: residual RMS (calibrated units), norm spread before and after (std of |v| over mean |v|, %),
sphere coverage (% of 32 equal-area cells the directions hit) and the condition number of the fit's
Jacobian with unit-norm columns (how well the data pin the parameters down; large means the motion
left some unseen).
"""

import math

import numpy as np

from sbmb.errors import UserError

AXES = "XYZ"
# To bring an axis along the sensed vector, rotate about the next axis (X -> about Y, ...).
ROTATE_ABOUT = {"X": "Y", "Y": "Z", "Z": "X"}
# an axis whose readings span less than this of the widest span was never excited
AXIS_EXCITED_FRACTION = 0.2
PLANE_RATIO = 0.05            # smallest/largest principal spread below this: all points in one plane
SATURATION_FRACTION = 0.995   # |reading| at or above this fraction of full scale counts as saturated
COVERAGE_BANDS = 4            # equal-area cells: 4 bands of equal height in z ...
COVERAGE_SECTORS = 8          # ... times 8 sectors of azimuth
RESIDUAL_LIMIT = 0.10         # a fit leaving more than this fraction of the radius RMS explains nothing


def norm_spread_pct(vectors):
    """Standard deviation of the vectors' norms over their mean, in percent."""
    norms = np.linalg.norm(np.asarray(vectors, float), axis=1)
    return float(100.0 * norms.std() / norms.mean())


def coverage_cells(directions):
    """The set of equal-area cells (band, sector) hit by unit direction vectors (n, 3)."""
    d = np.asarray(directions, float)
    d = d / np.linalg.norm(d, axis=1)[:, None]
    band = np.minimum(((d[:, 2] + 1.0) / 2.0 * COVERAGE_BANDS).astype(int), COVERAGE_BANDS - 1)
    azimuth = np.arctan2(d[:, 1], d[:, 0]) + np.pi
    sector = np.minimum((azimuth / (2 * np.pi) * COVERAGE_SECTORS).astype(int), COVERAGE_SECTORS - 1)
    return set(zip(band.tolist(), sector.tolist()))


def coverage_pct(directions):
    """Percentage of the sphere's equal-area cells that the directions hit."""
    return 100.0 * len(coverage_cells(directions)) / (COVERAGE_BANDS * COVERAGE_SECTORS)


def missing_motion(directions, sensed="along the field", limit=0.7):
    """Advice for the directions not yet seen, e.g. "rotate about Y (+X along the field)", or None.

    `sensed` says where the sensed vector points: "along the field" (magnetometer), "up" (accelerometer).
    """
    d = np.asarray(directions, float)
    if len(d) == 0:
        return "move the sensor"
    d = d / np.linalg.norm(d, axis=1)[:, None]
    for k, axis in enumerate(AXES):
        for sign, name in ((1, "+"), (-1, "-")):
            if (sign * d[:, k]).max() < limit:
                return "rotate about %s (%s%s %s)" % (ROTATE_ABOUT[axis], name, axis, sensed)
    return None


def check_saturation(raw, full_scale, unit, what):
    """Raises UserError when any reading sits at the sensor's full scale."""
    raw = np.asarray(raw, float)
    hit = np.abs(raw) >= SATURATION_FRACTION * full_scale
    if hit.any():
        axis = AXES[int(np.argmax(hit.sum(axis=0)))]
        raise UserError(
            "%d %s samples are saturated (|%s| reached the full scale of %.4g %s): move more gently "
            "and hold the sensor still while recording, or select a wider range"
            % (int(hit.any(axis=1).sum()), what, axis, full_scale, unit)
        )


def check_ellipsoid_data(raw, min_points, unit, what, advice_points):
    """Raises UserError for data an ellipsoid fit cannot use, naming the motion that is missing.

    Checks: too few points, an axis whose readings barely change (never excited), all points in
    one plane (rotation about one axis only). `advice_points` tells how to get more points.
    """
    raw = np.asarray(raw, float)
    if raw.ndim != 2 or raw.shape[1] != 3:
        raise UserError("%s data must have 3 columns (x, y, z), got shape %s" % (what, raw.shape))
    if len(raw) < min_points:
        raise UserError("only %d %s points; this fit needs at least %d: %s"
                        % (len(raw), what, min_points, advice_points))
    if not np.isfinite(raw).all():
        raise UserError("%s data contain NaN or infinite values" % what)
    span = raw.max(axis=0) - raw.min(axis=0)
    for k, axis in enumerate(AXES):
        if span[k] < AXIS_EXCITED_FRACTION * span.max():
            raise UserError(
                "the %s axis was never excited: its %s readings span %.3g %s against %.3g %s on %s; "
                "rotate about %s so that %s points along and against the sensed vector"
                % (axis, what, span[k], unit, span.max(), unit, AXES[int(np.argmax(span))],
                   ROTATE_ABOUT[axis], axis)
            )
    centred = raw - raw.mean(axis=0)
    variances, axes = np.linalg.eigh(centred.T @ centred)  # ascending: the first axis is the flattest
    if math.sqrt(max(variances[0], 0.0) / variances[2]) < PLANE_RATIO:
        normal = axes[:, 0]
        k = int(np.argmax(np.abs(normal)))
        others = [a for a in AXES if a != AXES[k]]
        raise UserError(
            "all %s points lie in one plane (normal (%.2f, %.2f, %.2f), near the %s axis): the sensor "
            "was only turned about %s; also rotate about %s and %s"
            % (what, normal[0], normal[1], normal[2], AXES[k], AXES[k], others[0], others[1])
        )


def check_fit(quality, radius, unit, what, kind):
    """Raises UserError when the fitted surface does not explain the data (residual RMS over
    RESIDUAL_LIMIT)."""
    if quality["residual_rms"] > RESIDUAL_LIMIT * radius:
        fuller = "" if kind == "full" else " or choose a fuller fit (--kind full)"
        raise UserError(
            "the %s data do not lie on the fitted %s ellipsoid: it leaves %.3g %s RMS, %.1f %% of the %.4g "
            "%s radius (limit %.0f %%); hold the sensor still in each pose, keep it away from magnets and "
            "moving iron%s"
            % (what, kind, quality["residual_rms"], unit, 100 * quality["residual_rms"] / radius, radius,
               unit, 100 * RESIDUAL_LIMIT, fuller)
        )


def fit_quality(raw, calibrated, radius, fit):
    """Quality figures (a dict of floats) of an EllipsoidFit; `radius` is the calibrated norm target."""
    residual = fit.residuals * radius
    columns = fit.jacobian / np.linalg.norm(fit.jacobian, axis=0)  # scale-free: unit columns
    eigenvalues = np.linalg.eigvalsh(columns.T @ columns)            # squared singular values
    calibrated = np.asarray(calibrated, float)
    return {
        "points": int(len(raw)),
        "residual_rms": float(np.sqrt(np.mean(residual ** 2))),
        "residual_max": float(np.abs(residual).max()),
        "norm_spread_before_pct": norm_spread_pct(raw),
        "norm_spread_after_pct": norm_spread_pct(calibrated),
        "coverage_pct": coverage_pct(calibrated),
        "condition_number": float(np.sqrt(eigenvalues[-1] / eigenvalues[0])),
    }
