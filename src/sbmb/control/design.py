"""Offline controller design with python-control: discretization, ctrb/obsv, LQR, pole placement.

Runs on the host, never in the loop; its results are stored as gains (`sbmb.control.gains`).
"""

import control
import numpy as np

# Output matrices C of the 3-state model for each sensor set (eq. 5.3 / 5.5).
SENSOR_SETS_3STATE = {
    "angle": np.array([[1.0, 0.0, 0.0]]),
    "angle+rate": np.array([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0]]),
    "angle+rate+wheel": np.eye(3),
}


def discretize_euler(A, B, ts_s):
    """Forward Euler, thesis eq. 4.8: x[k+1] = x[k] + Ts (A x[k] + B u[k])."""
    n = A.shape[0]
    return np.eye(n) + ts_s * A, ts_s * B


def discretize_zoh(A, B, ts_s):
    """Zero-order hold (exact for a piecewise-constant input), by python-control's c2d."""
    n, m = A.shape[0], B.shape[1]
    sysd = control.c2d(control.ss(A, B, np.eye(n), np.zeros((n, m))), ts_s, method="zoh")
    return np.asarray(sysd.A), np.asarray(sysd.B)


def controllability_rank(A, B):
    """Rank of Qc = [B, AB, ..., A^(n-1) B] (eq. 5.4)."""
    return int(np.linalg.matrix_rank(control.ctrb(A, B)))


def observability_rank(A, C):
    """Rank of Qo = [C; CA; ...; CA^(n-1)] (eq. 5.5)."""
    return int(np.linalg.matrix_rank(control.obsv(A, C)))


def observability_by_sensor_set(A):
    """{sensor set: rank} for the 3-state model."""
    return {name: observability_rank(A, C) for name, C in SENSOR_SETS_3STATE.items()}


def lqr_continuous(A, B, q_diag, r):
    """K minimising the integral of x'Qx + u'Ru for u = -K x."""
    K, _, _ = control.lqr(A, B, np.diag(q_diag), np.array([[r]]))
    return np.asarray(K).ravel()


def lqr_discrete(A, B, q_diag, r, ts_s):
    """Discrete LQR on the ZOH-discretized plant at sample time ts_s."""
    Ad, Bd = discretize_zoh(A, B, ts_s)
    K, _, _ = control.dlqr(Ad, Bd, np.diag(q_diag), np.array([[r]]))
    return np.asarray(K).ravel()


def place_poles(A, B, poles):
    """State feedback K placing the closed-loop poles of A - B K."""
    return np.asarray(control.place(A, B, poles)).ravel()


def observer_gain(A, C, poles):
    """Luenberger gain L placing the poles of A - L C."""
    return np.asarray(control.place(A.T, C.T, poles)).T
