"""The peers of `sbmb bench fusion`, each behind one shape: run(data) -> (quaternions N x 4, us/sample).

Quaternions come back body -> world NED, (w, x, y, z), whatever frame the peer works in:
- vqf works in ENU: q_ned = Q_NED_ENU * q_enu.
- imufusion is run with its NED convention (acc and gyro in g and deg/s).
- ahrs Madgwick/Mahony use a z-up world (NWU): q_ned = Q_NED_NWU * q_nwu.
- ahrs EKF with frame='NED' wants the accelerometer negated and the field in nT; it is given the
  local field's dip when the data set knows it (synthetic), else its default (Munich).
- ahrs Mahony 9D (ahrs 0.4) fails the noise-free check under every frame mapping (8 deg pitch
  error at rest), so only its 6D form is run.
- filterpy: the 2-state angle+bias Kalman filter of thesis appendix VI, built from filterpy's
  KalmanFilter (roll and pitch; yaw 0), same settings as ours.
Every mapping is checked on noise-free data by `sbmb bench fusion` (error ~ 0).
Peers run at their default settings; only the sample rate is given.
"""

import math
import time

import numpy as np

S = math.sqrt(0.5)
Q_NED_ENU = np.array([0.0, S, S, 0.0])
Q_NED_NWU = np.array([0.0, 1.0, 0.0, 0.0])


def _left_multiply(p, q):
    pw, px, py, pz = p
    w, x, y, z = q[:, 0], q[:, 1], q[:, 2], q[:, 3]
    return np.stack([pw * w - px * x - py * y - pz * z, pw * x + px * w + py * z - pz * y,
                     pw * y - px * z + py * w + pz * x, pw * z + px * y - py * x + pz * w], axis=1)


def _timed(loop, n):
    start = time.perf_counter()
    out = loop()
    return out, (time.perf_counter() - start) / n * 1e6


def run_vqf(data, use_mag):
    from vqf import VQF
    gyr, acc, mag = (np.ascontiguousarray(data[k], dtype=float) for k in ("gyr", "acc", "mag"))
    n = len(gyr)
    out = np.zeros((n, 4))
    filt = VQF(1.0 / data["rate_hz"])

    def loop():
        for k in range(n):
            if use_mag:
                filt.update(gyr[k], acc[k], mag[k])
                out[k] = filt.getQuat9D()
            else:
                filt.update(gyr[k], acc[k])
                out[k] = filt.getQuat6D()
        return out

    q, us = _timed(loop, n)
    return _left_multiply(Q_NED_ENU, q), us


def run_imufusion(data, use_mag):
    import imufusion
    gyr = np.degrees(data["gyr"])
    acc = data["acc"] / 9.80665
    mag = data["mag"]
    n = len(gyr)
    out = np.zeros((n, 4))
    ahrs = imufusion.Ahrs()
    settings = imufusion.AhrsSettings()
    settings.convention = imufusion.CONVENTION_NED
    settings.gain = 0.5  # the Fusion library's defaults (FusionAhrsInitialise)
    settings.acceleration_rejection = 90.0
    settings.magnetic_rejection = 90.0
    settings.sample_rate = data["rate_hz"]
    ahrs.set_settings(settings)

    def loop():
        for k in range(n):
            if use_mag:
                ahrs.update(gyr[k], acc[k], mag[k])
            else:
                ahrs.update_no_magnetometer(gyr[k], acc[k])
            out[k] = ahrs.get_quaternion()
        return out

    return _timed(loop, n)


