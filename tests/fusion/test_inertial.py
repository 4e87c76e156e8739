"""The inertial-frame AHRS (inertial6 / inertial9): exact on noise-free motion, its gyro bias at rest
and in motion, its gyro scale learning, and its magnetic-disturbance rejection."""

import math

import numpy as np

from fusion_data import dataset, rms_errors, run
from sbmb.fusion.lowpass import VectorLowPass
from sbmb.fusion.registry import make_estimator

RATE_HZ = 100.0
BIAS = (0.006, -0.004, 0.003)  # rad/s (0.34, -0.23, 0.17 deg/s)


def test_the_low_pass_starts_from_the_mean_then_settles_like_a_second_order_filter():
    lp = VectorLowPass(1, 1.0)
    assert lp.step([3.0], 0.1) == [3.0] and lp.step([1.0], 0.1) == [2.0]  # running mean while t < tau
    for _ in range(8):
        lp.step([2.0], 0.1)
    out = [lp.step([12.0], 0.1)[0] for _ in range(600)]  # a step of 10 from the mean 2
    assert abs(out[-1] - 12.0) < 1e-6
    assert 0.0 < max(out) - 12.0 < 0.5  # Butterworth: a small overshoot (4 %), no ringing beyond it


def test_noise_free_rotation_is_followed_exactly():
    data = dataset("rotation3d", RATE_HZ, noise=False, moving=False, duration_s=20.0)
    for name in ("inertial6", "inertial9"):
        est, q = run(name, data)
        err = rms_errors(data, q)
        assert err["inclination"] < 1e-5, name
        assert max(abs(v) for v in est.gyro_bias) < 1e-9 and max(abs(v) for v in est.gyro_matrix) < 1e-9
    assert err["heading"] < 1e-5


def _still(seconds, seed, bias=BIAS):
    rng = np.random.default_rng(seed)
    n = int(seconds * RATE_HZ)
    gyr = np.array(bias) + rng.normal(0.0, 0.002, (n, 3))
    acc = np.array([0.0, 0.0, -9.81]) + rng.normal(0.0, 0.03, (n, 3))
    return gyr, acc


def test_at_rest_the_gyro_measures_its_bias():
    gyr, acc = _still(20.0, seed=1)
    est = make_estimator("inertial6")
    rest = []
    for g, a in zip(gyr, acc):
        est.update(tuple(g), tuple(a), None, 1.0 / RATE_HZ)
        rest.append(est.at_rest)
    assert not any(rest[:140]) and all(rest[200:])  # rest_time 1.5 s
    assert max(abs(b - t) for b, t in zip(est.gyro_bias, BIAS)) < math.radians(0.01)
    off = make_estimator("inertial6", rest_time=1e9)  # never at rest: only the tilt correction teaches it
    for g, a in zip(gyr, acc):
        off.update(tuple(g), tuple(a), None, 1.0 / RATE_HZ)
    assert abs(off.gyro_bias[2] - BIAS[2]) > 0.5 * BIAS[2]  # the vertical axis is not seen by gravity at rest


def test_in_motion_the_tilt_correction_teaches_the_bias():
    """Rotation about all axes with hand-held accelerations: every body axis is horizontal at times, so
    the whole bias (synthetic_imu.GYRO_BIAS, 0.29-0.57 deg/s) is learned (within 0.2 deg/s after a
    minute: the motion estimate is built to hold a sigma of 0.1 deg/s), and learning it pays."""
    data = dataset("rotation3d", RATE_HZ, duration_s=60.0)
    est, q = run("inertial9", data)
    true_bias = (0.010, -0.007, 0.005)
    assert max(abs(b - t) for b, t in zip(est.gyro_bias, true_bias)) < math.radians(0.2)
    none, q_none = run("inertial9", data, bias_forgetting_time=1e9, bias_sigma_init=1e-9)  # bias held at 0
    assert max(abs(b) for b in none.gyro_bias) < 1e-6
    assert rms_errors(data, q)["inclination"] < 0.7 * rms_errors(data, q_none)["inclination"]


