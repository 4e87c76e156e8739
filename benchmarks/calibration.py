"""`sbmb bench calibration`: our ellipsoid fits beside scipy's least_squares, against the truth.

1. Synthetic data with a known distortion: parameter errors (ours, scipy), our distance from scipy,
   time per fit and the ratio.
2. The simulated MPU-9250 with DEMO_DISTORTION, collected through the motion scripts: errors, norm
   spreads before/after, and the tilt-compensated compass heading on a simulated ride.
3. Real magnetometer data (BROAD trials, already calibrated by their authors): norm spread before/after.
"""

import math
import os
import time

import numpy as np

from sbmb.calibration.collect import MAG_BLOCK, AccelCollector, GyroCollector, MagCollector, collect
from sbmb.calibration.ellipsoid import fit_ellipsoid, fit_magnetometer
from sbmb.calibration.quality import norm_spread_pct
from sbmb.sim.calibration_motion import DEMO_DISTORTION, _rotation_zyx, scripted_imu
from sbmb.params import load_params


BROAD_TRIALS = ("02_undisturbed_slow_rotation_B", "07_undisturbed_fast_rotation_B",
                "21_undisturbed_fast_combined")


def add_arguments(parser):
    parser.add_argument("--data", metavar="DIR",
                        help="folder of BROAD .mat trials (default: $SBMB_BROAD_DIR, else "
                        "../shared/data/broad beside the checkout; absent: part 3 is skipped)")


def _directions(n, rng):
    d = rng.normal(size=(n, 3))
    return d / np.linalg.norm(d, axis=1)[:, None]


def scipy_fit(raw):
    """The peer: scipy least_squares on |W (raw - c)| - 1, W symmetric, from the centroid and a sphere."""
    from scipy.optimize import least_squares

    def residuals(p):
        q = p[3:]
        w = np.array([[q[0], q[3], q[4]], [q[3], q[1], q[5]], [q[4], q[5], q[2]]])
        return np.linalg.norm((raw - p[:3]) @ w, axis=1) - 1.0

    centre = raw.mean(axis=0)
    scale = 1.0 / np.sqrt(((raw - centre) ** 2).sum(axis=1).mean())
    p = least_squares(residuals, np.concatenate([centre, [scale] * 3, [0.0] * 3]), method="lm",
                      xtol=1e-15, ftol=1e-15, gtol=1e-15).x
    q = p[3:]
    return p[:3], np.array([[q[0], q[3], q[4]], [q[3], q[1], q[5]], [q[4], q[5], q[2]]])


def _timed(f, *args, repeat=5):
    f(*args)  # warm up
    start = time.perf_counter()
    for _ in range(repeat):
        out = f(*args)
    return out, (time.perf_counter() - start) / repeat


def synthetic(rng):
    print("1. Synthetic data, known distortion (errors: max abs over the entries)")
    print("   %-26s %12s %12s %12s %9s %9s %6s" % ("", "ours-truth", "scipy-truth", "ours-scipy",
                                                   "ours [ms]", "scipy[ms]", "ratio"))
    soft = np.array([[1.12, 0.06, -0.04], [0.06, 0.90, 0.05], [-0.04, 0.05, 1.03]])
    hard = np.array([25.0, -41.0, 12.5])
    acc_scale = np.array([[1.03, 0.012, -0.008], [0.012, 0.975, 0.015], [-0.008, 0.015, 1.021]])
    acc_bias = np.array([0.31, -0.22, 0.45])
    cases = (
        ("mag 1500 pts, 0.2 uT noise", 49.25 * _directions(1500, rng) @ soft.T + hard, 0.2, hard,
         np.linalg.inv(soft) / 49.25),
        ("accel 30 poses, 3 mm/s^2", 9.81 * _directions(30, rng) @ acc_scale.T + acc_bias, 0.003, acc_bias,
         np.linalg.inv(acc_scale) / 9.81),
    )
    for label, clean, noise, offset_true, w_true in cases:
        raw = clean + rng.normal(scale=noise, size=clean.shape)
        ours, t_ours = _timed(fit_ellipsoid, raw, "full")
        (c_scipy, w_scipy), t_scipy = _timed(scipy_fit, raw)
        unit = "uT" if label.startswith("mag") else "m/s^2"
        radius = 49.25 if unit == "uT" else 9.81
        rows = (("offset [%s]" % unit, ours.offset, c_scipy, offset_true, 1.0),
                ("matrix (x radius)", ours.matrix, w_scipy, w_true, radius))
        print("   %s" % label)
        for name, a, b, truth, k in rows:
            print("     %-24s %12.2e %12.2e %12.2e %9.2f %9.2f %6.2f" % (
                name, k * np.abs(a - truth).max(), k * np.abs(b - truth).max(), k * np.abs(a - b).max(),
                1e3 * t_ours, 1e3 * t_scipy, t_ours / t_scipy))


