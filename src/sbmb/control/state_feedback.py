"""State feedback u = -K (x - x_ref) on (lean, lean rate, wheel speed), voltage-limited (MicroPython-safe).

The wheel speed comes from an encoder when the bike has one (`m.wheel_speed_rad_s` not None), else from
the model-based `WheelSpeedEstimator` fed with the command actually applied. x_ref is the target lean
(`sp.lean_rad`) at rest; the controller does not steer. u is the motor's terminal voltage of the design
model; the believed driver (sbmb.control.driver_model) turns it into the command that makes the motor
draw what u would (through the L293D's drops and low-duty dead zone); with the ideal driver the command
is u itself, limited to the supply.
"""

from sbmb.control.driver_model import IdealDriverModel


class StateFeedback:
    """Lean [rad], lean rate [rad/s] (and wheel speed [rad/s]) in, motor command [V] out.
    `terms`: the last step's K_i x_i terms [V] (their sum is the terminal voltage wanted), named by TERMS
    in the telemetry row."""

    TERMS = ("u_lean_v", "u_rate_v", "u_wheel_v")

    def __init__(self, gains, voltage_max_v, wheel_speed_estimator=None, driver=None):
        self.k_lean, self.k_rate, self.k_wheel = gains
        self.voltage_max_v = voltage_max_v
        self.estimator = wheel_speed_estimator
        self.driver = driver if driver is not None else IdealDriverModel(voltage_max_v)
        self.wheel_speed_rad_s = 0.0
        self.reset()

    def reset(self):
        """On arming: the last step's terms go; the wheel-speed estimate is kept (it follows the wheel
        through observe_applied armed or not: a wheel still coasting after a fall is still spinning)."""
        self.terms = (0.0, 0.0, 0.0)

    def step(self, m, sp, dt_s):
        """(wheel command [V], None) for the measurements m and setpoint sp (sbmb.core.messages)."""
        if m.wheel_speed_rad_s is not None:
            self.wheel_speed_rad_s = m.wheel_speed_rad_s
        elif self.estimator is not None:
            self.wheel_speed_rad_s = self.estimator.wheel_speed(m.lean_rate_rad_s)
        u_lean = -self.k_lean * (m.lean_rad - sp.lean_rad)
        u_rate = -self.k_rate * m.lean_rate_rad_s
        u_wheel = -self.k_wheel * self.wheel_speed_rad_s
        self.terms = (u_lean, u_rate, u_wheel)
        u = u_lean + u_rate + u_wheel
        # NaN stays NaN: the supervisor stops the motor
        return self.driver.command_v(u, self.wheel_speed_rad_s), None

    def observe_applied(self, voltage_v, lean_rate_rad_s, dt_s):
        """Tells the wheel-speed estimate what command the motor got over the coming step."""
        if self.estimator is not None:
            self.estimator.update(voltage_v, lean_rate_rad_s, dt_s)
