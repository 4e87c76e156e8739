"""A synthetic bike ride made independently of the `bike` filter's model (offline, numpy).

The `bike` filter assumes the point on the contact line below the IMU moves ahead at the speed it is
given, turning at the yaw rate, with the IMU straight above it at `imu_height`. This generator does
not share that model:
- Kinematics of a bicycle (Meijaard et al. 2007, first order): the rear contact point rolls without
  side slip; the yaw rate follows steer and steer rate through wheelbase, trail and steer-axis tilt,
  psi' = (v delta + c delta') cos(lambda) / w. The rider's steer is a slow turn pattern plus
  corrections; the lean balances the turn plus the reaction wheel's wobble and a push.
- A road with bumps: each wheel follows the profile, so the frame heaves and pitches.
- The IMU sits 0.11 m ahead of the rear contact, 0.018 m right of the symmetry plane and 0.075 m up
  (bike.toml, which the filter is given, says 0.07 m: a 5 mm measuring error).
- The frame flexes: torsion (17 Hz) and bending (23 Hz) of the IMU mount, excited by the road,
  and the motors shake it (37 Hz, 61 Hz translation), all growing with speed.
- A stop: the bike slows to standstill, balances for 10 s, and rides off again.
Positions come from integrating the path on a 4 kHz grid; the IMU's acceleration is their exact
second derivative there (central differences of the lever arm, the contact point's analytically).
Sensor errors (noise, bias, field) are synthetic_imu's.

The speed the bike would really know (`speed_estimates`): "encoder" — a 16-pulse Hall sensor on the
rear wheel, pulses counted over the last 0.2 s, wheel radius configured 2.5 % large; "motor" — the
drive motor's model: the speed its command would give unloaded, 10-20 % high (load, battery), with
the model's own lag (0.3 s). Plus "exact" and scaled versions for the sensitivity rows.
"""

import math

import numpy as np

from sbmb.sim import quat_np

WHEELBASE_M = 0.32
TRAIL_M = 0.025
STEER_AXIS_TILT_RAD = math.radians(18.0)
WHEEL_RADIUS_M = 0.040
IMU_POSITION_M = np.array([0.11, 0.018, -0.075])  # body FRD, from the rear contact point
GRAVITY = 9.81
FINE_RATE_HZ = 4000.0
ENCODER_PULSES = 16
ENCODER_WINDOW_S = 0.2
ENCODER_RADIUS_ERROR = 1.025
MOTOR_LAG_S = 0.3


def _smooth_step(t, t0, ramp):
    """0 before t0, 1 after t0 + ramp, a cosine in between."""
    x = np.clip((t - t0) / ramp, 0.0, 1.0)
    return 0.5 - 0.5 * np.cos(np.pi * x)


def _speed(t):
    """Rear-wheel forward speed [m/s]: start from rest, ride, stop 60-70 s, ride on."""
    cruise = 2.5 + 0.8 * np.sin(2 * np.pi * t / 23.0) + 0.4 * np.sin(2 * np.pi * t / 5.3 + 0.7)
    moving = _smooth_step(t, 0.5, 3.0) * (1.0 - _smooth_step(t, 57.0, 3.0) + _smooth_step(t, 70.0, 3.0))
    return cruise * moving


def _steer(t):
    """Steer angle [rad]: turns left and right, the rider's small corrections."""
    return (0.05 * np.sin(2 * np.pi * t / 17.0) + 0.03 * np.sin(2 * np.pi * t / 6.1 + 1.0)
            + 0.006 * np.sin(2 * np.pi * 1.3 * t + 0.3) + 0.004 * np.sin(2 * np.pi * 2.9 * t + 2.0))


def _road(s):
    """Road height [m] at distance s [m]: bumps of a few mm."""
    return (0.003 * np.sin(2 * np.pi * s / 1.7) + 0.002 * np.sin(2 * np.pi * s / 0.61 + 1.0)
            + 0.001 * np.sin(2 * np.pi * s / 0.23 + 2.0))


def _lowpass(x, tau, dt):
    out = np.empty_like(x)
    k = dt / (tau + dt)
    acc = x[0]
    for i in range(len(x)):
        acc += k * (x[i] - acc)
        out[i] = acc
    return out


