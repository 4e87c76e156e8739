"""The capture region's table, designed offline with the gains (numpy): for each lean rate and wheel
speed, the largest lean full recovering voltage still brings back (sbmb.core.failsafe.CaptureRegion
evaluates it in the loop)."""

import math

from sbmb.control.model import derivatives_3state, rk4_step
from sbmb.control.plant_constants import PlantConstants


def capture_table(params, rates_rad_s=None,
                  wheel_fractions=(-1.0, -0.75, -0.5, -0.25, 0.0, 0.25, 0.5, 0.75, 1.0),
                  lean_cap_rad=math.radians(60.0), dt_s=0.004, horizon_s=3.0, passes=4, candidates=16):
    """The capture region for sbmb.core.failsafe.CaptureRegion: for a lean >= 0, the largest lean [rad]
    that full recovering voltage brings back through upright, at each lean rate [rad/s] (positive:
    falling further) and wheel speed [rad/s] (fractions of the no-load speed V / k_e).

    The 3-state model (current follows the voltage at once, no friction) is used whatever [sim] plant
    says: inductance and friction only take torque away, so its region contains the real one and a
    cut-off outside it never stops a bike that could recover. Offline (numpy): all grid points and
    `candidates` leans per pass run at once with RK4; each pass narrows the bracket `candidates`-fold.
    """
    import numpy as np

    c = PlantConstants(params)
    v = c.voltage_max_v
    no_load = v / c.k_e_v_s
    if rates_rad_s is None:
        rates_rad_s = [round(-4.0 + 0.25 * k, 6) for k in range(23)]  # -4 ... +1.5 rad/s
    wheels = [f * no_load for f in wheel_fractions]
    r_grid, w_grid = np.meshgrid(np.asarray(rates_rad_s, float), np.asarray(wheels, float), indexing="ij")
    lo = np.zeros(r_grid.shape)
    hi = np.full(r_grid.shape, lean_cap_rad)
    steps = int(round(horizon_s / dt_s))

    def f(x):
        return derivatives_3state(c, x, v, 0.0, np)

    for _ in range(passes):
        k = np.arange(1, candidates + 1) / candidates
        lean0 = lo[..., None] + (hi - lo)[..., None] * k  # candidates per grid point
        x = (lean0, np.broadcast_to(r_grid[..., None], lean0.shape).copy(),
             np.broadcast_to(w_grid[..., None], lean0.shape).copy())
        recovered = np.zeros(lean0.shape, bool)
        lost = np.zeros(lean0.shape, bool)
        h = dt_s
        for _ in range(steps):
            x = rk4_step(f, x, h)
            recovered |= (x[0] < 0.0) & ~lost
            lost |= (x[0] > math.pi / 2) & ~recovered
            if (recovered | lost).all():
                break
        # Recovery gets harder with the lean: the largest candidate that recovered bounds the limit.
        ok = recovered & np.concatenate([np.ones(lean0.shape[:-1] + (1,), bool),
                                         np.logical_and.accumulate(recovered, axis=-1)[..., :-1]], axis=-1)
        n_ok = ok.sum(axis=-1)
        step = (hi - lo) / candidates
        new_lo = lo + step * n_ok
        hi = np.minimum(hi, new_lo + step)
        lo = new_lo
    return {"lean_rate_rad_s": [float(r) for r in rates_rad_s],
            "wheel_speed_rad_s": [float(w) for w in wheels],
            "lean_max_rad": [[float(val) for val in row] for row in lo]}


_CAPTURE_CACHE = {}


def capture_table_cached(params):
    """capture_table(params), computed once per process for each set of the values it depends on."""
    c = PlantConstants(params)
    key = (c.inertia_total_kg_m2, c.gravity_torque_n_m, c.wheel_inertia_kg_m2, c.resistance_ohm, c.k_e_v_s,
           c.k_t_n_m_a, c.voltage_max_v)
    if key not in _CAPTURE_CACHE:
        _CAPTURE_CACHE[key] = capture_table(params)
    return _CAPTURE_CACHE[key]
