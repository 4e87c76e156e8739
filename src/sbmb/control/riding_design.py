"""The riding design model and the riding controllers' gains (offline: numpy, python-control).

The bike rides at speed v with the reaction wheel on the rear frame and the steer imposed by the servo.
Lean row of the Whipple equations (sbmb.control.whipple; rear frame without the wheel's spin inertia I2),
plus the wheel: its motor torque tau acts on the wheel and, reacted, on the rear frame about the roll axis:

    Mf lean'' + M_ls steer'' + v C1_ls steer' + g K0_ll lean + (g K0_ls + v^2 K2_ls) steer = -tau
    I2 (lean' + w)' = tau,   tau = k_t (U - k_e w) / R          (w: wheel speed relative to the frame)
    steer' = (s - steer) / T_servo                              (s: servo command; first-order lag)

(Mf, M_ls = M[0][0], M[0][1]; K0_ll, K0_ls = K0[0][0], K0[0][1]; ...). The steer row is not used: the
servo supplies whatever steer torque it takes. A first-order servo makes steer' jump with each new command,
so the states are chosen to stay continuous: z = (lean, p, W, steer) with the lean momentum
p = Mf lean' + M_ls steer' and the wheel's absolute speed W = lean' + w; inputs u = (U, s). The controllers
run on r = (lean, lean rate, wheel speed, steer, steer rate); `to_runtime` maps gains on z to gains on r.

Note: the thesis's standing model (eq. 5.7) counts I2 in the frame's inertia It under the motor torque;
this model (as Spong's reaction-wheel pendulum) uses the frame's inertia without it, It - I2.
"""

import numpy as np

from sbmb.control.plant_constants import PlantConstants
from sbmb.control.steer_servo import SteerServo
from sbmb.control.whipple import canonical_matrices

STATE = ("lean_rad", "lean_momentum_n_m_s", "wheel_absolute_speed_rad_s", "steer_rad")
RUNTIME_STATE = ("lean_rad", "lean_rate_rad_s", "wheel_speed_rad_s", "steer_rad", "steer_rate_rad_s")
INPUTS = ("wheel_voltage_v", "servo_command_rad")


class RidingModel:
    """The design model's coefficients for one bike (params)."""

    def __init__(self, params):
        c = PlantConstants(params)
        self.g = params.bike.g_m_s2
        self.M, self.C1, self.K0, self.K2 = (np.array(m) for m in canonical_matrices(params.geometry, self.g))
        self.i2 = c.wheel_inertia_kg_m2
        self.torque_per_volt = c.k_t_n_m_a / c.resistance_ohm
        self.k_e = c.k_e_v_s
        self.servo_time_constant_s = SteerServo(params).time_constant_s

    def runtime_rows(self):
        """Rows over (z, u) giving r = (lean, lean rate, wheel speed, steer, steer rate): 5 x 6."""
        mf, mls, ts = self.M[0, 0], self.M[0, 1], self.servo_time_constant_s
        lean = np.array([1.0, 0, 0, 0, 0, 0])
        steer = np.array([0, 0, 0, 1.0, 0, 0])
        steer_rate = (np.array([0, 0, 0, 0, 0, 1.0]) - steer) / ts
        lean_rate = (np.array([0, 1.0, 0, 0, 0, 0]) - mls * steer_rate) / mf
        wheel = np.array([0, 0, 1.0, 0, 0, 0]) - lean_rate
        return np.vstack([lean, lean_rate, wheel, steer, steer_rate])

    def matrices(self, v_m_s):
        """(A, B) of z' = A z + B u at speed v, z = STATE, u = INPUTS."""
        lean, lean_rate, wheel, steer, steer_rate = self.runtime_rows()
        torque = self.torque_per_volt * (np.array([0, 0, 0, 0, 1.0, 0]) - self.k_e * wheel)
        p_rate = (-v_m_s * self.C1[0, 1] * steer_rate - self.g * self.K0[0, 0] * lean
                  - (self.g * self.K0[0, 1] + v_m_s ** 2 * self.K2[0, 1]) * steer - torque)
        AB = np.vstack([lean_rate, p_rate, torque / self.i2, steer_rate])
        return AB[:, :4], AB[:, 4:]

    def runtime_from_state(self):
        """T (4 x 5) with z = T r: lean, p = Mf lean' + M_ls steer', W = lean' + w, steer."""
        mf, mls = self.M[0, 0], self.M[0, 1]
        return np.array([[1, 0, 0, 0, 0], [0, mf, 0, 0, mls], [0, 1, 1, 0, 0], [0, 0, 0, 1, 0]], dtype=float)

    def to_runtime(self, K):
        """Gains on z (a row per input) as gains on the runtime vector r: K_r r = K z."""
        return np.asarray(K) @ self.runtime_from_state()


