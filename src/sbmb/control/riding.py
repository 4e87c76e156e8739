"""Riding controllers, applied in pure Python (MicroPython-safe); their gains come from
`sbmb.control.riding_design` through the gains file's "riding" entry.

The riding model (riding_design.py has the derivation) runs on the runtime vector
    r = (lean [rad], lean rate [rad/s], wheel speed [rad/s], steer [rad], steer rate [rad/s])
where steer and steer rate are the controller's own estimate from the commands it sent to the servo
(a hobby servo reports nothing back): a first-order lag with the servo's time constant.

- `RidingWheel` ("riding-wheel"): the reaction wheel alone, u = -K (lean - lean_turn, lean rate, wheel
  speed); the bars follow the rider's command (it returns None for the steer), and the lean target is the
  steady-turn lean for that steer at the present speed, so a long turn needs no lasting wheel torque.
- `RidingLQR` ("riding-lqr"): wheel voltage and servo angle from one LQR gain table over speed, linearly
  interpolated (clamped at the table's ends; reversing uses the standstill gains). The rider's steer is a
  turn command, smoothed by two first-order lags of riding_turn_time_constant_s: the controller steers
  and leans towards the steady turn of that steer angle (curvature tan(steer) cos(steer-axis tilt) /
  wheelbase), steering into a fall on its own; a command whose turn would lean more than
  riding_max_turn_lean_deg is reduced to the sharpest turn that does not. At standstill the wheel
  balances as riding-wheel does (the standing weights) and the servo holds the bars (its weight grows
  without bound as the speed falls to zero; sbmb.control.riding_design.riding_weights).
Both send the servo no more than its range and its rate: the command is clamped to the range and moves
at most max_rate * dt per period.
"""

import math

from sbmb.control.whipple import canonical_matrices
from sbmb.core.finite import clamp


class TurnLean:
    """Steady-turn lean of the linearized bike for a steer angle at a speed, with no wheel torque:
    tan(lean) = k(v) tan(steer), k(v) = -(g K0[0][1] + v^2 K2[0][1]) / (g K0[0][0]); k(v) is
    v^2 cos(lambda) / (g w) with the wheels' gyroscopic and the trail's gravity terms."""

    def __init__(self, params):
        _, _, K0, K2 = canonical_matrices(params.geometry, params.bike.g_m_s2)
        g = params.bike.g_m_s2
        self.static = -K0[0][1] / K0[0][0]
        self.per_v2 = -K2[0][1] / (g * K0[0][0])
        self.max_lean_rad = math.radians(params.controller.riding_max_turn_lean_deg)

    def lean_rad(self, speed_m_s, steer_rad):
        return math.atan((self.static + self.per_v2 * speed_m_s ** 2) * math.tan(steer_rad))

    def feasible_steer_rad(self, speed_m_s, steer_rad):
        """The steer nearest to steer_rad whose steady turn leans at most riding_max_turn_lean_deg."""
        k = abs(self.static + self.per_v2 * speed_m_s ** 2)
        limit = math.atan(math.tan(self.max_lean_rad) / k) if k > 0.0 else math.pi / 2
        return max(-limit, min(limit, steer_rad))


def _speed(m, sp):
    return m.speed_m_s if m.speed_m_s is not None else sp.speed_m_s


class _Riding:
    """What both riding controllers share: wheel speed (encoder or model-based estimate), voltage limit."""

    def __init__(self, voltage_max_v, wheel_speed_estimator):
        self.voltage_max_v = voltage_max_v
        self.estimator = wheel_speed_estimator
        self.wheel_speed_rad_s = 0.0

    def reset(self):
        """On arming: nothing to forget; the wheel-speed estimate is kept (StateFeedback.reset says why)."""

    def _wheel_speed(self, m):
        if m.wheel_speed_rad_s is not None:
            self.wheel_speed_rad_s = m.wheel_speed_rad_s
        elif self.estimator is not None:
            self.wheel_speed_rad_s = self.estimator.wheel_speed(m.lean_rate_rad_s)
        return self.wheel_speed_rad_s

    def _clamp_voltage(self, u):
        return clamp(u, self.voltage_max_v)  # NaN stays NaN: the supervisor stops the motor

    def observe_applied(self, voltage_v, lean_rate_rad_s, dt_s):
        """Tells the wheel-speed estimate what voltage the motor got over the coming step."""
        if self.estimator is not None:
            self.estimator.update(voltage_v, lean_rate_rad_s, dt_s)


