"""What the lean and wheel signals can separate, and the model the fit integrates (offline, numpy).

The standing bike (sbmb.control.model, 4-state without the current's 0.3 ms lag, which 100 Hz samples
cannot see) with the motor's terminal voltage U as input, divided through by the inertias:

    W'  = tau / I2 = g U - D w - s tanh(w / W_STICTION)    (the wheel's absolute acceleration)
    lean'' = a sin(lean) - r W'                             (frame held: lean'' = 0)
    w'  = W' - lean''

The modes of `simulate`: "free" (balancing: the equations above), "held" (the frame held still),
"open" (the motor off, its terminals open: no current, so no drive and no back-EMF braking; the
wheel's bearing drags with its static friction, W' = -s tanh(w / W_STICTION), the viscous part below
a percent of it at the speeds of a drop) and "locked" (the wheel tied to the frame: w = 0, the whole
bike's inertia J + I2, lean'' = a sin(lean) / (1 + r)).

Five groups, each a ratio the signals fix (GROUPS): a = M g l / J, r = I2 / J, g = k_t / (R I2),
D = (k_t k_e / R + b) / I2, s = tau_d / I2. Multiplying every torque and inertia (M g l, J, I2, k_t / R,
b, tau_d) by one factor changes none of them: no record of lean, wheel speed and voltage can tell the
masses, lengths and inertias apart, only these ratios. The back-EMF's braking and the viscous friction
both grow with w: only their sum D shows (k_e and b apart need the current, which the boards do not
measure), and k_t and R only as their ratio. The 3-state model of eq. 5.25 (with J = It - I2, viscous
friction in the wheel's damping) follows from the groups: `letters`, `matrices`.
"""

import math

import numpy as np

from sbmb.control.model import W_STICTION_RAD_S

# name -> (unit, meaning); the order of the fit's parameter vector
GROUPS = {
    "lean_a_per_s2": ("1/s^2", "a = M g l / J: the lean's gravity term"),
    "wheel_to_lean_inertia": ("1", "r = I2 / J: the wheel's spin inertia over the lean inertia"),
    "wheel_gain_rad_s2_per_v": ("rad/s^2/V",
                                "g = k_t / (R I2): the wheel's acceleration per volt at standstill"),
    "wheel_damping_per_s": ("1/s", "D = (k_t k_e / R + b) / I2: back-EMF braking and viscous friction"),
    "static_friction_rad_s2": ("rad/s^2", "s = tau_d / I2: static friction over the wheel's inertia"),
}
GROUP_NAMES = tuple(GROUPS)


def groups_from_constants(c):
    """The five groups of a configuration's PlantConstants (the believed values, or the truth's)."""
    i2, j = c.wheel_inertia_kg_m2, c.lean_inertia_kg_m2
    return {
        "lean_a_per_s2": c.gravity_torque_n_m / j,
        "wheel_to_lean_inertia": i2 / j,
        "wheel_gain_rad_s2_per_v": c.k_t_n_m_a / (c.resistance_ohm * i2),
        "wheel_damping_per_s": (c.k_t_n_m_a * c.k_e_v_s / c.resistance_ohm
                                + (c.viscous_friction_n_m_s or 0.0)) / i2,
        "static_friction_rad_s2": (c.static_friction_n_m or 0.0) / i2,
    }


def letters(g):
    """The thesis's a..f (A = [[0,1,0],[a,0,b],[c,0,d]], B = [0,e,f]) of the groups `g`, viscous friction
    in the wheel's damping (b, d); static friction is no part of a linear model."""
    a, r, gain, damping = (g[k] for k in GROUP_NAMES[:4])
    return {"a": a, "b": r * damping, "c": -a, "d": -(1.0 + r) * damping, "e": -r * gain,
            "f": (1.0 + r) * gain}


def matrices(g):
    """(A 3x3, B 3x1) lists of the continuous 3-state model, x = (lean, lean rate, wheel speed), u = U."""
    L = letters(g)
    return ([[0.0, 1.0, 0.0], [L["a"], 0.0, L["b"]], [L["c"], 0.0, L["d"]]], [[0.0], [L["e"]], [L["f"]]])


def wheel_acceleration(g, w, u):
    """W' [rad/s^2] at wheel speed w [rad/s] and terminal voltage u [V] (arrays broadcast)."""
    return (g["wheel_gain_rad_s2_per_v"] * u - g["wheel_damping_per_s"] * w
            - g["static_friction_rad_s2"] * np.tanh(w * (1.0 / W_STICTION_RAD_S)))


MODES = ("free", "held", "open", "locked")


def simulate(g, x0, u_before, u_after, switch_s, period_s, mode="free"):
    """Integrates S segments at once over their sample periods (RK4, two sub-steps per period: the input
    u_before until switch_s into the period, u_after from there on).

    g: groups, each a number or an (S,) array; x0: (lean, rate, w, angle) each an (S,) array;
    u_before, u_after: (S, N-1) [V]; switch_s: a number or (S,) array; mode: one of MODES.
    Returns (lean, rate, w, angle), each (S, N).
    """
    if mode not in MODES:
        raise ValueError("unknown mode %r (known: %s)" % (mode, ", ".join(MODES)))
    a, r = g["lean_a_per_s2"], g["wheel_to_lean_inertia"]
    gain, damping = g["wheel_gain_rad_s2_per_v"], g["wheel_damping_per_s"]
    friction, inv_w0 = g["static_friction_rad_s2"], 1.0 / W_STICTION_RAD_S
    sin, tanh = np.sin, np.tanh
    n = u_after.shape[1] + 1
    x = np.array([np.asarray(v, dtype=float) for v in x0])  # (4, S): lean, rate, w, angle
    if mode == "held":
        x[1] = 0.0
    elif mode == "locked":
        x[2] = 0.0
        a = a / (1.0 + r)
    dx = np.empty_like(x)

    def f(x, u):  # x' into dx
        if mode == "locked":
            dx[1] = a * sin(x[0])
            dx[2] = 0.0
        else:
            wheel = -friction * tanh(x[2] * inv_w0)
            if mode != "open":
                wheel += gain * u - damping * x[2]
            if mode == "held":
                dx[1] = 0.0
                dx[2] = wheel
            else:
                acc = a * sin(x[0]) - r * wheel
                dx[1] = acc
                dx[2] = wheel - acc
        dx[0] = x[1]
        dx[3] = x[2]
        return dx.copy()

    def rk4(x, u, h):
        k1 = f(x, u)
        k2 = f(x + (0.5 * h) * k1, u)
        k3 = f(x + (0.5 * h) * k2, u)
        k4 = f(x + h * k3, u)
        return x + (h / 6.0) * (k1 + 2.0 * (k2 + k3) + k4)

    out = np.empty((4, x.shape[1], n))
    out[:, :, 0] = x
    rest_s = period_s - switch_s
    for j in range(n - 1):
        x = rk4(x, u_before[:, j], switch_s)
        x = rk4(x, u_after[:, j], rest_s)
        out[:, :, j + 1] = x
    return tuple(out)


def time_constant_s(g):
    """The held wheel's time constant [s] with the motor's terminals driven (back-EMF and viscous
    friction)."""
    damping = g["wheel_damping_per_s"]
    return 1.0 / damping if damping > 0 else math.inf
