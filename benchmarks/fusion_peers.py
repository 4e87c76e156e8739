"""Every estimator of `sbmb bench fusion`, ours and the peers', behind one shape, run by one harness.

An entry is (label, is_9d, prepare): prepare(data) -> (step, inputs, to_ned), where inputs is the
list of per-sample argument tuples (built before the clock starts, in the estimator's own input
type), step(*inputs[k]) feeds one sample and returns the quaternion, and to_ned turns the collected
quaternions into body -> NED. `run(entry, data)` is the one timed loop for all of them: the same
loop, the same data access, one pass; `cost_us` the best of N such passes, for all alike.

Peers at their authors' recommended settings:
- vqf: VQF(Ts) defaults (its documentation: the defaults suit most cases). ENU: q_ned = Q_NED_ENU q.
- imufusion (xioTechnologies Fusion, as its README and advanced example): the Bias (gyroscope
  offset) module at its defaults (3 deg/s, 3 s) before the AHRS; AhrsSettings gain 0.5, gyroscope
  range 2000 deg/s, acceleration and magnetic rejection 10 deg, rejection timeout (recovery
  trigger period) 5 s; its own start-up (gain ramp over 3 s). NWU convention (imufusion 1.3's NED
  wants the accelerometer negated; NWU takes it as measured), like its examples; g and deg/s.
- ahrs Madgwick: its default gains (0.033 IMU, 0.041 MARG; ahrs implements no gyro-bias term).
  ahrs Mahony 6D: k_P 1.0, k_I 0.3 (its defaults; k_I is its gyro-bias integral). Mahony 9D fails
  the noise-free frame check under every mapping (ahrs 0.4), so it is not run. Both NWU: q_ned =
  Q_NED_NWU q; started from the first sample's acc/mag, as BROAD's example code starts Madgwick.
- ahrs EKF: its default noises (it has no bias state), frame NED (accelerometer negated), field in
  nT, magnetic_ref the local dip as its documentation asks (known for synthetic data, measured from
  the first second of a trial otherwise).
- filterpy: the 2-state angle+bias Kalman filter of thesis appendix VI from filterpy's
  KalmanFilter, same settings as our kalman2 (an oracle for it, not a competitor).
Every mapping is checked on noise-free data by `sbmb bench fusion` (error ~ 0).
"""

import math
import time

import numpy as np

from sbmb.sim import quat_np

MISSING_HINT = "pip install 'sbmb[bench]' (vqf, imufusion, ahrs, scipy)"


def missing_peers():
    """Names of the peer packages that cannot be imported (empty: all there)."""
    import importlib.util
    return [name for name in ("vqf", "imufusion", "ahrs", "filterpy",
                              "scipy") if importlib.util.find_spec(name) is None]


def _identity(q):
    return q


def _rows(array):
    return [row for row in np.ascontiguousarray(array, dtype=float)]


def ours(name, **settings):
    """prepare() for our registry estimator `name` (pure Python: tuples in, tuple out)."""
    from sbmb.fusion.registry import make_estimator

    def prepare(data):
        est = make_estimator(name, **settings)
        gyr, acc, mag = (data[k].tolist() for k in ("gyr", "acc", "mag"))
        n = len(gyr)
        dt = 1.0 / data["rate_hz"]
        speed = data["speed"].tolist() if data.get("speed") is not None else [None] * n
        inputs = [(tuple(gyr[k]), tuple(acc[k]), tuple(mag[k]), dt, speed[k]) for k in range(n)]

        def step(g, a, m, dt_s, v):
            est.update(g, a, m, dt_s, v)
            return est.quaternion
        return step, inputs, _identity
    return prepare


def _vqf(use_mag):
    def prepare(data):
        from vqf import VQF
        filt = VQF(1.0 / data["rate_hz"])
        if use_mag:
            def step(g, a, m):
                filt.update(g, a, m)
                return filt.getQuat9D()
            inputs = list(zip(_rows(data["gyr"]), _rows(data["acc"]), _rows(data["mag"])))
        else:
            def step(g, a):
                filt.update(g, a)
                return filt.getQuat6D()
            inputs = list(zip(_rows(data["gyr"]), _rows(data["acc"])))
        return step, inputs, lambda q: quat_np.multiply(quat_np.Q_NED_ENU, q)
    return prepare


def _imufusion(use_mag):
    def prepare(data):
        import imufusion
        rate = data["rate_hz"]
        bias = imufusion.Bias()
        bias.set_settings(imufusion.BiasSettings(sample_rate=rate))  # defaults: 3 deg/s, 3 s
        ahrs = imufusion.Ahrs()
        ahrs.set_settings(imufusion.AhrsSettings(
            sample_rate=rate, convention=imufusion.CONVENTION_NWU, gain=0.5, gyroscope_range=2000.0,
            acceleration_rejection=10.0, magnetic_rejection=10.0, rejection_timeout=5.0))
        gyr, acc = _rows(np.degrees(data["gyr"])), _rows(data["acc"] / 9.80665)
        if use_mag:
            def step(g, a, m):
                ahrs.update(bias.update(g), a, m)
                return ahrs.get_quaternion()
            inputs = list(zip(gyr, acc, _rows(data["mag"])))
        else:
            def step(g, a):
                ahrs.update_no_magnetometer(bias.update(g), a)
                return ahrs.get_quaternion()
            inputs = list(zip(gyr, acc))
        return step, inputs, lambda q: quat_np.multiply(quat_np.Q_NED_NWU, q)
    return prepare


