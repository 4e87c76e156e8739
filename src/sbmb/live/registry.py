"""What each controller lets you tune while it runs, with units and ranges.

- every controller: `balance.target_deg`, the target lean: a trim for an IMU or a centre of mass off
  the wheel plane, not a lean to hold (TARGET_HELP says why the lean returns to the balance point).
- state feedback on (lean, lean rate, wheel speed) (lqr, lqr-fast, lqr-encoder, riding-wheel): the
  gains `controller.k_lean`, `controller.k_rate`, `controller.k_wheel` of u = -K x, applied as typed
  once the three together balance the believed model (sbmb.control.stability: the closed loop's
  eigenvalues inside the unit circle); for the standing LQRs also the weights `lqr.q_lean`,
  `lqr.q_rate`, `lqr.q_wheel`, `lqr.r` they were designed with, whose change redesigns K
  (`lqr_redesign`).
- pid: `controller.kp`, `controller.ki`, `controller.kd` on the lean error in degrees, PWM out.
- riding-lqr: the target only (its gains are a table over speed, designed offline).

The ranges hold every gain the LQR weights' ranges can produce on the thesis bike (|k_lean| reaches
3.4e4 V/rad at q_lean = 1e9, r = 1e-4) and refuse typing slips of orders of magnitude beyond.
"""

import math

from sbmb.control.dlqr import lqr_gains
from sbmb.control.pid import ThesisPID
from sbmb.control.state_feedback import StateFeedback
from sbmb.core.tunables import Tunable, Tunables

LQR_WEIGHTS = ("lqr.q_lean", "lqr.q_rate", "lqr.q_wheel")
TARGET_HELP = ("target lean: the lean the IMU reads when the bike balances (a trim for an IMU or centre of "
               "mass off the wheel plane). It does not hold the bike leaned: with wheel-speed feedback the "
               "lean returns to the balance point and the wheel settles at a speed instead (k_lean target / "
               "(k_e + k_wheel)); the right trim is the target at which the wheel stops drifting")
GAINS = ("controller.k_lean", "controller.k_rate", "controller.k_wheel")


def controller_tunables(name, controller, setpoint, params):
    """(Tunables, redesign or None) for the controller `name` built by make_controller."""
    reg = Tunables(name)
    reg.add(Tunable("balance.target_deg", math.degrees(setpoint.lean_rad), "deg", -5.0, 5.0,
                    lambda v: setattr(setpoint, "lean_rad", math.radians(v)), TARGET_HELP))
    if isinstance(controller, ThesisPID):
        _pid(reg, controller)
    elif hasattr(controller, "k_lean"):
        _gains(reg, controller)
        reg.add_rule(GAINS, balance_rule(params))
        if isinstance(controller, StateFeedback):
            return reg, _lqr_weights(reg, name, params)
    return reg, None


def _gains(reg, c):
    for key, unit, limit, what in (("k_lean", "V/rad", 5e4, "lean"), ("k_rate", "V s/rad", 1e3, "lean rate"),
                                   ("k_wheel", "V s/rad", 1e2, "wheel speed")):
        reg.add(Tunable("controller." + key, getattr(c, key), unit, -limit, limit, _setter(c, key),
                        "state-feedback gain on the %s (u = -K x)" % what))


def balance_rule(params):
    """A Tunables rule: "" when the gains (k_lean, k_rate, k_wheel) balance the standing model, else the
    line naming the gains being changed, their values and the unstable eigenvalue."""
    from sbmb.control.stability import standing_model, standing_refusal

    Ad, Bd = standing_model(params)
    ts_s = 1.0 / params.loop.rate_hz

    def rule(values, changed):
        named = [(n, v) for n, v in zip(GAINS, values) if n in changed] or list(zip(GAINS, values))
        return standing_refusal(Ad, Bd, values, ts_s, ", ".join("%s = %.6g" % nv for nv in named))

    return rule


def _lqr_weights(reg, name, params):
    q = params.controller.lqr_q if name == "lqr" else params.controller.fast_lqr_q
    for key, value, unit in zip(LQR_WEIGHTS, q, ("1/rad^2", "s^2/rad^2", "s^2/rad^2")):
        reg.add(Tunable(key, value, unit, 1e-6, 1e9, _ignore, "LQR weight (Q diagonal): redesigns K",
                        redesign=True))
    reg.add(Tunable("lqr.r", params.controller.lqr_r, "1/V^2", 1e-4, 1e4, _ignore,
                    "LQR weight on the voltage (R): redesigns K", redesign=True))
    return lqr_redesign(params)


def lqr_redesign(params):
    """A function {weight name: value} -> {gain name: value}: the discrete LQR at the loop rate."""
    from sbmb.control.plant_constants import PlantConstants

    constants = PlantConstants(params)
    ts_s = 1.0 / params.loop.rate_hz

    def redesign(w):
        k = lqr_gains(constants, [w[name] for name in LQR_WEIGHTS], w["lqr.r"], ts_s)
        return {"controller.k_lean": k[0], "controller.k_rate": k[1], "controller.k_wheel": k[2]}

    return redesign


def _pid(reg, c):
    for key, unit, limit, what in (("kp", "PWM/deg", 1e3, "proportional"),
                                   ("ki", "PWM/(deg s)", 1e2, "integral"),
                                   ("kd", "PWM s/deg", 1e2, "derivative")):
        reg.add(Tunable("controller." + key, getattr(c, key), unit, 0.0, limit, _setter(c, key), "PID %s gain"
                        % what))


def _setter(obj, attribute):
    return lambda value: setattr(obj, attribute, value)


def _ignore(value):
    """A weight changes nothing in the loop by itself: the gains redesigned from it do."""