def schedule_speeds(params):
    """The speeds the LQR table is designed at: 0, step, ..., max [m/s]."""
    c = params.controller
    n = int(round(c.riding_max_speed_m_s / c.riding_speed_step_m_s))
    return np.linspace(0.0, n * c.riding_speed_step_m_s, n + 1)


def _output_cost(model, q_runtime):
    """(Q, N, D'QD) of a cost on y = (lean, lean rate, wheel speed, steer) = C z + D u weighted by
    q_runtime: y'Qy = z'C'QCz + 2 z'C'QD u + u'D'QDu (lean rate and wheel speed depend on the command).
    Q and D'QD symmetric to the last bit (python-control refuses them otherwise)."""
    CD = model.runtime_rows()[:4]
    C, D = CD[:, :4], CD[:, 4:]
    Q = np.diag(q_runtime)
    CQC, DQD = C.T @ Q @ C, D.T @ Q @ D
    return 0.5 * (CQC + CQC.T), C.T @ Q @ D, 0.5 * (DQD + DQD.T)


def riding_weights(v_m_s, q_ride, r_ride, q_stand, r_stand, fade_speed_m_s):
    """(Q diagonal on (lean, lean rate, wheel speed, steer), (r wheel, r servo or None)) at speed v.

    At standstill the standing design's weights (q_stand on lean, lean rate, wheel speed; r_stand on the
    voltage): the wheel balances as the standing controller does, the servo is not used (None). With
    speed the weights move in log space to the riding ones, q_ride and r_ride[0], by the share
    beta = v^2 / (v^2 + fade^2), and the servo's weight falls as r_ride[1] (1 + (fade / v)^2): at speed
    the wheel costs more and steering less, so the bars balance the bike and the wheel helps."""
    q_stand = tuple(q_stand) + (q_ride[3],)
    if v_m_s <= 0.0:
        return list(q_stand), (r_stand, None)
    beta = 1.0 if fade_speed_m_s <= 0.0 else v_m_s ** 2 / (v_m_s ** 2 + fade_speed_m_s ** 2)
    q = [a ** (1.0 - beta) * b ** beta for a, b in zip(q_stand, q_ride)]
    r_wheel = r_stand ** (1.0 - beta) * r_ride[0] ** beta
    return q, (r_wheel, r_ride[1] * (1.0 + (fade_speed_m_s / v_m_s) ** 2))


def riding_lqr_gains(model, v_m_s, q_runtime, r_inputs, ts_s):
    """Discrete LQR (ZOH at ts_s) at speed v: K (2x4) on z, u = -K z, with the weights of
    riding_weights; r_inputs[1] None: the wheel alone (the servo's gain row is zero)."""
    import control

    from sbmb.control.design import discretize_zoh

    A, B = model.matrices(v_m_s)
    Q, N, R_extra = _output_cost(model, q_runtime)
    Ad, Bd = discretize_zoh(A, B, ts_s)
    # The output cost is sampled with the state; its cross term and D'QD carry over to the discrete cost.
    if r_inputs[1] is None:
        K, _, _ = control.dlqr(Ad, Bd[:, :1], Q, np.array([[r_inputs[0]]]) + R_extra[:1, :1], N[:, :1])
        return np.vstack([np.asarray(K), np.zeros((1, 4))])
    K, _, _ = control.dlqr(Ad, Bd, Q, np.diag(r_inputs) + R_extra, N)
    return np.asarray(K)