def ride(duration_s=40.0, rate_hz=100.0):
    """A full turn in 40 s, leaning +-15 deg at 0.25 Hz and pitching +-3 deg: (roll, pitch, yaw) [rad]."""
    t = np.arange(0.0, duration_s, 1.0 / rate_hz)
    return (np.radians(15.0) * np.sin(2 * np.pi * t / 4.0), np.radians(3.0) * np.sin(2 * np.pi * t / 7.0),
            2 * np.pi * t / duration_s)


def heading_rms_deg(mag, roll, pitch, yaw, declination):
    """RMS error [deg] of the tilt-compensated heading atan2(-Yh, Xh) given the true roll and pitch."""
    level = np.array([_rotation_zyx(r, p, 0.0) @ m for m, r, p in zip(mag, roll, pitch)])
    error = np.arctan2(-level[:, 1], level[:, 0]) + declination - yaw
    error = (error + math.pi) % (2 * math.pi) - math.pi
    return float(np.degrees(np.sqrt(np.mean(error ** 2))))


def ride_mag(params, roll, pitch, yaw, seed=1):
    from sbmb.sim.imu_model import ImuErrorModel

    model = ImuErrorModel(params, params.loop.rate_hz, seed=seed)
    field = np.array(params.sensor_model.mag_field_ut)
    out = []
    for k, (r, p, y) in enumerate(zip(roll, pitch, yaw)):
        to_body = _rotation_zyx(r, p, y).T
        out.append(model.sample(k / params.loop.rate_hz, (0.0, 0.0, 0.0), tuple(to_body @ [0.0, 0.0, -9.81]),
                                tuple(to_body @ field)).mag)
    return np.array(out)


