"""Controllers by name, built from the configuration and stored gains.

- pid: the thesis PID (Kp 40, Ki 0.001, Kd 0.1 on degrees, PWM out). No wheel-speed feedback: the
  wheel spins up and the bike falls after some tens of seconds.
- lqr: the discrete LQR (thesis Q, R) on (lean, lean rate, wheel speed) with the model-based
  wheel-speed estimate: IMU only, the thesis hardware. Every state feedback asks the believed driver
  (sbmb.control.driver_model) for the command that gives the voltage it wants.
- lqr-fast: the same estimate with the LQR designed for a heavy lean weight (fast_lqr_q): recovers
  from within 0.01 deg of the physical limit and settles in about a third of a second. The best IMU-only
  controller.
- lqr-encoder: the lqr-fast gains with the wheel speed measured by an encoder.
- riding-wheel: riding, the reaction wheel alone with the steady-turn lean as its target; the rider's
  steer goes to the servo (sbmb.control.riding).
- riding-lqr: riding, wheel voltage and servo angle from an LQR gain-scheduled on speed; the rider's
  steer is a turn command.
"""

from sbmb.control.driver_model import driver_model
from sbmb.control.pid import ThesisPID
from sbmb.control.plant_constants import PlantConstants
from sbmb.control.state_feedback import StateFeedback
from sbmb.control.wheel_speed import WheelSpeedEstimator
from sbmb.errors import ConfigError

CONTROLLERS = ("lqr-fast", "lqr", "lqr-encoder", "pid", "riding-wheel", "riding-lqr")
NEEDS_ENCODER = ("lqr-encoder",)


def make_controller(name, params, gains):
    c = PlantConstants(params)
    if name == "pid":
        return ThesisPID(pwm_max=c.pwm_max, supply_voltage_v=c.voltage_max_v)
    driver = driver_model(params)
    estimator = WheelSpeedEstimator(c, driver)
    if name in ("riding-wheel", "riding-lqr"):
        # a Pico loads them only here
        from sbmb.control.riding import GainSchedule, RidingLQR, RidingWheel, TurnLean
        from sbmb.control.steer_servo import SteerServo

        riding = gains.get("riding")
        if riding is None:
            raise ConfigError("the gains have no \"riding\" entry (designed before riding existed): run sbmb "
                              "design")
    if name == "riding-wheel":
        return RidingWheel(riding["wheel_lqr_discrete"], TurnLean(params), c.voltage_max_v, estimator)
    if name == "riding-lqr":
        schedule = GainSchedule(riding["speeds_m_s"], riding["lqr_discrete"])
        return RidingLQR(schedule, TurnLean(params), SteerServo(params), c.voltage_max_v, estimator,
                         params.controller.riding_turn_time_constant_s)
    if name in ("lqr", "lqr-fast"):
        key = "lqr_discrete" if name == "lqr" else "lqr_fast_discrete"
        return StateFeedback(gains[key], c.voltage_max_v, estimator, driver)
    if name == "lqr-encoder":
        return StateFeedback(gains["lqr_fast_discrete"], c.voltage_max_v, driver=driver)
    raise ConfigError("unknown controller %r (known: %s)" % (name, ", ".join(CONTROLLERS)))