def test_a_gyro_scale_error_costs_less_with_the_learning_on():
    """Turns at 7 rad/s rms (BROAD's fast trials; the 10 Hz path played at 100 Hz), no noise, a 1 %
    scale error on x: the error it drives in fast turns is what the gyro-matrix step learns away."""
    data = dataset("rotation3d", 10.0, noise=False, moving=False, duration_s=600.0)
    data["gyr"] = data["gyr"] * 10.0 * np.array([1.01, 1.0, 1.0])
    data["rate_hz"], data["t"] = RATE_HZ, data["t"] / 10.0
    est, q = run("inertial6", data)
    off, q_off = run("inertial6", data, gyro_matrix_tau=0.0)
    # measured 0.91 vs 1.14 deg
    assert rms_errors(data, q)["inclination"] < 0.9 * rms_errors(data, q_off)["inclination"]
    assert 0.0 < est.gyro_matrix[0] < 0.01


def test_a_magnet_on_the_sensor_is_rejected():
    """synthetic_imu "magnet": a magnet attached for 45 s; a filter that fuses it turns with it."""
    data = dataset("magnet", RATE_HZ)
    est, q = run("inertial9", data)
    blind, q_blind = run("inertial9", data, mag_norm_tol=100.0, mag_dip_tol=4.0)  # never disturbed
    head, head_blind = rms_errors(data, q)["heading"], rms_errors(data, q_blind)["heading"]
    assert head < 0.5 * head_blind
    on = (data["t"] > 25.0) & (data["t"] < 60.0)
    disturbed = []
    est = make_estimator("inertial9")
    for k in range(len(data["t"])):
        est.update(tuple(data["gyr"][k]), tuple(data["acc"][k]), tuple(data["mag"][k]), 1.0 / RATE_HZ)
        disturbed.append(est.mag_disturbed)
    assert np.mean(np.array(disturbed)[on]) > 0.9 and not any(disturbed[:1500])


def _field(heading_deg, n):
    """n samples of a still, level sensor's field [uT] (north 20, down 45) turned by heading_deg."""
    a = math.radians(heading_deg)
    return [(20.0 * math.cos(a), -20.0 * math.sin(a), 45.0)] * n


def _yaw_after(mags, **settings):
    """|yaw| [deg] of inertial9 after each sample of a still, level sensor (no noise) seeing mags."""
    est = make_estimator("inertial9", **settings)
    out = []
    for m in mags:
        est.update((0.0, 0.0, 0.0), (0.0, 0.0, -9.81), m, 1.0 / RATE_HZ)
        out.append(abs(math.degrees(est.yaw)))
    return out


def test_the_heading_starts_as_the_mean_of_the_headings_seen():
    """A first field sample 10 deg off: the start's running mean forgets it after 10 s (1000 samples,
    1 % left), while mag_tau's gain alone would still hold exp(-10 / 25.5) = 68 % of it."""
    mags = _field(10.0, 1) + _field(0.0, 999)
    assert abs(_yaw_after(mags[:1])[0] - 10.0) < 1e-6  # the start's heading is the first sample's
    assert _yaw_after(mags)[-1] < 0.02
    assert abs(_yaw_after(mags, mag_init=False)[-1] - 10.0 * math.exp(-999 / 2550.0)) < 0.1


def test_after_the_start_the_heading_follows_with_mag_tau():
    """Once the running mean's gain falls below mag_tau's (25.5 s), a 10 deg turn of the field is
    followed with mag_tau: 63 % of it after 25.5 s."""
    yaw = _yaw_after(_field(0.0, 4000) + _field(10.0, 2550))
    assert abs(yaw[-1] - 10.0 * (1.0 - math.exp(-2550 / 2550.0))) < 0.1