class RidingWheel(_Riding):
    """Reaction wheel only, lean target of the turn; the rider's steer goes to the servo."""

    def __init__(self, gains, turn_lean, voltage_max_v, wheel_speed_estimator=None):
        _Riding.__init__(self, voltage_max_v, wheel_speed_estimator)
        self.k_lean, self.k_rate, self.k_wheel = gains
        self.turn_lean = turn_lean
        self.reset()

    def step(self, m, sp, dt_s):
        """(wheel voltage [V], None)."""
        target = sp.lean_rad + self.turn_lean.lean_rad(_speed(m, sp), sp.steer_rad)
        u = -(self.k_lean * (m.lean_rad - target) + self.k_rate * m.lean_rate_rad_s
              + self.k_wheel * self._wheel_speed(m))
        return self._clamp_voltage(u), None


class GainSchedule:
    """Gain matrices K(v) tabled at increasing speeds, linearly interpolated, clamped at the ends. `at`
    allocates nothing: it returns a tabled matrix or its own matrix rewritten by each call."""

    def __init__(self, speeds_m_s, gains):
        self.speeds = [float(v) for v in speeds_m_s]
        self.gains = [[[float(k) for k in row] for row in K] for K in gains]
        self._between = [list(row) for row in self.gains[0]]

    def at(self, speed_m_s):
        s = self.speeds
        if speed_m_s <= s[0]:
            return self.gains[0]
        if speed_m_s >= s[-1]:
            return self.gains[-1]
        i = 1
        while s[i] < speed_m_s:
            i += 1
        f = (speed_m_s - s[i - 1]) / (s[i] - s[i - 1])
        out = self._between
        for ra, rb, ro in zip(self.gains[i - 1], self.gains[i], out):
            for j in range(len(ro)):
                a = ra[j]
                ro[j] = a + f * (rb[j] - a)
        return out


class RidingLQR(_Riding):
    """Wheel voltage and servo angle from the gain-scheduled LQR; the rider's steer is a turn command,
    smoothed by two first-order lags of turn_time_constant_s (0: none) so that the turn it asks for
    starts and ends without a kink: the counter-steer then builds up instead of jumping."""

    def __init__(self, schedule, turn_lean, servo, voltage_max_v, wheel_speed_estimator=None,
                 turn_time_constant_s=0.0):
        _Riding.__init__(self, voltage_max_v, wheel_speed_estimator)
        self.schedule = schedule
        self.turn_lean = turn_lean
        self.servo = servo
        self.turn_time_constant_s = turn_time_constant_s
        self.reset()

    def reset(self):
        self.steer_command_rad = 0.0
        self.steer_rad = 0.0  # the estimate of where the servo is now
        self._turn_lag_rad = self.turn_steer_rad = 0.0  # the turn command through the first lag, the second

    def _turn_command(self, steer_rad, dt_s):
        """The rider's steer, within the servo's range, through the two lags."""
        steer_rad = max(self.servo.min_rad, min(self.servo.max_rad, steer_rad))
        tau = self.turn_time_constant_s
        if tau <= 0.0:
            self._turn_lag_rad = self.turn_steer_rad = steer_rad
            return steer_rad
        decay = math.exp(-dt_s / tau)
        self._turn_lag_rad = steer_rad + (self._turn_lag_rad - steer_rad) * decay
        self.turn_steer_rad = self._turn_lag_rad + (self.turn_steer_rad - self._turn_lag_rad) * decay
        return self.turn_steer_rad

    def step(self, m, sp, dt_s):
        """(wheel voltage [V], servo angle about straight [rad])."""
        # The servo moved towards the last command during the last period.
        self.steer_rad = self.servo.follow(self.steer_rad, self.steer_command_rad, dt_s)
        steer_rate = self.servo.rate_rad_s(self.steer_rad, self.steer_command_rad)
        v = max(0.0, _speed(m, sp))
        turn_steer = self.turn_lean.feasible_steer_rad(v, self._turn_command(sp.steer_rad, dt_s))
        lean_error = m.lean_rad - sp.lean_rad - self.turn_lean.lean_rad(v, turn_steer)
        r0, r1, r2, r3 = lean_error, m.lean_rate_rad_s, self._wheel_speed(m), self.steer_rad - turn_steer
        k_u, k_s = self.schedule.at(v)
        u = -(k_u[0] * r0 + k_u[1] * r1 + k_u[2] * r2 + k_u[3] * r3 + k_u[4] * steer_rate)
        wanted = turn_steer - (k_s[0] * r0 + k_s[1] * r1 + k_s[2] * r2 + k_s[3] * r3 + k_s[4] * steer_rate)
        self.steer_command_rad = self.servo.limit(wanted, self.steer_command_rad, dt_s)
        return self._clamp_voltage(u), self.steer_command_rad
