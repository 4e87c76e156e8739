"""Synthetic IMU data sets with exact ground truth (offline, numpy).

Each set is a smooth orientation path q(t) (body FRD -> world NED) and a smooth position path; from
them come
- gyro sample k: the constant body rate that carries q[k-1] exactly to q[k] (so integrating the
  gyro with q <- q exp(w dt) reproduces the truth exactly, for any rate of motion),
- accelerometer: specific force R^T (a_world - g_world) at t[k], g_world = (0, 0, g),
- magnetometer: R^T B_world (+ disturbance),
then noise and a constant gyro bias (MPU-9250 figures), unless noise=False.

Sets: "bike" (sbmb.sim.synthetic_ride: a ride made independently of the bike filter's model; the
speed is what a wheel encoder would measure), "bike_model" (the bike filter's own model: the contact
point below the IMU moving at the given speed, IMU `BIKE_IMU_HEIGHT` above it, exact speed; for
checking the filter's compensation, not for scoring it), "rest_knocks" (at rest, knocked),
"rotation3d" (all-angle rotation, hand-held accelerations).
"""

import math

import numpy as np

from sbmb.sim import quat_np, synthetic_ride

GRAVITY = 9.81  # m/s^2
FIELD_NED = np.array([18.0, 0.0, 45.0])  # uT, a mid-European field (dip about 68 deg); the world frame is the
# magnetic one (declination 0), as in BROAD, so a 9D estimate is compared with no heading offset removed
BIKE_IMU_HEIGHT = 0.07  # m above the wheels' contact line (bike.toml)
DURATION_S = {"magnet": 130.0, "bike": 120.0, "bike_model": 120.0, "rest_knocks": 60.0, "rotation3d": 60.0}

GYRO_NOISE_DENSITY = 1.75e-4  # rad/s/sqrt(Hz) (MPU-9250: 0.01 deg/s/sqrt(Hz))
ACC_NOISE_DENSITY = 2.94e-3  # m/s^2/sqrt(Hz) (300 ug/sqrt(Hz))
MAG_NOISE_STD = 0.6  # uT per sample
GYRO_BIAS = np.array([0.010, -0.007, 0.005])  # rad/s (0.57, -0.40, 0.29 deg/s)

_STEP = 1e-3  # s, central-difference step for the lever-arm acceleration


# --- motion paths: (quaternion(t), world acceleration(t)) ---

def _bike_speed(t):
    """Forward speed [m/s]: speeding up, braking; and its derivative."""
    v = 3.0 + 1.2 * np.sin(2 * np.pi * t / 23.0) + 0.6 * np.sin(2 * np.pi * t / 5.3 + 0.7)
    dv = (1.2 * 2 * np.pi / 23.0 * np.cos(2 * np.pi * t / 23.0)
          + 0.6 * 2 * np.pi / 5.3 * np.cos(2 * np.pi * t / 5.3 + 0.7))
    return v, dv


def _bike_yaw(t):
    """Heading [rad] and yaw rate [rad/s]: left and right turns."""
    w1, w2 = 2 * np.pi / 17.0, 2 * np.pi / 6.1
    rate = 0.45 * np.sin(w1 * t) + 0.25 * np.sin(w2 * t + 1.0)
    yaw = 0.3 - 0.45 / w1 * np.cos(w1 * t) - 0.25 / w2 * np.cos(w2 * t + 1.0)
    return yaw, rate


def _bike_quat(t):
    v, _ = _bike_speed(t)
    yaw, rate = _bike_yaw(t)
    balance = np.arctan(v * rate / GRAVITY)  # the lean that balances the turn
    wobble = (np.radians(3.0) * np.sin(2 * np.pi * 0.8 * t)
              + np.radians(1.5) * np.sin(2 * np.pi * 2.3 * t + 0.4))
    pitch = np.radians(1.0) * np.sin(2 * np.pi * 0.31 * t)
    return quat_np.from_euler(balance + wobble, pitch, yaw)


