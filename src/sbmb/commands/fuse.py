"""`sbmb fuse INPUT`: run an orientation estimator over a recorded IMU log or a BROAD .mat trial.

Input CSV: the IMU log format of sbmb.imu_csv (t, gyr_*, acc_*, mag_* with empty cells where there
is no magnetometer sample, optional speed [m/s]: the bike's forward speed, given to every estimator;
those that do not use it ignore it). A .mat file is read as a BROAD trial (imu_gyr, imu_acc, imu_mag,
sampling_rate). Output CSV: t, qw, qx, qy, qz, roll, pitch, yaw (degrees).
"""

import io
import math
import os
import sys

from sbmb.atomic import write_text_atomic
from sbmb.checks import parse_number
from sbmb.errors import ConfigError, UserError
from sbmb.fusion.registry import ESTIMATORS, make_estimator
from sbmb.imu_csv import read_imu_csv


OUTPUT = ("t", "qw", "qx", "qy", "qz", "roll", "pitch", "yaw")
PLOT_METHODS = (("accelerometer", "accel"), ("gyroscope", "gyro"), ("complementary", "complementary"),
                ("Kalman 2D", "kalman2"), ("AHRS 3D", "ahrs9"))


def add_arguments(parser):
    parser.add_argument("input", nargs="?", help="IMU log (.csv) or BROAD trial (.mat)")
    parser.add_argument("--filter", default="ahrs9", help="estimator name (see --list; default ahrs9)")
    parser.add_argument("--out", help="output CSV (default: standard output)")
    parser.add_argument("--plot", metavar="PNG",
                        help="PNG: roll of the --filter estimator beside the thesis's "
                        "methods (Fig. 4.21), unwrapped through +-180 deg")
    parser.add_argument("--list", action="store_true", help="list the estimators and their settings")
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                        help="estimator setting (SI units, see --list); repeatable")


def run(args):
    if args.list:
        print(describe_estimators())
        return 0
    if not args.input:
        raise UserError("fuse: give an INPUT file (or --list)")
    settings = parse_settings(args.filter, args.set)
    samples = load_input(args.input)
    rows = fuse(samples, args.filter, settings)
    text = format_csv(rows)
    if args.out:
        write_text_atomic(args.out, text)
    else:
        sys.stdout.write(text)
    if args.plot:
        plot_roll(roll_series(samples, args.filter, settings), args.plot, args.input)
    return 0


def describe_estimators():
    lines = []
    for name in sorted(ESTIMATORS):
        cls = ESTIMATORS[name]
        doc = (cls.__doc__ or "").strip().splitlines()[0] if cls.__doc__ else ""
        lines.append("%s — %s" % (name, doc))
        for key in sorted(cls.SETTINGS):
            default, meaning = cls.SETTINGS[key]
            lines.append("    %s = %r  (%s)" % (key, default, meaning))
    return "\n".join(lines)


def parse_settings(name, pairs):
    """--set KEY=VALUE strings -> settings dict typed like the estimator's defaults."""
    if name not in ESTIMATORS:
        raise ConfigError("--filter: unknown estimator %r (known: %s)"
                          % (name, ", ".join(sorted(ESTIMATORS))))
    known = ESTIMATORS[name].SETTINGS
    settings = {}
    for pair in pairs:
        key, sep, text = pair.partition("=")
        key = key.strip()
        if not sep:
            raise ConfigError("--set %r: expected KEY=VALUE" % pair)
        if key not in known:
            raise ConfigError("--set %s: %s has no such setting (known: %s)"
                              % (key, name, ", ".join(sorted(known))))
        default = known[key][0]
        text = text.strip()
        if isinstance(default, bool):
            if text.lower() not in ("true", "false", "1", "0"):
                raise ConfigError("--set %s=%s: expected true or false" % (key, text))
            settings[key] = text.lower() in ("true", "1")
        else:
            settings[key] = parse_number(text, "--set %s (%s)" % (key, known[key][1]))
    make_estimator(name, **settings)  # reject wrong kinds early, with the estimator's message
    return settings


def load_input(path):
    """list of (t, gyr, acc, mag or None, speed or None): an IMU CSV log (sbmb.imu_csv) or a BROAD .mat."""
    if not os.path.exists(path):
        raise UserError("%s: no such file" % path)
    if path.lower().endswith(".mat"):
        from sbmb.broad import read_trial

        data = read_trial(path, need_truth=False)
        t, gyr, acc, mag = (data[k].tolist() for k in ("t", "gyr", "acc", "mag"))
        samples = [(t[k], tuple(gyr[k]), tuple(acc[k]), tuple(mag[k]), None) for k in range(len(t))]
    else:
        samples = read_imu_csv(path)
    if len(samples) < 2:
        raise UserError("%s: needs at least 2 samples, has %d" % (path, len(samples)))
    return samples


def fuse(samples, name, settings):
    """Output rows (t, qw, qx, qy, qz, roll, pitch, yaw [deg]) of estimator `name` over samples."""
    est = make_estimator(name, **settings)
    rows = []
    for k, (t, gyr, acc, mag, speed) in enumerate(samples):
        dt = (t - samples[k - 1][0]) if k > 0 else (samples[1][0] - t)
        est.update(gyr, acc, mag, dt, speed)
        q = est.quaternion
        rows.append((t, q[0], q[1], q[2], q[3], math.degrees(est.roll), math.degrees(est.pitch),
                     math.degrees(est.yaw)))
    return rows


def format_csv(rows):
    out = io.StringIO()
    out.write(",".join(OUTPUT) + "\n")
    for r in rows:
        out.write("%.6f,%.9f,%.9f,%.9f,%.9f,%.5f,%.5f,%.5f\n" % r)
    return out.getvalue()


def roll_series(samples, name, settings):
    """[(label, t [s], roll [deg])]: the chosen estimator first (with its settings), then the thesis's
    Fig. 4.21 methods. Roll is unwrapped (continuous through +-180 deg), so a turn over is a line,
    not a band between the two edges."""
    import numpy as np

    wanted = [("%s (--filter)" % name, name, settings)]
    wanted += [(label, method, {}) for label, method in PLOT_METHODS if method != name]
    series = []
    for label, method, method_settings in wanted:
        rows = fuse(samples, method, method_settings)
        roll = np.degrees(np.unwrap(np.radians([r[5] for r in rows])))
        series.append((label, np.array([r[0] for r in rows]), roll))
    return series


def plot_roll(series, png, title):
    """Roll [deg] over time, one line per (label, t, roll) of series; the first drawn bold."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from sbmb.plots import save_png

    fig, ax = plt.subplots(figsize=(9, 4.5))
    for k, (label, t, roll) in enumerate(series):
        ax.plot(t, roll, label=label, linewidth=1.8 if k == 0 else 0.8, zorder=3 if k == 0 else 2)
    ax.set_xlabel("time [s]")
    ax.set_ylabel("roll [deg] (unwrapped)")
    ax.set_title("Roll by method: %s" % os.path.basename(title))
    ax.grid(True)
    ax.legend()
    fig.tight_layout()
    save_png(fig, png)