def speed_estimates(t, v, rate_hz, seed=1):
    """{"encoder", "motor"}: what the bike would know of its speed v [m/s] at the loop's samples t."""
    rng = np.random.default_rng(seed + 100)
    distance = np.concatenate([[0.0], np.cumsum(0.5 * (v[1:] + v[:-1]) * np.diff(t))])
    arc = 2 * np.pi * WHEEL_RADIUS_M / ENCODER_PULSES
    pulses = np.floor(distance / arc + rng.uniform())  # the wheel's phase at the start is unknown
    window = int(round(ENCODER_WINDOW_S * rate_hz))
    counted = pulses - np.concatenate([np.full(window, pulses[0]), pulses[:-window]])
    encoder = counted * arc * ENCODER_RADIUS_ERROR / ENCODER_WINDOW_S
    gain = 1.15 + 0.05 * np.sin(2 * np.pi * t / 41.0)  # unloaded speed per volt vs the ride's load
    motor = gain * _lowpass(v, MOTOR_LAG_S, 1.0 / rate_hz)
    return {"encoder": encoder, "motor": motor}


def ride(rate_hz, duration_s=120.0):
    """Truth at the IMU, sampled at rate_hz: dict t, quat (body -> NED), f_body (specific force,
    m/s^2, motor vibration included), speed (rear wheel, m/s)."""
    factor = max(1, int(round(FINE_RATE_HZ / rate_hz)))
    fine_dt = 1.0 / (rate_hz * factor)
    n = int(round(duration_s * rate_hz)) + 1
    tf = np.arange((n - 1) * factor + 1 + 2) * fine_dt - fine_dt  # one extra point at each end
    v, delta = _speed(tf), _steer(tf)
    dv, ddelta = np.gradient(v, fine_dt), np.gradient(delta, fine_dt)
    yaw_rate = (v * delta + TRAIL_M * ddelta) * math.cos(STEER_AXIS_TILT_RAD) / WHEELBASE_M
    yaw = 0.4 + np.concatenate([[0.0], np.cumsum(0.5 * (yaw_rate[1:] + yaw_rate[:-1]) * fine_dt)])
    distance = np.concatenate([[0.0], np.cumsum(0.5 * (v[1:] + v[:-1]) * fine_dt)])
    rear, front = _road(distance), _road(distance + WHEELBASE_M)
    pitch = np.arctan((front - rear) / WHEELBASE_M)  # nose up when the front wheel is higher
    push = np.where(tf > 40.0,
                    np.radians(4.0) * np.exp(-(tf - 40.0) / 0.6) * np.sin(2 * np.pi * 0.9 * (tf - 40.0)), 0.0)
    wobble = (np.radians(2.0) * np.sin(2 * np.pi * 0.8 * tf)
              + np.radians(1.0) * np.sin(2 * np.pi * 2.3 * tf + 0.4))
    lean = np.arctan(v * yaw_rate / GRAVITY) + wobble + push
    q_frame = quat_np.from_euler(lean, pitch, yaw)
    shake = np.clip(v / 2.5, 0.0, 1.5)  # the road and motors shake the frame more at speed
    torsion = np.radians(0.15) * shake * np.sin(2 * np.pi * 17.0 * tf + 0.5)
    bending = np.radians(0.10) * shake * np.sin(2 * np.pi * 23.0 * tf + 1.5)
    q_imu = quat_np.multiply(q_frame, quat_np.from_rotvec(np.stack([torsion, bending, 0 * tf], -1)))
    # m, body
    mount_flex = np.stack([0 * tf, 0 * tf, 0.00008 * shake * np.sin(2 * np.pi * 23.0 * tf + 1.5)], -1)
    lever = np.einsum("nij,nj->ni", quat_np.to_matrix(q_frame), IMU_POSITION_M + mount_flex)
    lever[:, 2] -= rear  # the rear contact rides on the road (NED: up is -z)
    ahead = np.stack([np.cos(yaw), np.sin(yaw), 0 * yaw], -1)
    right = np.stack([-np.sin(yaw), np.cos(yaw), 0 * yaw], -1)
    a_world = (dv[:, None] * ahead + (v * yaw_rate)[:, None] * right)[1:-1]
    a_world += (lever[2:] - 2 * lever[1:-1] + lever[:-2]) / fine_dt ** 2
    pick = slice(0, None, factor)
    q, a_world, t = q_imu[1:-1][pick], a_world[pick], tf[1:-1][pick]
    rot_t = np.transpose(quat_np.to_matrix(q), (0, 2, 1))
    f_body = np.einsum("nij,nj->ni", rot_t, a_world - np.array([0.0, 0.0, GRAVITY]))
    motors = np.stack([0.6 * np.sin(2 * np.pi * 37.0 * t), 1.5 * np.sin(2 * np.pi * 37.0 * t + 1.0),
                       1.0 * np.sin(2 * np.pi * 61.0 * t + 2.0)], -1)
    f_body += motors * np.clip(v[1:-1][pick] / 2.5, 0.2, 1.5)[:, None]  # the reaction wheel runs at rest too
    return {"t": t, "quat": quat_np.continuous_sign(q), "f_body": f_body, "speed": v[1:-1][pick]}