def _bike_acc_world(t):
    """World acceleration of the IMU: the contact point's (dv/dt ahead, v * yaw rate sideways) plus
    the lever arm (0, 0, -h) in the body frame, differentiated twice."""
    v, dv = _bike_speed(t)
    yaw, rate = _bike_yaw(t)
    ahead = np.stack([np.cos(yaw), np.sin(yaw), 0 * yaw], -1)
    side = np.stack([-np.sin(yaw), np.cos(yaw), 0 * yaw], -1)
    contact = dv[:, None] * ahead + (v * rate)[:, None] * side
    lever = np.array([0.0, 0.0, -BIKE_IMU_HEIGHT])

    def arm(tt):
        return quat_np.to_matrix(_bike_quat(tt)) @ lever

    lever_acc = (arm(t + _STEP) - 2 * arm(t) + arm(t - _STEP)) / _STEP ** 2
    return contact + lever_acc


def _rest_quat(t):
    roll, pitch, yaw = np.radians(4.0) + 0 * t, np.radians(-3.0) + 0 * t, np.radians(40.0) + 0 * t
    for k, tk in enumerate(_knock_times()):
        after = t >= tk
        wob = np.where(after, np.exp(-(t - tk) / 0.12) * np.sin(2 * np.pi * 9.0 * (t - tk)), 0.0)
        roll = roll + np.radians(2.0) * wob * (1 if k % 2 else -1)
        pitch = pitch + np.radians(1.2) * wob
    return quat_np.from_euler(roll, pitch, yaw)


def _knock_times():
    return np.arange(5.0, DURATION_S["rest_knocks"] - 2.0, 4.3)


def _rest_acc_world(t):
    acc = np.zeros((len(t), 3))
    rng = np.random.default_rng(7)
    for tk in _knock_times():
        direction = rng.normal(size=3)
        direction /= np.linalg.norm(direction)
        pulse = np.where((t >= tk) & (t < tk + 0.03), np.sin(np.pi * (t - tk) / 0.03), 0.0)
        acc += 15.0 * pulse[:, None] * direction  # m/s^2, a 30 ms knock
    return acc


def _rotation_quat(t):
    r = np.stack([2.2 * np.sin(0.31 * t), 1.9 * np.sin(0.43 * t + 1.0), 2.6 * np.sin(0.23 * t + 2.0)], -1)
    return quat_np.from_rotvec(r)


def _rotation_acc_world(t):
    return np.stack([1.0 * np.sin(1.7 * t), 0.8 * np.sin(2.3 * t + 0.5), 0.6 * np.sin(1.1 * t + 2.0)], -1)


# "magnet": the all-angle rotation, with breaks (the sensor held still), and a magnet attached to the
# sensor (a body-fixed field, like BROAD's "attached magnet" trials) from MAGNET_ON_S to MAGNET_OFF_S,
# its longest break in the middle; then the field itself changes (NEW_FIELD_S on: indoors, a
# homogeneous field 20 % weaker and 7 deg steeper, still pointing north), which a filter should accept
# after enough motion (refusing it for good leaves the heading to the gyro).
MAGNET_BODY_UT = np.array([22.0, -14.0, 18.0])
MAGNET_ON_S, MAGNET_OFF_S, NEW_FIELD_S = 20.0, 65.0, 80.0
NEW_FIELD_NED = 0.8 * 48.47 * np.array([math.cos(math.radians(75.0)), 0.0, math.sin(math.radians(75.0))])
BREAKS_S = ((12.0, 17.0), (30.0, 50.0), (70.0, 76.0), (100.0, 106.0))


def _break_time(t):
    """Motion time: stands still during BREAKS_S (smooth 0.5 s ramps in and out)."""
    speed = np.ones_like(t)
    for start, end in BREAKS_S:
        speed *= 1.0 - np.clip((t - start) / 0.5, 0, 1) * (1.0 - np.clip((t - end) / 0.5, 0, 1))
    return (np.concatenate([[0.0],
                            np.cumsum(0.5 * (speed[1:] + speed[:-1]) * np.diff(t))]) if len(t) > 1 else t)


