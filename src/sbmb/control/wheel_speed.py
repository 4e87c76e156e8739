"""Model-based estimate of the reaction-wheel speed for a bike without an encoder (MicroPython-safe).

The wheel's absolute speed W = w + lean' obeys I2 W' = tau_m = k_t (U - k_e w) / R (eq. 5.8). Knowing
the voltage actually applied and the gyro's lean rate, integrate W and read w = W - lean'. Errors
decay with the wheel's electrical time constant R I2 / (k_t k_e) (about 21 s on the thesis bike), so
a wrong start or a model error never grows without bound; a gyro bias b gives a wheel-speed error of b.
"""

import math


class WheelSpeedEstimator:
    def __init__(self, k_t_n_m_a, k_e_v_s, resistance_ohm, wheel_inertia_kg_m2):
        self.gain = k_t_n_m_a / (resistance_ohm * wheel_inertia_kg_m2)  # W' per volt [rad/s^2/V]
        self.k_e = k_e_v_s
        self.reset()

    def reset(self, wheel_speed_rad_s=0.0, lean_rate_rad_s=0.0):
        self.absolute_speed_rad_s = wheel_speed_rad_s + lean_rate_rad_s

    def wheel_speed(self, lean_rate_rad_s):
        """Wheel speed relative to the frame [rad/s], given the lean rate now."""
        return self.absolute_speed_rad_s - lean_rate_rad_s

    def update(self, voltage_v, lean_rate_rad_s, dt_s):
        """Advances W over dt_s with voltage_v held; exact for a constant lean rate over the step."""
        rate = self.gain * self.k_e  # 1 / time constant [1/s]
        target = voltage_v / self.k_e + lean_rate_rad_s  # W where tau_m = 0
        self.absolute_speed_rad_s = target + (self.absolute_speed_rad_s - target) * math.exp(-rate * dt_s)
