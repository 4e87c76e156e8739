"""Linearization of the plant models: analytic Jacobians, checked against numeric ones in the tests.

Offline code (numpy). `linear_model(c, n_states, x0, u0)` returns (A, B) at an operating point.
"""

import math

import numpy as np

from sbmb.control.model import DERIVATIVES, W_STICTION_RAD_S


def jacobians_3state(c, x0=(0.0, 0.0, 0.0), u0=0.0):
    """Analytic A, B of eq. 5.21 at (x0, u0); at the origin this is eq. 5.24/5.25."""
    it, i2, r = c.lean_inertia_kg_m2, c.wheel_inertia_kg_m2, c.resistance_ohm
    kt, ke = c.k_t_n_m_a, c.k_e_v_s
    g = c.gravity_torque_n_m * math.cos(x0[0]) / it
    b = kt * ke / (r * it)
    A = np.array([[0.0, 1.0, 0.0], [g, 0.0, b], [-g, 0.0, -kt * ke / (r * i2) - b]])
    B = np.array([[0.0], [-kt / (r * it)], [kt / (r * i2) + kt / (r * it)]])
    return A, B


def jacobians_4state(c, x0=(0.0, 0.0, 0.0, 0.0), u0=0.0):
    """Analytic A, B of the 4-state model (with current and friction) at (x0, u0)."""
    it, i2, r, ind = c.lean_inertia_kg_m2, c.wheel_inertia_kg_m2, c.resistance_ohm, c.inductance_h
    kt, ke = c.k_t_n_m_a, c.k_e_v_s
    g = c.gravity_torque_n_m * math.cos(x0[0]) / it
    # d(friction)/dw: viscous plus the slope of the smoothed static friction.
    dfric = (c.viscous_friction_n_m_s
             + c.static_friction_n_m / W_STICTION_RAD_S / math.cosh(x0[2] / W_STICTION_RAD_S) ** 2)
    A = np.array(
        [
            [0.0, 1.0, 0.0, 0.0],
            [g, 0.0, dfric / it, -kt / it],
            [-g, 0.0, -dfric / i2 - dfric / it, kt / i2 + kt / it],
            [0.0, 0.0, -ke / ind, -r / ind],
        ]
    )
    B = np.array([[0.0], [0.0], [0.0], [1.0 / ind]])
    return A, B


def jacobians_2state(c, x0=(0.0, 0.0), u0=0.0):
    """Analytic A, B of the 2-state model with torque input at (x0, u0)."""
    it = c.lean_inertia_kg_m2
    A = np.array([[0.0, 1.0], [c.gravity_torque_n_m * math.cos(x0[0]) / it, 0.0]])
    B = np.array([[0.0], [-1.0 / it]])
    return A, B


JACOBIANS = {2: jacobians_2state, 3: jacobians_3state, 4: jacobians_4state}


def numeric_jacobians(c, n_states, x0, u0, step=1e-6):
    """A, B by central differences of the nonlinear model (the check on the analytic ones)."""
    f = DERIVATIVES[n_states]
    x0 = [float(v) for v in x0]
    A = np.zeros((n_states, n_states))
    for j in range(n_states):
        hi, lo = list(x0), list(x0)
        hi[j] += step
        lo[j] -= step
        A[:, j] = (np.array(f(c, hi, u0)) - np.array(f(c, lo, u0))) / (2 * step)
    B = ((np.array(f(c, x0, u0 + step)) - np.array(f(c, x0, u0 - step))) / (2 * step)).reshape(-1, 1)
    return A, B


def linear_model(c, n_states=3, x0=None, u0=0.0):
    """(A, B) of the n-state model linearized at x0 (default: upright at rest)."""
    x0 = (0.0,) * n_states if x0 is None else tuple(x0)
    return JACOBIANS[n_states](c, x0, u0)
