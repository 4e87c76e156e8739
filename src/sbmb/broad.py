"""BROAD trials (Laidig et al. 2021, CC BY 4.0): where they are and how to read them (scipy, lazily).

Finding them: `--data DIR`, else $SBMB_BROAD_DIR, else ../shared/data/broad beside the checkout
(a source checkout or worktree). A trial's IMU frame is used as the body frame as it is (any
right-handed frame works: estimators track it relative to their world). Its optical truth is
IMU -> ENU-like, turned into IMU -> NED with quat_np.Q_NED_ENU so every estimate is compared in
NED; NaN where the markers were not seen. `movement` marks the samples BROAD's evaluation counts.
"""

import os

import numpy as np

from sbmb.errors import UserError

ENV = "SBMB_BROAD_DIR"
# The nine trials of ../shared/data/broad (of BROAD's 39), as listed in its README.
TRIALS = (
    "02_undisturbed_slow_rotation_B", "07_undisturbed_fast_rotation_B", "11_undisturbed_slow_translation_B",
    "16_undisturbed_fast_translation_B", "21_undisturbed_fast_combined", "24_disturbed_tapping_A",
    "26_disturbed_phone_vibration_A", "30_disturbed_stationary_magnet_C", "32_disturbed_attached_magnet_1cm",
)
IMU_FIELDS = ("imu_gyr", "imu_acc", "imu_mag", "sampling_rate")


def _checkout_folder():
    """../shared/data/broad beside the checkout this module runs from, or None (an installed package)."""
    here = os.path.dirname(os.path.abspath(__file__))
    checkout = os.path.dirname(os.path.dirname(here))  # src/sbmb -> checkout
    if not os.path.exists(os.path.join(checkout, "pyproject.toml")):
        return None
    for base in (os.path.dirname(checkout), os.path.dirname(os.path.dirname(checkout))):  # checkout, worktree
        folder = os.path.join(base, "shared", "data", "broad")
        if os.path.isdir(folder):
            return folder
    return None


def find_folder(given=None):
    """The folder with the BROAD .mat trials; UserError (one line: where it looked, what to do) if none."""
    if given:
        candidates = [("--data", given)]
    elif os.environ.get(ENV):
        candidates = [(ENV, os.environ[ENV])]
    else:
        candidates = [("the checkout's ../shared/data/broad", _checkout_folder())]
    source, folder = candidates[0]
    if folder and os.path.isdir(folder) and trial_paths(folder):
        return folder
    where = "%s (%s)" % (folder, source) if folder else source
    raise UserError("BROAD trials not found in %s: give --data DIR or set %s to the folder with the .mat "
                    "trials (BROAD, doi:10.3390/data6070072)" % (where, ENV))


def trial_paths(folder):
    """Paths of the nine trials that exist in folder."""
    paths = [os.path.join(folder, name + ".mat") for name in TRIALS]
    return [p for p in paths if os.path.exists(p)]


def read_trial(path, need_truth=True):
    """A BROAD .mat file as a data set: dict name, rate_hz, t, gyr [rad/s], acc [m/s^2], mag [uT]
    (N x 3, IMU frame), speed None and, with need_truth, quat (N x 4, IMU -> NED, NaN where unseen)
    and mask (movement phases). UserError naming the file and field when it is not such a file."""
    import scipy.io

    from sbmb.sim import quat_np

    if not os.path.exists(path):
        raise UserError("%s: no such file" % path)
    try:
        raw = scipy.io.loadmat(path)
    except Exception as exc:  # scipy raises several kinds for a bad file
        raise UserError("%s: not a readable MATLAB file (%s)" % (path, exc)) from None
    fields = IMU_FIELDS + (("opt_quat", "movement") if need_truth else ())
    for field in fields:
        if field not in raw:
            raise UserError("%s: missing field %s (a BROAD trial has %s)" % (path, field, ", ".join(fields)))
    rate = float(np.asarray(raw["sampling_rate"]).squeeze())
    if not rate > 0.0 or not np.isfinite(rate):
        raise UserError("%s: field sampling_rate: %r is not a rate in Hz" % (path, rate))
    arrays = {k: np.ascontiguousarray(raw[k], dtype=float) for k in ("imu_gyr", "imu_acc", "imu_mag")}
    n = len(arrays["imu_gyr"])
    for field, array in arrays.items():
        if array.shape != (n, 3):
            raise UserError("%s: field %s has shape %s, expected (%d, 3) like imu_gyr"
                            % (path, field, array.shape, n))
    data = {"name": os.path.splitext(os.path.basename(path))[0], "rate_hz": rate, "t": np.arange(n) / rate,
            "gyr": arrays["imu_gyr"], "acc": arrays["imu_acc"], "mag": arrays["imu_mag"], "speed": None}
    if need_truth:
        truth = np.asarray(raw["opt_quat"], dtype=float)
        movement = np.asarray(raw["movement"]).squeeze()
        if truth.shape != (n, 4) or movement.shape != (n,):
            raise UserError("%s: opt_quat %s / movement %s do not match imu_gyr's %d samples"
                            % (path, truth.shape, movement.shape, n))
        data["quat"] = quat_np.multiply(quat_np.Q_NED_ENU, truth)
        data["mask"] = movement.astype(bool)
    return data
