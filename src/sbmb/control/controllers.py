"""Controllers by name, built from the configuration and stored gains.

- pid: the thesis PID (Kp 40, Ki 0.001, Kd 0.1 on degrees, PWM out). No wheel-speed feedback: the
  wheel spins up and the bike falls after some tens of seconds.
- lqr: the discrete LQR (thesis Q, R) on (lean, lean rate, wheel speed) with the model-based
  wheel-speed estimate: IMU only, the thesis hardware.
- lqr-encoder: the same gains with the wheel speed measured by an encoder.
"""

from sbmb.control.pid import ThesisPID
from sbmb.control.plant_constants import PlantConstants
from sbmb.control.state_feedback import StateFeedback
from sbmb.control.wheel_speed import WheelSpeedEstimator
from sbmb.errors import ConfigError

CONTROLLERS = ("pid", "lqr", "lqr-encoder")
NEEDS_ENCODER = ("lqr-encoder",)


def make_controller(name, params, gains):
    c = PlantConstants(params)
    if name == "pid":
        return ThesisPID(pwm_max=c.pwm_max, supply_voltage_v=c.voltage_max_v)
    if name == "lqr":
        estimator = WheelSpeedEstimator(c.k_t_n_m_a, c.k_e_v_s, c.resistance_ohm, c.wheel_inertia_kg_m2)
        return StateFeedback(gains["lqr_discrete"], c.voltage_max_v, estimator)
    if name == "lqr-encoder":
        return StateFeedback(gains["lqr_discrete"], c.voltage_max_v)
    raise ConfigError("unknown controller %r (known: %s)" % (name, ", ".join(CONTROLLERS)))
