"""BROAD trials (Laidig et al. 2021) as data sets of `sbmb bench fusion`: scipy.io.loadmat, lazily.

A trial's IMU frame is used as the body frame as it is (any right-handed frame works: the
estimators track it relative to NED). The optical truth is IMU -> ENU-like; it is turned into
IMU -> NED with Q_NED_ENU so that every estimate can be compared in NED. Errors count only where
`movement` is 1 and the truth is finite.
"""

import math
import os

import numpy as np

S = math.sqrt(0.5)
Q_NED_ENU = np.array([0.0, S, S, 0.0])

TRIALS = (
    "02_undisturbed_slow_rotation_B", "07_undisturbed_fast_rotation_B", "11_undisturbed_slow_translation_B",
    "16_undisturbed_fast_translation_B", "21_undisturbed_fast_combined", "24_disturbed_tapping_A",
    "26_disturbed_phone_vibration_A", "30_disturbed_stationary_magnet_C", "32_disturbed_attached_magnet_1cm",
)


def default_folder():
    """../shared/data/broad beside the checkout (CI layout)."""
    here = os.path.dirname(os.path.abspath(__file__))
    checkout = os.path.dirname(os.path.dirname(os.path.dirname(here)))
    return os.path.join(os.path.dirname(checkout), "shared", "data", "broad")


def load_trial(path):
    """dict like synthetic_imu.make_dataset's, plus mask (movement phases)."""
    import scipy.io
    raw = scipy.io.loadmat(path)
    rate = float(np.asarray(raw["sampling_rate"]).squeeze())
    n = len(raw["imu_gyr"])
    q_enu = np.asarray(raw["opt_quat"], dtype=float)
    w, x, y, z = q_enu.T
    pw, px, py, pz = Q_NED_ENU
    q_ned = np.stack([pw * w - px * x - py * y - pz * z, pw * x + px * w + py * z - pz * y,
                      pw * y - px * z + py * w + pz * x, pw * z + px * y - py * x + pz * w], axis=1)
    return {"name": os.path.splitext(os.path.basename(path))[0], "rate_hz": rate, "t": np.arange(n) / rate,
            "gyr": np.asarray(raw["imu_gyr"], dtype=float), "acc": np.asarray(raw["imu_acc"], dtype=float),
            "mag": np.asarray(raw["imu_mag"], dtype=float), "quat": q_ned, "speed": None,
            "mask": np.asarray(raw["movement"]).squeeze().astype(bool)}


def trial_paths(folder):
    """Paths of the nine trials in folder that exist."""
    paths = [os.path.join(folder, name + ".mat") for name in TRIALS]
    return [p for p in paths if os.path.exists(p)]
