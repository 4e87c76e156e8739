"""Physical recovery limits of a bike, computed from its parameters (never a constant).

- dynamic limit: the largest lean from rest that full voltage, applied until the bike is upright, brings
  back (no controller within the voltage limit does better: the wheel's back-EMF only erodes the torque).
- static limit: the lean whose gravity torque equals the motor's stall torque at full voltage.
"""

import math

from sbmb.control.plant_constants import PlantConstants
from sbmb.sim.plant import Plant


def full_voltage_recovers(params, lean_rad, horizon_s=5.0):
    """True when full voltage from rest at lean_rad brings the lean back to zero within horizon_s."""
    c = PlantConstants(params)
    n_states = 3 if params.sim.plant == "3state" else 4
    plant = Plant(c, n_states, max(params.loop.physics_rate_hz, 1000.0), (lean_rad,) + (0.0,) * (n_states - 1))
    plant.set_voltage(c.voltage_max_v)
    dt = 1e-3
    for _ in range(int(horizon_s / dt)):
        plant.advance(dt)
        if plant.x[0] <= 0.0:
            return True
        if plant.x[0] > math.pi / 2:
            return False
    return False


def dynamic_limit_deg(params, tolerance_deg=1e-4):
    """Largest initial lean [deg] recoverable with full voltage, by bisection."""
    lo, hi = 0.0, static_limit_deg(params) * 1.5
    while hi - lo > tolerance_deg:
        mid = 0.5 * (lo + hi)
        if full_voltage_recovers(params, math.radians(mid)):
            lo = mid
        else:
            hi = mid
    return lo


def static_limit_deg(params):
    """Lean [deg] where gravity torque equals the stall torque at full voltage (inf if never)."""
    c = PlantConstants(params)
    stall_torque = c.k_t_n_m_a * c.voltage_max_v / c.resistance_ohm
    ratio = stall_torque / c.gravity_torque_n_m
    return 90.0 if ratio >= 1.0 else math.degrees(math.asin(ratio))