def wheel_only_gains(model, q_runtime, r, ts_s):
    """Discrete LQR of the wheel alone with the bars held straight: K (3) on (lean, lean rate, w)."""
    import control

    from sbmb.control.design import discretize_zoh

    A, B = model.matrices(0.0)
    A3, B3 = A[:3, :3], B[:3, :1]  # steer stays 0: the lean and wheel rows at any speed
    mf = model.M[0, 0]
    T3 = np.array([[1, 0, 0], [0, mf, 0], [0, 1, 1]], dtype=float)  # z3 = T3 (lean, lean', w)
    Ad, Bd = discretize_zoh(A3, B3, ts_s)
    Q = np.linalg.inv(T3).T @ np.diag(q_runtime) @ np.linalg.inv(T3)
    # symmetric to the last bit: python-control refuses it otherwise (e.g. q = 1e5, 1, 0.1)
    Q = 0.5 * (Q + Q.T)
    K, _, _ = control.dlqr(Ad, Bd, Q, np.array([[r]]))
    return (np.asarray(K) @ T3).ravel()


def design_riding(params):
    """The gains file's "riding" entry: the LQR table over speed and the wheel-only gains, on the runtime
    vector, for u = u_turn - K (r - r_turn)."""
    model = RidingModel(params)
    ts = 1.0 / params.loop.rate_hz
    c = params.controller
    speeds = schedule_speeds(params)
    table = []
    for v in speeds:
        q, r = riding_weights(v, c.riding_lqr_q, c.riding_lqr_r, c.fast_lqr_q, c.lqr_r,
                              c.riding_steer_fade_speed_m_s)
        table.append(model.to_runtime(riding_lqr_gains(model, v, q, r, ts)).tolist())
    return {
        "runtime_state": list(RUNTIME_STATE),
        "inputs": list(INPUTS),
        "law": "u = u_turn - K (r - r_turn)",
        "sample_time_s": ts,
        "lqr_q": list(c.riding_lqr_q),
        "lqr_r": list(c.riding_lqr_r),
        "standstill_q": list(c.fast_lqr_q),
        "standstill_r": c.lqr_r,
        "steer_fade_speed_m_s": c.riding_steer_fade_speed_m_s,
        "speeds_m_s": speeds.tolist(),
        "lqr_discrete": table,
        "wheel_lqr_discrete": wheel_only_gains(model, c.fast_lqr_q, c.lqr_r, ts).tolist(),
    }


def closed_loop_eigenvalues(params, riding_gains, speeds_m_s):
    """Per speed, the eigenvalues s = ln(z) / Ts of the sampled closed loop of the design model with the
    scheduled gains as the runtime interpolates them (no limits active)."""
    from sbmb.control.design import discretize_zoh
    from sbmb.control.riding import GainSchedule

    model = RidingModel(params)
    ts = riding_gains["sample_time_s"]
    schedule = GainSchedule(riding_gains["speeds_m_s"], riding_gains["lqr_discrete"])
    out = []
    for v in speeds_m_s:
        A, B = model.matrices(v)
        Ad, Bd = discretize_zoh(A, B, ts)
        Kz = np.array(schedule.at(max(0.0, v))) @ np.linalg.pinv(model.runtime_from_state())
        z = np.linalg.eigvals(Ad - Bd @ Kz)
        s = np.log(z.astype(complex)) / ts
        out.append(s[np.lexsort((s.imag, -s.real))])
    return out
