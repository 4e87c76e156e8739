"""Noise-free data gives ~0 error; bias converges; linear acceleration and magnetic disturbances
are rejected; the bike-aware filter beats the generic one on a ride."""

import math

import numpy as np
import pytest

from fusion_data import dataset, rms_errors, run
from sbmb.sim import quat_np
from sbmb.sim.synthetic_imu import GYRO_BIAS
from sbmb.fusion.registry import ESTIMATORS

THREE_D = ("gyro", "compass", "qcomplementary", "ahrs6", "ahrs9")


@pytest.fixture(scope="module")
def rotation():
    return dataset("rotation3d", 100.0, noise=False, moving=False, duration_s=10.0)


@pytest.mark.parametrize("name", THREE_D)
def test_noise_free_all_angle_rotation_is_exact(name, rotation):
    """9D: exact. 6D (gyro, ahrs6): exact inclination, and the heading keeps its start (no drift)."""
    _, q = run(name, rotation)
    err = rms_errors(rotation, q, settle_s=0.0)  # degrees
    assert err["inclination"] < 1e-5
    if name in ("gyro", "ahrs6"):
        q_err = quat_np.multiply(q, quat_np.conjugate(rotation["quat"]))
        heading = 2 * np.arctan2(q_err[:, 3], q_err[:, 0])
        assert np.ptp(np.degrees((heading - heading[0] + np.pi) % (2 * np.pi) - np.pi)) < 1e-5
    else:
        assert err["heading"] < 1e-5


@pytest.mark.parametrize("name", ["accel", "complementary", "kalman2"])
def test_noise_free_roll_only_motion_is_exact_for_tilt_filters(name):
    data = dataset("bike_model", 100.0, noise=False, moving=False, duration_s=10.0)
    # keep only the roll of the bike path: a pure roll about body x
    roll = np.radians(12.0) * np.sin(2 * np.pi * 0.5 * data["t"])
    q = np.stack([np.cos(roll / 2), np.sin(roll / 2), 0 * roll, 0 * roll], 1)
    data["quat"] = q
    rate = np.gradient(roll, data["t"])
    data["gyr"] = quat_np.gyro_from_path(q, 100.0)
    data["gyr"][0] = (rate[0], 0, 0)
    data["acc"] = np.stack([0 * roll, -9.81 * np.sin(roll), -9.81 * np.cos(roll)], 1)
    _, est_q = run(name, data)
    err = rms_errors(data, est_q, settle_s=0.0)
    assert err["roll"] < 1e-6 and err["pitch"] < 1e-6


def test_noise_free_ride_on_the_bike_filters_own_model_small_error():
    """A check of the compensation's arithmetic on its own model, not a score (that is the independent
    ride). The residual is the causal (backward-difference) rate derivative of the lever arm."""
    data = dataset("bike_model", 100.0, noise=False, duration_s=30.0)
    _, q = run("bike", data)
    assert rms_errors(data, q)["roll"] < 0.2


def test_every_registered_estimator_runs_from_imu_samples_alone():
    data = dataset("bike", 100.0, duration_s=3.0)
    for name in ESTIMATORS:
        est, q = run(name, data, use_speed=False)
        assert np.all(np.isfinite(q)), name


@pytest.mark.parametrize("name,axes", [("ahrs9", 3), ("ahrs6", 2), ("kalman2", 2)])
def test_gyro_bias_converges_at_rest(name, axes):
    data = dataset("rest_knocks", 100.0, duration_s=50.0)
    est, _ = run(name, data)
    error = np.abs(np.array(est.gyro_bias[:axes]) - GYRO_BIAS[:axes])
    assert np.all(error < np.radians(0.05)), (est.gyro_bias, GYRO_BIAS)


def test_linear_acceleration_knocks_are_rejected():
    data = dataset("rest_knocks", 100.0, duration_s=40.0)
    _, q_ahrs = run("ahrs9", data)
    _, q_acc = run("accel", data)
    # from 10 s on: the knocks, not the start-up bias convergence, are what this measures
    ahrs, accel = rms_errors(data, q_ahrs, settle_s=10.0), rms_errors(data, q_acc, settle_s=10.0)
    assert ahrs["inclination"] < 0.5 and accel["inclination"] > 4 * ahrs["inclination"]


def test_magnetic_disturbance_is_rejected():
    data = dataset("rest_knocks", 100.0, duration_s=40.0)
    disturbed = (data["t"] > 15.0) & (data["t"] < 25.0)
    data["mag"][disturbed] += np.array([25.0, -20.0, 10.0])  # uT, e.g. a motor or a steel beam
    _, q_ahrs = run("ahrs9", data)
    _, q_compass = run("compass", data)
    before = (data["t"] > 10.0) & (data["t"] < 15.0)
    true_yaw = quat_np.to_euler(data["quat"])[:, 2]

    def rms_yaw_change_deg(q):
        error = np.degrees((quat_np.to_euler(q)[:, 2] - true_yaw + np.pi) % (2 * np.pi) - np.pi)
        return np.sqrt(np.mean((error[disturbed] - np.mean(error[before])) ** 2))

    assert rms_yaw_change_deg(q_ahrs) < 2.0
    assert est_disturbed_flag_seen(data, 15.0, 25.0)
    assert rms_yaw_change_deg(q_compass) > 4.0  # the compass follows the disturbance


