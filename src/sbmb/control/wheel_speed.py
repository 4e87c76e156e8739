"""Model-based estimate of the reaction-wheel speed for a bike without an encoder (MicroPython-safe).

The wheel's absolute speed W = w + lean' obeys I2 W' = k_t i - tau_f(w) (eq. 5.8 and 5.10): the motor
current i is what the believed driver (sbmb.control.driver_model) makes of the command the loop applied,
at the back-EMF k_e w: (source - k_e w) / (R + series) for its Thevenin pair; tau_f is the believed
viscous and static friction ([motor], sbmb.control.model.friction_torque). Knowing the command and the
gyro's lean rate, integrate W and read w = W - lean'. Errors decay with the wheel's electrical time
constant R I2 / (k_t k_e) (about 21 s on the thesis bike; with the L293D's outputs off the winding is
open and only friction slows the wheel), so a wrong start or a model error never grows without bound; a
gyro bias b gives a wheel-speed error of b. With the ideal driver and no friction this is
I2 W' = k_t (U - k_e w) / R with U the command.
"""

import math

from sbmb.control.model import friction_torque


class WheelSpeedEstimator:
    """constants: sbmb.control.plant_constants.PlantConstants (k_t, k_e, R, I2, friction); driver: the
    believed driver model (None: the command is the motor's terminal voltage, an ideal driver)."""

    def __init__(self, constants, driver=None):
        self.c = constants
        self.k_t = constants.k_t_n_m_a
        self.k_e = constants.k_e_v_s
        self.resistance_ohm = constants.resistance_ohm
        self.wheel_inertia_kg_m2 = constants.wheel_inertia_kg_m2
        self.driver = driver
        self.reset()

    def reset(self, wheel_speed_rad_s=0.0, lean_rate_rad_s=0.0):
        self.absolute_speed_rad_s = wheel_speed_rad_s + lean_rate_rad_s

    def wheel_speed(self, lean_rate_rad_s):
        """Wheel speed relative to the frame [rad/s], given the lean rate now."""
        return self.absolute_speed_rad_s - lean_rate_rad_s

    def update(self, command_v, lean_rate_rad_s, dt_s):
        """Advances W over dt_s with the command held; exact for a constant lean rate, source and friction
        over the step (both are evaluated at its start)."""
        w = self.absolute_speed_rad_s - lean_rate_rad_s
        if self.driver is None:
            source_v, series_ohm = command_v, 0.0
        else:
            source_v, series_ohm = self.driver.source(command_v, w)
        resistance = self.resistance_ohm + series_ohm
        gain = self.k_t / (resistance * self.wheel_inertia_kg_m2)  # W' per volt [rad/s^2/V]
        rate = gain * self.k_e  # 1 / time constant [1/s]
        # the source that would balance it [V]
        friction_v = friction_torque(self.c, w) * resistance / self.k_t
        target = (source_v - friction_v) / self.k_e + lean_rate_rad_s  # W where k_t i = tau_f
        self.absolute_speed_rad_s = target + (self.absolute_speed_rad_s - target) * math.exp(-rate * dt_s)
