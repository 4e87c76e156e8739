"""The standing plant's 4-state step with the winding's fast L/R mode solved in closed form (pure Python).

The current is i = i_s + e, i_s = (U - k_e w) / R the settled current at the wheel speed. Then
L e' = -R e + L (k_e / R) w': e decays with tau_e = L / R towards the lag of a wheel speed changing at
w', lag = tau_e (k_e / R) w', in closed form over the step, e = lag + d exp(-t / tau_e). The mechanics
run by RK4 at i_s; the torque k_t e adds to them its integral: the decaying part d as an impulse at the
step's start (it is over within a few tau_e of it), the lean corrected by where its centre really
falls, the lag spread over the step. So the step is not bound to L / R (explicit RK4 on the whole model
diverges beyond 2.8 L / R).
"""

import math

from sbmb.control.model import W_STICTION_RAD_S, rk4_step


def split_step(plant, x, h):
    """One step of the 4-state model as split_4state, for any of the plant's frame states (held, wheel
    locked, pushed): plant's own derivatives, source and series resistance."""
    c = plant.c
    r = c.resistance_ohm + plant.series_ohm
    source, ke = plant.source_v, c.k_e_v_s

    def slow(y):
        return plant._derivatives(y + ((source - ke * y[2]) / r,))[:3]

    if plant.wheel_locked:
        to_rate = to_wheel = 0.0
    elif plant.held:
        to_rate, to_wheel = 0.0, c.k_t_n_m_a / c.wheel_inertia_kg_m2
    else:
        to_rate = -c.k_t_n_m_a / c.lean_inertia_kg_m2
        to_wheel = c.k_t_n_m_a / c.wheel_inertia_kg_m2 - to_rate
    tau_e = c.inductance_h / r
    decay = math.exp(-h / tau_e)
    one = tau_e * (1.0 - decay)
    lag = ke / r * tau_e * slow(x[:3])[2]
    d = x[3] - (source - ke * x[2]) / r - lag
    kick = d * one
    m = rk4_step(slow, (x[0] + to_rate * d * (tau_e * (h - one) - one * h), x[1] + to_rate * kick,
                        x[2] + to_wheel * kick), h)
    w = m[2] + to_wheel * lag * h
    return (m[0] + to_rate * 0.5 * lag * h * h, m[1] + to_rate * lag * h, w,
            (source - ke * w) / r + lag + d * decay)


def split_4state(k, x, voltage, series_ohm, push_torque, h, steps):
    """The 4-state model (eq. 5.7-5.10 as control.model.derivatives_4state) with the frame free, written
    out (the simulation's hot path; the same step as split_step); k: Plant's constants (g, it, i2, kt, ke,
    r, 1 / L, b, td, ws)."""
    sin, tanh, exp = math.sin, math.tanh, math.exp
    g, it, i2, kt, ke, r, inv_l, b, td, ws = k
    r = r + series_ohm
    tau_e = 1.0 / (r * inv_l)
    kr = kt / r
    to_rate = -kt / it
    to_wheel = kt / i2 - to_rate
    decay = exp(-h / tau_e)
    one = tau_e * (1.0 - decay)
    lean_per_kick = tau_e * (h - one) - one * h
    lag_per_w_dot = ke / r * tau_e
    lean, rate, w, i = x
    h2, h6 = 0.5 * h, h / 6.0
    hh2 = 0.5 * h * h
    for _ in range(steps):
        tau = kr * (voltage - ke * w) - b * w - td * tanh(w / ws)
        lag = lag_per_w_dot * (tau / i2 - (g * sin(lean) + push_torque - tau) / it)
        d = i - (voltage - ke * w) / r - lag
        lean += to_rate * d * lean_per_kick
        rate += to_rate * d * one
        w += to_wheel * d * one
        tau = kr * (voltage - ke * w) - b * w - td * tanh(w / ws)
        a1 = (g * sin(lean) + push_torque - tau) / it
        w1 = tau / i2 - a1
        r1 = rate
        wm = w + h2 * w1
        tau = kr * (voltage - ke * wm) - b * wm - td * tanh(wm / ws)
        a2 = (g * sin(lean + h2 * r1) + push_torque - tau) / it
        w2 = tau / i2 - a2
        r2 = rate + h2 * a1
        wm = w + h2 * w2
        tau = kr * (voltage - ke * wm) - b * wm - td * tanh(wm / ws)
        a3 = (g * sin(lean + h2 * r2) + push_torque - tau) / it
        w3 = tau / i2 - a3
        r3 = rate + h2 * a2
        wm = w + h * w3
        tau = kr * (voltage - ke * wm) - b * wm - td * tanh(wm / ws)
        a4 = (g * sin(lean + h * r3) + push_torque - tau) / it
        w4 = tau / i2 - a4
        r4 = rate + h * a3
        lean += h6 * (r1 + 2.0 * (r2 + r3) + r4) + to_rate * lag * hh2
        rate += h6 * (a1 + 2.0 * (a2 + a3) + a4) + to_rate * lag * h
        w += h6 * (w1 + 2.0 * (w2 + w3) + w4) + to_wheel * lag * h
        i = (voltage - ke * w) / r + lag + d * decay
    return (lean, rate, w, i)


def imu_motion_4state(plant, height_m):
    """Plant.imu_motion of the 4-state plant written out (the same arithmetic as its derivatives and
    sim.kinematics: the board remembers it several times a period)."""
    if plant.held or plant.wheel_locked or plant.t_s < plant.push_until_s:
        lean_acc = plant.lean_acceleration()
    else:
        c = plant.c
        w = plant.x[2]
        friction = c.viscous_friction_n_m_s * w + c.static_friction_n_m * math.tanh(w / W_STICTION_RAD_S)
        lean_acc = (c.gravity_torque_n_m * math.sin(plant.x[0]) - (c.k_t_n_m_a * plant.x[3] - friction)) \
            / c.lean_inertia_kg_m2
    lean, rate = plant.x[0], plant.x[1]
    g = plant.c.g_m_s2
    acc = (0.0, height_m * lean_acc - g * math.sin(lean), height_m * rate ** 2 - g * math.cos(lean))
    return (rate, 0.0, 0.0), acc, (math.cos(0.5 * lean), math.sin(0.5 * lean), 0.0, 0.0)