def est_disturbed_flag_seen(data, start_s, end_s):
    """ahrs9 flags the disturbed samples (norm/dip check, low-passed over 0.05 s) and only those, and
    trusts the field again mag_min_undisturbed (0.5 s) after the disturbance ends."""
    from sbmb.fusion.registry import make_estimator
    est = make_estimator("ahrs9")
    flags = []
    for k in range(len(data["t"])):
        est.update(tuple(data["gyr"][k]), tuple(data["acc"][k]), tuple(data["mag"][k]), 0.01)
        flags.append(est.mag_disturbed)
    flags, t = np.array(flags), data["t"]
    inside = (t > start_s + 0.1) & (t < end_s)
    settled_after = (t > end_s + 0.7) | ((t > 1.0) & (t < start_s))
    return (flags[inside].all() and not flags[settled_after].any()
            and flags[(t > end_s) & (t < end_s + 0.4)].all())


def test_bike_filter_with_encoder_speed_beats_the_generic_filter_on_the_independent_ride():
    """The ride is not made with the bike filter's model (sbmb.sim.synthetic_ride); the speed is the
    wheel encoder's (quantized, lagging, 2.5 % scale error). Measured: bike 0.9 deg, ahrs9 2.5 deg,
    bike without speed 2.7 deg (120 s; here 60 s)."""
    data = dataset("bike", 100.0, duration_s=60.0)
    _, q_bike = run("bike", data)
    _, q_generic = run("ahrs9", data)
    _, q_no_speed = run("bike", data, use_speed=False)
    bike, generic, no_speed = (rms_errors(data, q)["roll"] for q in (q_bike, q_generic, q_no_speed))
    assert bike < 1.2 and bike < generic / 2
    assert no_speed > 2 * bike  # without the speed input it degrades to the generic behaviour


def test_rest_detection_is_on_at_rest_and_off_on_a_ride():
    from sbmb.fusion.registry import make_estimator

    def rest_fraction(data):
        est = make_estimator("ahrs9")
        flags = []
        for k in range(len(data["t"])):
            est.update(tuple(data["gyr"][k]), tuple(data["acc"][k]), tuple(data["mag"][k]),
                       1.0 / data["rate_hz"])
            flags.append(est.at_rest)
        return np.mean(flags)

    assert rest_fraction(dataset("rest_knocks", 100.0, duration_s=30.0)) > 0.5
    assert rest_fraction(dataset("bike", 100.0, duration_s=30.0)) == 0.0


def _heading_error_deg(data, q):
    from sbmb.sim.fusion_metrics import error_quaternion
    e = error_quaternion(q, data["quat"])
    return np.degrees(2 * np.arctan(np.abs(e[:, 3] / e[:, 0])))


def test_a_magnet_on_the_sensor_is_rejected_through_a_still_phase_and_a_new_field_accepted_after_turning():
    """The "magnet" set: a magnet attached 20-65 s (a 20 s break in it: its field is steady there, but
    only turning time counts towards a new reference), then from 80 s a homogeneous new field, accepted
    after 20 s of turning (breaks excluded: 100-106 s). Measured: heading max 1.5 deg; the old rule
    (any field steady for 20 s becomes the reference) reached 13 deg in the magnet phase."""
    from sbmb.sim.synthetic_imu import MAGNET_OFF_S, MAGNET_ON_S, NEW_FIELD_S
    from sbmb.fusion.registry import make_estimator
    data = dataset("magnet", 100.0)
    est = make_estimator("ahrs9")
    q, flags = [], []
    for k in range(len(data["t"])):
        est.update(tuple(data["gyr"][k]), tuple(data["acc"][k]), tuple(data["mag"][k]), 0.01)
        q.append(est.quaternion)
        flags.append(est.mag_disturbed)
    t, flags, heading = data["t"], np.array(flags), _heading_error_deg(data, np.array(q))
    magnet = (t >= MAGNET_ON_S + 0.1) & (t < MAGNET_OFF_S)
    assert flags[magnet].all() and heading[magnet].max() < 3.0
    assert not flags[(t > MAGNET_OFF_S + 1.0) & (t < NEW_FIELD_S)].any()
    accepted = t[(t > NEW_FIELD_S + 1.0) & ~flags][0]
    assert NEW_FIELD_S + 20.0 < accepted < NEW_FIELD_S + 35.0  # 20 s of turning, the break does not count
    assert heading[t > 2.0].max() < 3.0


def test_a_long_disturbance_is_fused_again_slowly_after_the_max_rejection_time():
    """A field that stays off the reference (33 % weak, never steady long enough while turning: the
    sensor is still) is rejected for mag_max_reject_time, then fused with more noise: a heading error
    is corrected, where endless rejection would keep it."""
    from sbmb.fusion import quaternion as quat
    from sbmb.fusion.registry import make_estimator
    data = dataset("rest_knocks", 100.0, duration_s=30.0)
    bounded = make_estimator("ahrs9", mag_max_reject_time=5.0)
    endless = make_estimator("ahrs9", mag_max_reject_time=1e9)
    turn = quat.from_rotation_vector(0.0, 0.0, math.radians(20.0))
    for k in range(len(data["t"])):
        mag = tuple(data["mag"][k] * (1.0 if k == 0 else 0.67))
        for est in (bounded, endless):
            est.update(tuple(data["gyr"][k]), tuple(data["acc"][k]), mag, 0.01)
            if k == 0:
                est.quaternion = quat.multiply(turn, est.quaternion)  # a 20 deg heading error
    assert bounded.mag_disturbed and endless.mag_disturbed
    errors = [_heading_error_deg({"quat": data["quat"][-1:]},
                                 np.array([est.quaternion]))[0] for est in (bounded, endless)]
    assert errors[0] < 5.0 and errors[1] > 19.0  # measured 3.2 deg after 25 s
