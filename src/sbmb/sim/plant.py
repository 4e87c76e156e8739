"""The standing bike's plant: the nonlinear lean/wheel model integrated with fixed-step RK4 (the 4-state
model's winding current in closed form over each step, sim.winding: its steps are not bound to L/R).

It follows the plant protocol of docs/architecture.md (the riding plant follows it too): the board sets
the reaction-wheel motor's source with `set_wheel_drive(source_v, series_ohm)` at each physics step and
reads back `wheel_current_a()`; `imu_motion(height_m)` and `truth()` say what the bike really does.
The source is held constant over each `advance` call (zero-order hold, as the board holds its drivers'
output between their evaluations). `push(torque_n_m, duration_s)` adds an external torque on the frame (a
hand's push).
`held`: a hand holds the frame still (the wheel turns); `wheel_locked`: the reaction wheel tied to the
frame (a cable tie), the bike one rigid body of inertia It about the contact line.
"""

import math

from sbmb.control.model import (W_STICTION_RAD_S, derivatives_3state, derivatives_4state,
                                motor_current_3state, rk4_step)
from sbmb.sim.kinematics import lean_frame_motion, lean_quaternion



class Plant:
    """State of the bike; `x` is (lean, lean rate, wheel speed[, current]) in SI units."""

    def __init__(self, constants, n_states=3, physics_rate_hz=1000.0, x0=None):
        if n_states not in (3, 4):
            raise ValueError("the simulated plant has 3 or 4 states, not %r" % n_states)
        self.c = constants
        self.n_states = n_states
        self._f = derivatives_3state if n_states == 3 else derivatives_4state
        self.max_dt_s = 1.0 / physics_rate_hz
        c = constants
        if n_states == 3:  # the RK4's constants, looked up once
            self._rk4, self._k = _rk4_3state, (c.gravity_torque_n_m, c.lean_inertia_kg_m2,
                                               c.wheel_inertia_kg_m2,
                                               c.k_t_n_m_a, c.resistance_ohm, c.k_e_v_s)
        else:
            from sbmb.sim.winding import split_4state  # not loaded for the 3-state model (MicroPython's heap)

            self._rk4, self._k = split_4state, (c.gravity_torque_n_m, c.lean_inertia_kg_m2,
                                                c.wheel_inertia_kg_m2,
                                               c.k_t_n_m_a, c.k_e_v_s, c.resistance_ohm, 1.0 / c.inductance_h,
                                                c.viscous_friction_n_m_s, c.static_friction_n_m,
                                                W_STICTION_RAD_S)
        self.x = tuple(x0) if x0 is not None else (0.0,) * n_states
        self.source_v = 0.0
        self.series_ohm = 0.0
        self.held = False  # True: the frame is held still by hand (lean fixed, wheel free)
        self.wheel_locked = False  # True: the wheel tied to the frame (its speed relative to it zero)
        self._push_torque_n_m = 0.0
        self.push_until_s = -1.0
        self.t_s = 0.0

    def set_wheel_drive(self, source_v, series_ohm):
        """The wheel motor's source: terminal voltage = source_v - series_ohm * current."""
        self.source_v = source_v
        self.series_ohm = series_ohm

    def set_voltage(self, voltage_v):
        """An ideal source: the motor's terminals at voltage_v."""
        self.set_wheel_drive(voltage_v, 0.0)

    def wheel_current_a(self):
        if self.n_states == 4:
            return self.x[3]
        return motor_current_3state(self.c, self.x[2], self.source_v, self.series_ohm)

    @property
    def wheel_speed_rad_s(self):
        """Reaction wheel relative to the frame [rad/s]."""
        return self.x[2]

    def push(self, torque_n_m, duration_s):
        """An external torque [N m] on the frame (positive increases the lean) from now for duration_s."""
        self._push_torque_n_m = torque_n_m
        self.push_until_s = self.t_s + duration_s

    def lean_acceleration(self):
        """lean'' [rad/s^2] now (for the accelerometer's tangential term)."""
        return self._derivatives(self.x)[1]

    def imu_motion(self, height_m):
        """True (gyr [rad/s], specific force [m/s^2], both body FRD, at an IMU height_m above the contact
        line; attitude quaternion body->NED): the frame leans about the contact line, heading north."""
        lean = self.x[0]
        gyr, acc = lean_frame_motion(lean, self.x[1], self.lean_acceleration(), height_m, self.c.g_m_s2)
        return gyr, acc, lean_quaternion(lean)

    def truth(self):
        """The true state for logs (SI)."""
        return {"lean_rad": self.x[0], "lean_rate_rad_s": self.x[1], "wheel_speed_rad_s": self.x[2]}

    def _derivatives(self, x):
        d = self._f(self.c, x, self.source_v, self.series_ohm)
        if self.held:
            # The hand holds the frame: lean'' = 0, the wheel still reacts to the motor (w' = tau/I2).
            return (0.0, 0.0, d[2] + d[1]) + tuple(d[3:])
        pushing = self.t_s < self.push_until_s
        if self.wheel_locked:
            c = self.c
            torque = c.gravity_torque_n_m * math.sin(x[0]) + (self._push_torque_n_m if pushing else 0.0)
            return (x[1], torque / (c.lean_inertia_kg_m2 + c.wheel_inertia_kg_m2), 0.0) + tuple(d[3:])
        if pushing:
            extra = self._push_torque_n_m / self.c.lean_inertia_kg_m2
            return (d[0], d[1] + extra, d[2] - extra) + tuple(d[3:])
        return d

    def advance(self, duration_s):
        """Integrates over duration_s with RK4 steps no longer than max_dt_s."""
        steps = max(1, int(math.ceil(duration_s / self.max_dt_s - 1e-9)))
        h = duration_s / steps
        pushing = self.t_s < self.push_until_s
        if (not (self.held or self.wheel_locked)
            and (not pushing or self.t_s + duration_s <= self.push_until_s)):
            extra = self._push_torque_n_m if pushing else 0.0
            self.x = self._rk4(self._k, self.x, self.source_v, self.series_ohm, extra, h, steps)
            self.t_s += duration_s
            return
        x = self.x
        for _ in range(steps):
            x = rk4_step(self._derivatives, x, h) if self.n_states == 3 else self._split_step(x, h)
            self.t_s += h
        self.x = x

    def _split_step(self, x, h):
        """One 4-state step for a held, locked or pushed frame (sim.winding.split_step)."""
        from sbmb.sim.winding import split_step

        return split_step(self, x, h)


