"""Raw vs calibrated plots (thesis Figs. 4.10-4.13): the XY plane and 3-D; gyro rates with the bias."""

import numpy as np

from sbmb.plots import save_png


def plot_ellipsoid(path, raw, calibrated, title, unit):
    """Writes a PNG: raw (blue) and calibrated (red) points, in the XY plane and in 3-D."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    raw = np.asarray(raw, float)
    calibrated = np.asarray(calibrated, float)
    fig = plt.figure(figsize=(11, 5))
    xy = fig.add_subplot(1, 2, 1)
    xy.plot(raw[:, 0], raw[:, 1], "b.", ms=3, label="raw")
    xy.plot(calibrated[:, 0], calibrated[:, 1], "r.", ms=3, label="calibrated")
    xy.set_xlabel("X [%s]" % unit)
    xy.set_ylabel("Y [%s]" % unit)
    xy.set_aspect("equal", adjustable="datalim")
    xy.grid(True)
    xy.legend()
    xy.set_title("%s: XY plane" % title)
    space = fig.add_subplot(1, 2, 2, projection="3d")
    space.scatter(raw[:, 0], raw[:, 1], raw[:, 2], c="b", s=3, label="raw")
    space.scatter(calibrated[:, 0], calibrated[:, 1], calibrated[:, 2], c="r", s=3, label="calibrated")
    space.set_xlabel("X [%s]" % unit)
    space.set_ylabel("Y [%s]" % unit)
    space.set_zlabel("Z [%s]" % unit)
    space.legend()
    space.set_title("%s: 3-D" % title)
    fig.tight_layout()
    save_png(fig, path)


def plot_gyro(path, t, gyr, bias):
    """Writes a PNG: the still record's rates [deg/s] with the estimated bias of each axis."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    t = np.asarray(t, float)
    gyr = np.degrees(np.asarray(gyr, float))
    fig, ax = plt.subplots(figsize=(9, 4))
    for k, (axis, colour) in enumerate(zip("XYZ", "rgb")):
        ax.plot(t - t[0], gyr[:, k], colour + "-", lw=0.7, label="gyr %s" % axis)
        ax.axhline(np.degrees(bias[k]), color=colour, ls="--", lw=1.2)
    ax.set_xlabel("time [s]")
    ax.set_ylabel("rate [deg/s]")
    ax.set_title("Gyro bias: rates at rest, dashed lines the estimated bias")
    ax.grid(True)
    ax.legend()
    fig.tight_layout()
    save_png(fig, path)