def measured_dip_deg(data, seconds=1.0):
    """Magnetic dip [deg] from the mean acc and mag over the first `seconds` (the sensor held still)."""
    n = max(1, int(seconds * data["rate_hz"]))
    down = -np.mean(data["acc"][:n], axis=0)
    field = np.mean(data["mag"][:n], axis=0)
    return float(np.degrees(np.arcsin(np.dot(down, field) / np.linalg.norm(down) / np.linalg.norm(field))))


def _ahrs(kind, use_mag):
    def prepare(data):
        from ahrs.filters import EKF, Madgwick, Mahony

        from sbmb.fusion import quaternion as quat
        rate = data["rate_hz"]
        acc, mag = data["acc"], data["mag"]
        if kind == "ekf":
            dip = data.get("dip_deg")
            acc, mag = -acc, mag * 1000.0  # EKF NED wants the accelerometer negated, the field in nT
            filt = EKF(mag=mag if use_mag else None, frequency=rate, frame="NED",  # mag given: 9D
                       magnetic_ref=measured_dip_deg(data) if dip is None else dip)
            start = quat.from_acc_mag(tuple(data["acc"][0]), tuple(data["mag"][0]) if use_mag else None)
            to_ned = _identity
        else:
            filt = Madgwick(frequency=rate, gain=0.041 if use_mag else 0.033) if kind == "madgwick" else \
                Mahony(frequency=rate, k_P=1.0, k_I=0.3)
            start = quat.multiply((0.0, 1.0, 0.0, 0.0), quat.from_acc_mag(
                tuple(acc[0]), tuple(mag[0]) if use_mag else None))  # NED -> NWU
            to_ned = lambda q: quat_np.multiply(quat_np.Q_NED_NWU, q)  # noqa: E731
        state = [np.array(start)]
        if kind == "ekf":
            def step(g, a, m):
                state[0] = filt.update(state[0], g, a, m)
                return state[0]
        elif use_mag:
            def step(g, a, m):
                state[0] = filt.updateMARG(state[0], g, a, m)
                return state[0]
        else:
            def step(g, a, m):
                state[0] = filt.updateIMU(state[0], g, a)
                return state[0]
        inputs = list(zip(_rows(data["gyr"]), _rows(acc), _rows(mag) if use_mag else [None] * len(acc)))
        return step, inputs, to_ned
    return prepare


def _filterpy_kalman2(data):
    """Roll and pitch, each a filterpy KalmanFilter with x = [angle, bias] (thesis appendix VI)."""
    from sbmb.fusion import quaternion as quat
    from sbmb.fusion.registry import make_estimator
    settings = make_estimator("kalman2").settings
    dt = 1.0 / data["rate_hz"]
    filters = [make_filterpy_kalman2(settings, dt) for _ in range(2)]
    started = [False]

    def step(g, a):
        ax, ay, az = a
        angles = (math.atan2(-ay, -az), math.atan2(ax, math.sqrt(ay * ay + az * az)))
        for axis in range(2):
            kf = filters[axis]
            if not started[0]:
                kf.x[0, 0] = angles[axis]
                continue
            kf.predict(u=g[axis])
            kf.update(angles[axis])
        started[0] = True
        return quat.from_euler(filters[0].x[0, 0], filters[1].x[0, 0], 0.0)
    return step, list(zip(data["gyr"].tolist(), data["acc"].tolist())), _identity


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


PEERS = (
    ("vqf 6D", False, _vqf(False)),
    ("vqf 9D", True, _vqf(True)),
    ("imufusion 6D", False, _imufusion(False)),
    ("imufusion 9D", True, _imufusion(True)),
    ("ahrs Madgwick 6D", False, _ahrs("madgwick", False)),
    ("ahrs Madgwick 9D", True, _ahrs("madgwick", True)),
    ("ahrs Mahony 6D", False, _ahrs("mahony", False)),
    ("ahrs EKF 9D", True, _ahrs("ekf", True)),
    ("filterpy 2-state", False, _filterpy_kalman2),
)


def run(prepare, data):
    """(quaternions N x 4 body -> NED, us/sample) of one pass of the estimator over data."""
    step, inputs, to_ned = prepare(data)
    out = [None] * len(inputs)
    start = time.perf_counter()
    for k in range(len(inputs)):
        out[k] = step(*inputs[k])
    us = (time.perf_counter() - start) / len(inputs) * 1e6
    return to_ned(np.array(out, dtype=float)), us


def cost_us(prepare, data, repeats=3):
    """Best of `repeats` passes [us/sample] (a fresh estimator each pass), the same for every entry."""
    return min(run(prepare, data)[1] for _ in range(repeats))
