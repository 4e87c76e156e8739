"""Error metrics of `sbmb bench fusion` (numpy), exactly as BROAD's published evaluation computes them
(Laidig et al. 2021, the dataset's example code, broad_utils.calculateRMSE):

- error quaternion in the world frame: q_err = q_est * q_true^-1 (both normalised, then q_err too);
- heading error 2 atan(|z / w|) of q_err, inclination error 2 acos(sqrt(w^2 + z^2)) of q_err, total
  error 2 acos(|w|) (what BROAD's parameter search minimises);
- RMS over the samples that count (BROAD: the movement phases), NaN (truth not seen) left out;
- no heading offset is removed: BROAD's optical reference frame is aligned with the magnetometer's
  ENU frame, so a 9D estimate is compared as it is. (A 6D estimate has no heading reference; its
  heading error is not reported.)
Both frames may be any world frame whose z axis is vertical (NED here): the two angles do not
depend on which. Roll and pitch errors (synthetic data): differences of Euler ZYX angles, wrapped.
"""

import numpy as np

from sbmb.sim import quat_np


def _rms_deg(x):
    return float(np.degrees(np.sqrt(np.nanmean(x ** 2))))


def error_quaternion(q_est, q_true):
    """q_est * q_true^-1, normalised (rows)."""
    return quat_np.normalized(quat_np.multiply(quat_np.normalized(q_est),
                                               quat_np.conjugate(quat_np.normalized(q_true))))


def errors(q_est, q_true, mask):
    """dict of RMS errors [deg] over the rows where mask is True: heading, inclination, total (BROAD's
    definitions), roll, pitch. Rows whose truth is NaN count as nothing (nanmean)."""
    q_err = error_quaternion(q_est, q_true)[mask]
    with np.errstate(divide="ignore", invalid="ignore"):
        heading = 2 * np.arctan(np.abs(q_err[:, 3] / q_err[:, 0]))
    total = 2 * np.arccos(np.clip(np.abs(q_err[:, 0]), 0.0, 1.0))
    inclination = 2 * np.arccos(np.clip(np.sqrt(q_err[:, 0] ** 2 + q_err[:, 3] ** 2), 0.0, 1.0))
    euler = (quat_np.to_euler(quat_np.normalized(q_est[mask]))
             - quat_np.to_euler(quat_np.normalized(q_true[mask])))
    euler = (euler + np.pi) % (2 * np.pi) - np.pi
    return {"roll": _rms_deg(euler[:, 0]), "pitch": _rms_deg(euler[:, 1]),
            "inclination": _rms_deg(inclination), "heading": _rms_deg(heading), "total": _rms_deg(total)}