def simulated():
    params = load_params().replace(**DEMO_DISTORTION)
    m = params.sensor_model
    print("\n2. Simulated MPU-9250 (sbmb.sim.imu_model) with DEMO_DISTORTION, through the motion scripts")

    def run(sensor, collector):
        imu, clock, rate_hz, duration_s = scripted_imu(params, sensor)
        return collect(imu, clock, collector, rate_hz, duration_s + 1.0).fit()

    gyro = run("gyro", GyroCollector())
    print("   gyro bias error %.4f deg/s (max abs; bias %s deg/s)" % (
        np.degrees(np.abs(gyro.bias - np.radians(m.gyro_bias_dps)).max()), list(m.gyro_bias_dps)))
    acc_collector = AccelCollector()
    acc = run("accel", acc_collector)
    m_true = np.diag(1.0 / np.array(m.accel_scale))
    print("   accel: B error %.2e m/s^2, M error %.2e, norm spread %.3f %% -> %.4f %% (%d poses)" % (
        np.abs(acc.bias - m.accel_bias_m_s2).max(), np.abs(acc.matrix - m_true).max(),
        acc.quality["norm_spread_before_pct"], acc.quality["norm_spread_after_pct"], acc.quality["points"]))
    c_scipy, w_scipy = scipy_fit(np.array(acc_collector.detector.poses))
    print("          scipy on the same poses: B differs by %.1e m/s^2, M by %.1e" % (
        np.abs(acc.bias - c_scipy).max(), np.abs(acc.matrix - 9.81 * w_scipy).max()))
    mag = run("mag", MagCollector())
    soft = np.array(m.mag_soft_iron)
    a_true = np.linalg.inv(soft) * np.cbrt(np.linalg.det(soft))
    field = np.linalg.norm(m.mag_field_ut) * np.cbrt(np.linalg.det(soft))
    print("   mag (%s): b error %.3f uT, A error %.2e, field %.3f uT (true %.3f), norm spread %.2f %% -> "
          "%.3f %% (%d points of %d samples)" % (
              mag.kind, np.abs(mag.hard_iron - m.mag_hard_iron_ut).max(),
              np.abs(mag.soft_iron - a_true).max(),
              mag.field_strength_ut, field, mag.quality["norm_spread_before_pct"],
              mag.quality["norm_spread_after_pct"], mag.quality["points"], MAG_BLOCK))
    roll, pitch, yaw = ride(rate_hz=params.loop.rate_hz)
    declination = math.atan2(m.mag_field_ut[1], m.mag_field_ut[0])
    noisy = ride_mag(params, roll, pitch, yaw)
    clean = ride_mag(params.replace(sensor_model__mag_noise_ut=0.0), roll, pitch, yaw)
    means = [a.reshape(-1, MAG_BLOCK,
                       *a.shape[1:]).mean(axis=1) for a in (mag.calibrate(noisy), roll, pitch, yaw)]
    horizontal = math.hypot(m.mag_field_ut[0], m.mag_field_ut[1])
    print("   compass heading RMS on a 40 s ride (roll +-15 deg, a full turn), true roll/pitch:")
    print("     uncalibrated %.2f deg | calibrated: per sample %.2f deg (noise %.1f uT / %.1f uT horizontal "
          "= %.2f deg), 0.1 s means %.2f deg, noise-free readings %.3f deg" % (
              heading_rms_deg(noisy, roll, pitch, yaw, declination),
              heading_rms_deg(mag.calibrate(noisy), roll, pitch, yaw, declination), m.mag_noise_ut,
              horizontal, math.degrees(m.mag_noise_ut / horizontal), heading_rms_deg(*means, declination),
              heading_rms_deg(mag.calibrate(clean), roll, pitch, yaw, declination)))
    print("   per-sample norm spread after calibration %.2f %% (noise %.1f uT on a %.1f uT field: %.2f %%)"
          % (
        norm_spread_pct(mag.calibrate(noisy)), m.mag_noise_ut, field, 100 * m.mag_noise_ut / field))


def broad(given):
    from sbmb.broad import find_folder, read_trial
    from sbmb.errors import UserError

    print("\n3. Real magnetometer data: BROAD trials (IMU already calibrated by the authors), %d-sample means"
          % MAG_BLOCK)
    try:
        folder = find_folder(given)
    except UserError as exc:
        if given:
            raise
        print("   skipped: %s" % exc)
        return
    for trial in BROAD_TRIALS:
        path = os.path.join(folder, trial + ".mat")
        if not os.path.exists(path):
            print("   %s: missing" % trial)
            continue
        mag = read_trial(path, need_truth=False)["mag"]
        mag = mag[np.isfinite(mag).all(axis=1)]
        points = mag[: len(mag) // MAG_BLOCK * MAG_BLOCK].reshape(-1, MAG_BLOCK, 3).mean(axis=1)
        ours = fit_magnetometer(points, "full")
        c_scipy, w_scipy = scipy_fit(points)
        print("   %-32s norm spread %.2f %% -> ours %.3f %%, scipy %.3f %%; field %.2f uT, b %s uT" % (
            trial, ours.quality["norm_spread_before_pct"], ours.quality["norm_spread_after_pct"],
            norm_spread_pct((points - c_scipy) @ w_scipy), ours.field_strength_ut,
            "(" + ", ".join("%.2f" % v for v in ours.hard_iron) + ")"))


def run(args):
    synthetic(np.random.default_rng(0))
    simulated()
    broad(args.data)
    return 0
