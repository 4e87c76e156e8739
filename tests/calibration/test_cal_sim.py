"""End to end on the simulated MPU-9250 (sbmb.sim.imu_model) with a chosen distortion: the motion
scripts collect, the fits recover the distortion, and a tilt-compensated compass on a ride is accurate."""

import numpy as np
import pytest

from calibration_synthetic import heading, ride, rotation_zyx, wrapped
from sbmb.calibration.collect import AccelCollector, GyroCollector, MagCollector, collect
from sbmb.sim.calibration_motion import DEMO_DISTORTION, scripted_imu
from sbmb.params import load_params
from sbmb.sim.imu_model import ImuErrorModel

PARAMS = load_params().replace(**DEMO_DISTORTION)
SOFT = np.array(DEMO_DISTORTION["sensor_model__mag_soft_iron"])
FIELD_NED = np.array(PARAMS.sensor_model.mag_field_ut)
DECLINATION = np.arctan2(FIELD_NED[1], FIELD_NED[0])


def run(sensor, collector):
    imu, clock, rate_hz, duration_s = scripted_imu(PARAMS, sensor)
    return collect(imu, clock, collector, rate_hz, duration_s + 1.0).fit()


@pytest.fixture(scope="module")
def mag_cal():
    return run("mag", MagCollector())


def test_gyro_bias_recovered():
    result = run("gyro", GyroCollector())
    bias_true = np.radians(PARAMS.sensor_model.gyro_bias_dps)
    assert np.abs(result.bias - bias_true).max() < np.radians(0.02)  # deg/s: random walk + noise over 5 s


def test_accelerometer_recovered_and_norm_spread_below_half_a_percent():
    cal = run("accel", AccelCollector())
    assert np.abs(cal.bias - np.array(DEMO_DISTORTION["sensor_model__accel_bias_m_s2"])).max() < 0.01
    m_true = np.diag(1.0 / np.array(DEMO_DISTORTION["sensor_model__accel_scale"]))
    assert np.abs(cal.matrix - m_true).max() < 0.002
    assert cal.quality["norm_spread_before_pct"] > 2.0
    assert cal.quality["norm_spread_after_pct"] <= 0.5


def test_magnetometer_recovered_and_norm_spread_below_one_percent(mag_cal):
    a_true = np.linalg.inv(SOFT) * np.cbrt(np.linalg.det(SOFT))
    assert mag_cal.kind == "full"
    assert np.abs(mag_cal.hard_iron - np.array(DEMO_DISTORTION["sensor_model__mag_hard_iron_ut"])).max() < 0.1
    assert np.abs(mag_cal.soft_iron - a_true).max() < 0.003
    assert (mag_cal.field_strength_ut == pytest.approx(np.linalg.norm(FIELD_NED)
                                                       * np.cbrt(np.linalg.det(SOFT)), rel=1e-3))
    assert mag_cal.quality["norm_spread_before_pct"] > 20.0
    assert mag_cal.quality["norm_spread_after_pct"] <= 1.0


def ride_readings(params, seed=1):
    """Magnetometer readings [uT] of the simulated IMU along the ride, and the ride (t, roll, pitch, yaw)."""
    model = ImuErrorModel(params, params.loop.rate_hz, seed=seed)
    t, roll, pitch, yaw = ride(rate_hz=params.loop.rate_hz)
    mag = []
    for ti, r, p, y in zip(t, roll, pitch, yaw):
        world_to_body = rotation_zyx(r, p, y).T
        sample = model.sample(ti, (0.0, 0.0, 0.0), tuple(world_to_body @ [0.0, 0.0, -9.81]),
                              tuple(world_to_body @ FIELD_NED))
        mag.append(sample.mag)
    return np.array(mag), roll, pitch, yaw


def heading_rms_deg(mag, roll, pitch, yaw):
    return float(np.sqrt(np.mean(np.degrees(wrapped(heading(mag, roll, pitch) + DECLINATION - yaw)) ** 2)))


def test_compass_heading_on_a_ride_within_one_degree(mag_cal):
    mag, roll, pitch, yaw = ride_readings(PARAMS)
    assert heading_rms_deg(mag, roll, pitch, yaw) > 20.0                  # uncalibrated: useless
    # Averaged over 0.1 s (10 samples, as the calibration points): 0.6 uT noise per sample alone would
    # cost 0.6 / 20 uT horizontal field = 1.7 deg RMS per sample.
    means = [mag_cal.calibrate(mag).reshape(-1, 10, 3).mean(axis=1)]
    means += [a.reshape(-1, 10).mean(axis=1) for a in (roll, pitch, yaw)]
    assert heading_rms_deg(*means) <= 1.0


def test_calibration_error_alone_is_far_below_one_degree(mag_cal):
    mag, roll, pitch, yaw = ride_readings(PARAMS.replace(sensor_model__mag_noise_ut=0.0))
    assert heading_rms_deg(mag_cal.calibrate(mag), roll, pitch, yaw) <= 0.3