def run_ahrs(data, kind, use_mag, dip_deg=None):
    from ahrs.filters import EKF, Madgwick, Mahony
    gyr, acc, mag = data["gyr"], data["acc"], data["mag"]
    n = len(gyr)
    rate = data["rate_hz"]
    out = np.zeros((n, 4))
    if kind == "ekf":
        acc = -acc
        mag = mag * 1000.0  # nT
        # mag given: 6 measurements; the local field's dip when known (default: Munich's)
        extra = {} if dip_deg is None else {"magnetic_ref": dip_deg}
        filt = EKF(mag=mag if use_mag else None, frequency=rate, frame="NED", **extra)
    elif kind == "madgwick":
        filt = Madgwick(frequency=rate)
    else:
        filt = Mahony(frequency=rate)
    q = _initial_quaternion(kind, acc[0], mag[0], use_mag)

    def loop():
        nonlocal q
        for k in range(n):
            if kind == "ekf":
                q = filt.update(q, gyr[k], acc[k], mag[k] if use_mag else None)
            elif use_mag:
                q = filt.updateMARG(q, gyr[k], acc[k], mag[k])
            else:
                q = filt.updateIMU(q, gyr[k], acc[k])
            out[k] = q
        return out

    result, us = _timed(loop, n)
    if kind != "ekf":
        result = _left_multiply(Q_NED_NWU, result)
    return result, us


def _initial_quaternion(kind, acc, mag, use_mag):
    """The peers' own start is the identity; all start from the first sample's acc/mag like ours."""
    from sbmb.fusion import quaternion as quat
    if kind == "ekf":
        q = quat.from_acc_mag(tuple(-acc), tuple(mag) if use_mag else None)
    else:
        q = quat.from_acc_mag(tuple(acc), tuple(mag) if use_mag else None)
        q = quat.multiply((0.0, 1.0, 0.0, 0.0), q)  # NED -> NWU
    return np.array(q)


def run_filterpy_kalman2(data, settings):
    """Roll and pitch, each a filterpy KalmanFilter with x = [angle, bias] (thesis appendix VI)."""
    from filterpy.kalman import KalmanFilter
    from sbmb.fusion import quaternion as quat
    gyr, acc = data["gyr"], data["acc"]
    n = len(gyr)
    dt = 1.0 / data["rate_hz"]
    filters = [make_filterpy_kalman2(settings, dt) for _ in range(2)]
    out = np.zeros((n, 4))

    def loop():
        for k in range(n):
            ax, ay, az = acc[k]
            angles = (math.atan2(-ay, -az), math.atan2(ax, math.sqrt(ay * ay + az * az)))
            for axis in range(2):
                kf = filters[axis]
                if k == 0:
                    kf.x[0, 0] = angles[axis]
                    continue
                kf.predict(u=gyr[k][axis])
                kf.update(angles[axis])
            out[k] = quat.from_euler(filters[0].x[0, 0], filters[1].x[0, 0], 0.0)
        return out

    return _timed(loop, n)


def make_filterpy_kalman2(settings, dt):
    """filterpy KalmanFilter for one axis: F = [[1, -dt], [0, 1]], B = [dt, 0], H = [1, 0]."""
    from filterpy.kalman import KalmanFilter
    kf = KalmanFilter(dim_x=2, dim_z=1, dim_u=1)
    kf.F = np.array([[1.0, -dt], [0.0, 1.0]])
    kf.B = np.array([[dt], [0.0]])
    kf.H = np.array([[1.0, 0.0]])
    kf.Q = np.diag([settings["q_angle"], settings["q_bias"]]) * dt
    kf.R = np.array([[settings["r_angle"]]])
    kf.P = np.diag([settings["p0_angle"], settings["p0_bias"]])
    kf.x = np.zeros((2, 1))
    return kf


def peer_runs(kalman2_settings):
    """(label, is_9d, run(data)) for every peer."""
    return [
        ("vqf 6D", False, lambda d: run_vqf(d, False)),
        ("vqf 9D", True, lambda d: run_vqf(d, True)),
        ("imufusion 6D", False, lambda d: run_imufusion(d, False)),
        ("imufusion 9D", True, lambda d: run_imufusion(d, True)),
        ("ahrs Madgwick 6D", False, lambda d: run_ahrs(d, "madgwick", False)),
        ("ahrs Madgwick 9D", True, lambda d: run_ahrs(d, "madgwick", True)),
        ("ahrs Mahony 6D", False, lambda d: run_ahrs(d, "mahony", False)),
        ("ahrs EKF 9D", True, lambda d: run_ahrs(d, "ekf", True, d.get("dip_deg"))),
        ("filterpy 2-state", False, lambda d: run_filterpy_kalman2(d, kalman2_settings)),
    ]