def _rk4_3state(k, x, voltage, series_ohm, push_torque, h, steps):
    """RK4 of the 3-state model written out (the simulation's hot path; same equations as the model);
    k: Plant's constants (g, it, i2, kt, r, ke)."""
    sin = math.sin
    g, it, i2, kt, r, ke = k
    kr = kt / (r + series_ohm)
    lean, rate, w = x
    h2, h6 = 0.5 * h, h / 6.0
    for _ in range(steps):
        tau = kr * (voltage - ke * w)
        a1 = (g * sin(lean) + push_torque - tau) / it
        w1 = tau / i2 - a1
        r1 = rate
        tau = kr * (voltage - ke * (w + h2 * w1))
        a2 = (g * sin(lean + h2 * r1) + push_torque - tau) / it
        w2 = tau / i2 - a2
        r2 = rate + h2 * a1
        tau = kr * (voltage - ke * (w + h2 * w2))
        a3 = (g * sin(lean + h2 * r2) + push_torque - tau) / it
        w3 = tau / i2 - a3
        r3 = rate + h2 * a2
        tau = kr * (voltage - ke * (w + h * w3))
        a4 = (g * sin(lean + h * r3) + push_torque - tau) / it
        w4 = tau / i2 - a4
        r4 = rate + h * a3
        lean += h6 * (r1 + 2.0 * (r2 + r3) + r4)
        rate += h6 * (a1 + 2.0 * (a2 + a3) + a4)
        w += h6 * (w1 + 2.0 * (w2 + w3) + w4)
    return (lean, rate, w)
