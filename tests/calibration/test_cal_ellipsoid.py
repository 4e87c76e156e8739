"""Ellipsoid fits on synthetic data with a known distortion: truth recovered, scipy agrees, kinds behave."""

import numpy as np
import pytest

from calibration_synthetic import distort, scipy_fit, symmetric_polar_factor, unit_directions
from sbmb.calibration.ellipsoid import fit_accelerometer, fit_ellipsoid, fit_magnetometer
from sbmb.calibration.quality import norm_spread_pct

G = 9.81
# Accelerometer: per-axis scale and cross-axis coupling (not symmetric), bias [m/s^2].
ACC_SCALE = np.array([[1.03, 0.012, -0.008], [0.004, 0.975, 0.015], [-0.011, 0.006, 1.021]])
ACC_BIAS = np.array([0.31, -0.22, 0.45])
# Magnetometer: symmetric soft iron, hard iron [uT].
SOFT = np.array([[1.12, 0.06, -0.04], [0.06, 0.90, 0.05], [-0.04, 0.05, 1.03]])
HARD = np.array([25.0, -41.0, 12.5])
FIELD_UT = 49.25


def accel_data(n=30, noise=0.003, seed=0):
    """Mean readings of n static poses; noise is what 1 s of averaging leaves."""
    return distort(G * unit_directions(n, seed), ACC_SCALE, ACC_BIAS, noise, seed + 1)


def mag_data(n=1500, noise=0.2, seed=0):
    return distort(FIELD_UT * unit_directions(n, seed), SOFT, HARD, noise, seed + 1)


def test_accelerometer_recovers_bias_and_matrix():
    raw = accel_data()
    cal = fit_accelerometer(raw)
    m_true = symmetric_polar_factor(np.linalg.inv(ACC_SCALE))  # M up to the rotation no fit can see
    assert np.abs(cal.bias - ACC_BIAS).max() < 0.01            # m/s^2
    assert np.abs(cal.matrix - m_true).max() < 0.002
    assert cal.quality["norm_spread_before_pct"] > 1.0
    assert cal.quality["norm_spread_after_pct"] < 0.5
    assert norm_spread_pct(cal.calibrate(raw)) == pytest.approx(cal.quality["norm_spread_after_pct"])


def test_magnetometer_recovers_hard_and_soft_iron_and_field_strength():
    raw = mag_data()
    cal = fit_magnetometer(raw, kind="full")
    a_true = np.linalg.inv(SOFT) * np.cbrt(np.linalg.det(SOFT))  # det 1, as magcal
    field_true = FIELD_UT * np.cbrt(np.linalg.det(SOFT))
    assert np.linalg.det(cal.soft_iron) == pytest.approx(1.0, abs=1e-12)
    assert np.abs(cal.hard_iron - HARD).max() < 0.1              # uT
    assert np.abs(cal.soft_iron - a_true).max() < 0.003
    assert cal.field_strength_ut == pytest.approx(field_true, rel=1e-3)
    assert cal.quality["norm_spread_before_pct"] > 10.0
    assert cal.quality["norm_spread_after_pct"] < 1.0
    assert cal.quality["coverage_pct"] == 100.0


@pytest.mark.parametrize("kind", ["hard_iron", "diagonal", "full"])
def test_same_result_as_scipy_least_squares(kind):
    raw = mag_data(n=800, noise=0.4, seed=5)
    ours = fit_ellipsoid(raw, kind)
    centre, matrix = scipy_fit(raw, kind)
    assert np.abs(ours.offset - centre).max() < 1e-6 * np.abs(centre).max()
    assert np.abs(ours.matrix - matrix).max() < 1e-6 * np.abs(matrix).max()


def test_accelerometer_same_as_scipy():
    raw = accel_data(n=24, noise=0.01, seed=3)
    ours = fit_ellipsoid(raw, "full")
    centre, matrix = scipy_fit(raw, "full")
    assert np.abs(ours.offset - centre).max() < 1e-7
    assert np.abs(ours.matrix - matrix).max() < 1e-7 / G


def test_auto_picks_the_simplest_kind_that_explains_the_data():
    d = FIELD_UT * unit_directions(1500, 2)
    sphere = distort(d, np.eye(3), HARD, 0.3, 3)
    axes = distort(d, np.diag([1.1, 0.92, 1.0]), HARD, 0.3, 3)
    full = distort(d, SOFT, HARD, 0.3, 3)
    assert fit_magnetometer(sphere, "auto").kind == "hard_iron"
    assert fit_magnetometer(axes, "auto").kind == "diagonal"
    assert fit_magnetometer(full, "auto").kind == "full"


def test_simpler_kind_cannot_explain_soft_iron():
    raw = mag_data()
    hard_only = fit_magnetometer(raw, "hard_iron")
    full = fit_magnetometer(raw, "full")
    assert np.allclose(hard_only.soft_iron, np.eye(3))
    assert hard_only.quality["norm_spread_after_pct"] > 5 * full.quality["norm_spread_after_pct"]


def test_quality_condition_number_grows_when_coverage_shrinks():
    d = unit_directions(3000, 4)
    cap = d[d[:, 2] > 0.3]                                    # only the upper part of the sphere
    wide = fit_magnetometer(distort(FIELD_UT * d, SOFT, HARD, 0.2), "full")
    narrow = fit_magnetometer(distort(FIELD_UT * cap, SOFT, HARD, 0.2), "full")
    assert narrow.quality["coverage_pct"] < wide.quality["coverage_pct"]
    assert narrow.quality["condition_number"] > 2 * wide.quality["condition_number"]


def test_unknown_kind_is_refused():
    from sbmb.errors import UserError

    with pytest.raises(UserError, match="unknown fit kind 'ellipse'"):
        fit_ellipsoid(mag_data(n=100), "ellipse")
