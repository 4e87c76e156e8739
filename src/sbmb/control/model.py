"""Nonlinear plant models (pure Python, MicroPython-safe) of the reaction-wheel bike.

State and input conventions (lean > 0: right side down; motor voltage U > 0 accelerates the wheel in the
direction that pushes the frame back towards upright from a positive lean):

- 3-state, thesis eq. 5.13-5.18: x = (lean [rad], lean rate [rad/s], wheel speed relative to the frame
  [rad/s]), u = U [V]. The motor current follows the voltage at once (no inductance, no friction):
      tau_m = k_t (U - k_e w) / R        (R: winding plus any series resistance of the driver)
      lean'' = (M g sin(lean) - tau_m) / J           (eq. 5.7 with J = It - I2, see PlantConstants)
      w'     = tau_m / I2 - lean''                    (eq. 5.8)
- 4-state, eq. 5.7-5.10: x = (lean, lean rate, wheel speed, current [A]), u = U [V]:
      L i' = U - R i - k_e w                         (eq. 5.9)
      tau_m = k_t i - b w - tau_d tanh(w / W_STICTION)  (eq. 5.10; static friction smoothed)
- 2-state with torque input: x = (lean, lean rate), u = tau_m [N m] on the frame.
"""

import math

# Width of the smoothed static-friction step [rad/s]: tanh reaches 76 % of tau_d at this speed.
W_STICTION_RAD_S = 0.1

STATE_NAMES = {
    2: ("lean_rad", "lean_rate_rad_s"),
    3: ("lean_rad", "lean_rate_rad_s", "wheel_speed_rad_s"),
    4: ("lean_rad", "lean_rate_rad_s", "wheel_speed_rad_s", "current_a"),
}


def motor_current_3state(c, wheel_speed, voltage, series_ohm=0.0):
    """Current [A] of the inductance-free motor at wheel speed [rad/s], fed by a source of voltage [V]
    through series_ohm (the driver's resistance) on top of the winding's."""
    return (voltage - c.k_e_v_s * wheel_speed) / (c.resistance_ohm + series_ohm)


def derivatives_3state(c, x, voltage, series_ohm=0.0, trig=math):
    """`trig`: the module whose sin is used (numpy: x may hold arrays)."""
    lean, rate, w = x
    tau = c.k_t_n_m_a * (voltage - c.k_e_v_s * w) / (c.resistance_ohm + series_ohm)
    lean_acc = (c.gravity_torque_n_m * trig.sin(lean) - tau) / c.lean_inertia_kg_m2
    return (rate, lean_acc, tau / c.wheel_inertia_kg_m2 - lean_acc)


def friction_torque(c, wheel_speed):
    """Viscous plus smoothed static friction [N m] opposing the wheel speed [rad/s] (eq. 5.10)."""
    return (c.viscous_friction_n_m_s * wheel_speed
            + c.static_friction_n_m * math.tanh(wheel_speed / W_STICTION_RAD_S))


def derivatives_4state(c, x, voltage, series_ohm=0.0):
    lean, rate, w, current = x
    tau = c.k_t_n_m_a * current - friction_torque(c, w)
    lean_acc = (c.gravity_torque_n_m * math.sin(lean) - tau) / c.lean_inertia_kg_m2
    di = (voltage - (c.resistance_ohm + series_ohm) * current - c.k_e_v_s * w) / c.inductance_h
    return (rate, lean_acc, tau / c.wheel_inertia_kg_m2 - lean_acc, di)


def derivatives_2state(c, x, torque):
    lean, rate = x
    return (rate, (c.gravity_torque_n_m * math.sin(lean) - torque) / c.lean_inertia_kg_m2)


DERIVATIVES = {2: derivatives_2state, 3: derivatives_3state, 4: derivatives_4state}


def rk4_step(f, x, h):
    """One classic Runge-Kutta step of x' = f(x) over h; x a tuple of floats (or of numpy arrays)."""
    k1 = f(x)
    k2 = f(tuple(xi + 0.5 * h * ki for xi, ki in zip(x, k1)))
    k3 = f(tuple(xi + 0.5 * h * ki for xi, ki in zip(x, k2)))
    k4 = f(tuple(xi + h * ki for xi, ki in zip(x, k3)))
    return tuple(xi + h / 6.0 * (a + 2.0 * b + 2.0 * cc + d) for xi, a, b, cc, d in zip(x, k1, k2, k3, k4))
