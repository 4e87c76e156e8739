"""Data a fit cannot use is refused with a message that names the motion that is missing."""

import numpy as np
import pytest

from calibration_synthetic import distort, unit_directions
from sbmb.calibration.ellipsoid import fit_accelerometer, fit_magnetometer
from sbmb.calibration.quality import missing_motion
from sbmb.errors import UserError

HARD = np.array([10.0, -20.0, 5.0])


def circle_about(axis, n=400, tilt=0.3):
    """Field directions swept by turning about one body axis (a circle, at a tilt from its plane)."""
    phi = np.linspace(0, 2 * np.pi, n, endpoint=False)
    c = np.cos(tilt)
    d = np.column_stack([c * np.cos(phi), c * np.sin(phi), np.full(n, np.sin(tilt))])
    order = {"Z": [0, 1, 2], "X": [2, 0, 1], "Y": [1, 2, 0]}[axis]
    return d[:, order]


def test_too_few_points():
    raw = 48 * unit_directions(10) + HARD
    with pytest.raises(UserError,
                       match=r"only 10 magnetometer points; this fit needs at least 18: keep rotating"):
        fit_magnetometer(raw, "full")


def test_too_few_accelerometer_poses_says_hold_still_in_more_orientations():
    raw = 9.81 * unit_directions(6)
    with pytest.raises(UserError,
                       match=r"only 6 accelerometer points.*hold the sensor still in more orientations"):
        fit_accelerometer(raw)


@pytest.mark.parametrize("axis", ["X", "Y", "Z"])
def test_axis_never_excited(axis):
    raw = distort(48 * circle_about(axis, tilt=0.0), np.eye(3), HARD, 0.2)
    about = {"X": "Y", "Y": "Z", "Z": "X"}[axis]
    with pytest.raises(UserError, match=r"the %s axis was never excited.*rotate about %s" % (axis, about)):
        fit_magnetometer(raw)


def test_all_points_in_one_oblique_plane():
    # Turning about one axis between the body axes: every axis changes, but the points form a circle.
    d = circle_about("Z", tilt=0.0)
    tilt = np.array([[1, 0, 0], [0, np.cos(1.0), -np.sin(1.0)], [0, np.sin(1.0), np.cos(1.0)]])
    raw = distort(48 * d @ tilt.T, np.eye(3), HARD, 0.2)
    with pytest.raises(UserError, match=r"lie in one plane .*near the Y axis.*only turned about Y; also "
                       r"rotate about X and Z"):
        fit_magnetometer(raw)


def test_saturated_samples():
    raw = distort(48 * unit_directions(500), np.eye(3), HARD, 0.2)
    raw[17, 1] = 4912.0
    raw[18, 1] = -4912.0
    with pytest.raises(UserError, match=r"2 magnetometer samples are saturated \(\|Y\| reached the full "
                       r"scale of 4912 uT\)"):
        fit_magnetometer(raw)


def test_saturated_accelerometer_at_the_configured_range():
    raw = 9.81 * unit_directions(30)
    raw[3] = [19.6133, 0.0, 0.0]
    with pytest.raises(UserError, match=r"1 accelerometer samples are saturated \(\|X\| reached the full "
                       r"scale of 19.61 m/s\^2\)"):
        fit_accelerometer(raw, full_scale_m_s2=2 * 9.80665)
    with pytest.raises(UserError, match=r"accelerometer samples are saturated"):
        fit_accelerometer(9.81 * unit_directions(30), full_scale_m_s2=9.80665)  # 1 g is reached at rest


def test_not_an_ellipsoid():
    rng = np.random.default_rng(0)
    raw = rng.uniform(-50, 50, size=(300, 3))  # a filled cube, no shell
    with pytest.raises(UserError, match=r"the magnetometer data do not lie on the fitted full ellipsoid: it "
                       r"leaves .* RMS"):
        fit_magnetometer(raw, "full")


def test_nan_readings():
    raw = distort(48 * unit_directions(100), np.eye(3), HARD, 0.2)
    raw[5, 2] = np.nan
    with pytest.raises(UserError, match="NaN"):
        fit_magnetometer(raw)


def test_missing_motion_advice_names_the_axis_to_rotate_about():
    assert missing_motion(circle_about("Z", tilt=0.0)) == "rotate about X (+Z along the field)"
    upper = unit_directions(2000)
    assert missing_motion(upper[upper[:, 0] < 0.2], "up") == "rotate about Y (+X up)"
    assert missing_motion(unit_directions(2000)) is None
