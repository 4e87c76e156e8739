"""The physical bound a capture table (sbmb.core.failsafe.CaptureRegion) must stay within.

The table says, for each lean rate and wheel speed, the largest lean full voltage still recovers. A
table beyond what the motor can do (1.57 rad everywhere) leaves only the backstop lean: the
supervisor would let the bike fall with the motor at full power. Bounds from the 3-state model the
table is designed on (sbmb.sim.limits.capture_table), for a lean >= 0:

- not moving back toward upright (rate >= 0): gravity's torque M g l sin(lean) must not exceed the
  motor's torque at full voltage at that wheel speed, k_t (V - k_e w) / R: beyond, the lean only
  grows and the wheel speeds up, taking torque away;
- moving back (rate < 0): the frame's kinetic energy J rate^2 / 2 and the work of the motor's largest
  torque in the table over the way back must lift it: M g l (1 - cos lean) <= J rate^2 / 2 + tau lean.

`capture_refusal(table, constants, where)` names the first cell beyond its bound (by more than
TOLERANCE_RAD: the table is a grid sampled from the same model), else "". MicroPython-safe.
"""

import math

TOLERANCE_RAD = math.radians(0.5)


def torque_n_m(c, wheel_rad_s):
    """The motor's torque [N m] at full voltage with the wheel at this speed (3-state model)."""
    return c.k_t_n_m_a * (c.voltage_max_v - c.k_e_v_s * wheel_rad_s) / c.resistance_ohm


def lean_bound_rad(c, rate_rad_s, wheel_rad_s, peak_torque_n_m):
    """The largest lean [rad] the motor could recover from at this rate and wheel speed."""
    mg = c.gravity_torque_n_m
    if rate_rad_s >= 0.0:
        ratio = torque_n_m(c, wheel_rad_s) / mg
        return math.asin(ratio) if 0.0 < ratio < 1.0 else (math.pi / 2 if ratio >= 1.0 else 0.0)
    kinetic = 0.5 * c.lean_inertia_kg_m2 * rate_rad_s * rate_rad_s
    lo, hi = 0.0, math.pi / 2  # the energy balance holds at 0 and, once broken, stays broken up to pi/2
    if mg * (1.0 - math.cos(hi)) <= kinetic + peak_torque_n_m * hi:
        return hi
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        if mg * (1.0 - math.cos(mid)) <= kinetic + peak_torque_n_m * mid:
            lo = mid
        else:
            hi = mid
    return lo


def capture_refusal(table, c, where):
    """"" or the line naming the first cell of `table` (a checked capture table) beyond its bound."""
    rates, wheels, limits = table["lean_rate_rad_s"], table["wheel_speed_rad_s"], table["lean_max_rad"]
    peak = max(torque_n_m(c, w) for w in wheels)
    for i in range(len(rates)):
        for j in range(len(wheels)):
            bound = lean_bound_rad(c, rates[i], wheels[j], peak)
            if limits[i][j] > bound + TOLERANCE_RAD:
                return ("%s.lean_max_rad[%d][%d] = %.4g rad (%.1f deg) at lean rate %g rad/s, wheel %.0f "
                        "rad/s is beyond what the motor can recover: at most %.1f deg there (the 3-state "
                        "model at %g V)"
                        % (where, i, j, limits[i][j], math.degrees(limits[i][j]), rates[i], wheels[j],
                           math.degrees(bound), c.voltage_max_v))
    return ""