def _magnet_quat(t):
    return _rotation_quat(_break_time(t))


def _magnet_acc_world(t):
    return np.zeros((len(t), 3))


def _magnet_field(t, rot_t):
    """Body-frame field of the "magnet" set: earth field, the attached magnet, then the new field."""
    field = np.where((t >= NEW_FIELD_S)[:, None], NEW_FIELD_NED, FIELD_NED)
    mag = np.einsum("nij,nj->ni", rot_t, field)
    return mag + np.where(((t >= MAGNET_ON_S) & (t < MAGNET_OFF_S))[:, None], MAGNET_BODY_UT, 0.0)


PATHS = {
    "magnet": (_magnet_quat, _magnet_acc_world),
    "bike_model": (_bike_quat, _bike_acc_world),
    "rest_knocks": (_rest_quat, _rest_acc_world),
    "rotation3d": (_rotation_quat, _rotation_acc_world),
}


def make_dataset(name, rate_hz, noise=True, seed=1, duration_s=None, moving=True):
    """A dict: t [s], gyr [rad/s], acc [m/s^2], mag [uT] (N x 3, body FRD), quat (N x 4, truth), speed
    [m/s] (what the bike knows, or None), rate_hz, name, dip_deg; for "bike" also speed_true,
    speed_encoder, speed_motor. moving=False: the same rotations about a fixed point (no linear
    acceleration; not for "bike")."""
    duration = DURATION_S[name] if duration_s is None else duration_s
    extra = {}
    if name == "bike":
        truth = synthetic_ride.ride(rate_hz, duration)
        t, q, f_body = truth["t"], truth["quat"], truth["f_body"]
        estimates = synthetic_ride.speed_estimates(t, truth["speed"], rate_hz, seed)
        extra = {"speed_true": truth["speed"], "speed_encoder": estimates["encoder"],
                 "speed_motor": estimates["motor"]}
        speed = estimates["encoder"]
    else:
        quat_fn, acc_fn = PATHS[name]
        n = int(round(duration * rate_hz)) + 1
        t = np.arange(n) / rate_hz
        q = quat_np.continuous_sign(quat_fn(t))
        f_world = (acc_fn(t) if moving else np.zeros((n, 3))) - np.array([0.0, 0.0, GRAVITY])
        f_body = np.einsum("nij,nj->ni", np.transpose(quat_np.to_matrix(q), (0, 2, 1)), f_world)
        speed = _bike_speed(t)[0] if name == "bike_model" else None
    gyr = quat_np.gyro_from_path(q, rate_hz)
    rot_t = np.transpose(quat_np.to_matrix(q), (0, 2, 1))
    mag = _magnet_field(t, rot_t) if name == "magnet" else np.einsum("nij,j->ni", rot_t, FIELD_NED)
    acc = f_body
    if noise:
        rng = np.random.default_rng(seed)
        gyr = gyr + GYRO_BIAS + rng.normal(scale=GYRO_NOISE_DENSITY * math.sqrt(rate_hz / 2), size=gyr.shape)
        acc = acc + rng.normal(scale=ACC_NOISE_DENSITY * math.sqrt(rate_hz / 2), size=acc.shape)
        mag = mag + rng.normal(scale=MAG_NOISE_STD, size=mag.shape)
        if name == "bike_model":  # reaction-wheel motor vibration: translational, 37 Hz and 61 Hz
            vib = np.stack([0.6 * np.sin(2 * np.pi * 37.0 * t), 1.5 * np.sin(2 * np.pi * 37.0 * t + 1.0),
                            1.0 * np.sin(2 * np.pi * 61.0 * t + 2.0)], -1)
            acc = acc + vib
    dip_deg = math.degrees(math.atan2(FIELD_NED[2], math.hypot(FIELD_NED[0], FIELD_NED[1])))
    data = {"name": name, "rate_hz": float(rate_hz), "dip_deg": dip_deg, "t": t, "gyr": gyr, "acc": acc,
            "mag": mag, "quat": q, "speed": speed}
    data.update(extra)
    return data
