"""Plots written as PNG files (matplotlib, no screen needed)."""

import math
import os

from sbmb.atomic import write_atomic


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def save_png(fig, path):
    """Writes a matplotlib figure to path as a PNG, atomically (sbmb.atomic), and closes it; every plot
    sbmb draws."""
    try:
        write_atomic(path, lambda f: fig.savefig(f, format="png", dpi=110))
    finally:
        _pyplot().close(fig)


def _save(fig, path):
    os.makedirs(os.path.dirname(os.path.abspath(path)), exist_ok=True)
    fig.tight_layout()
    save_png(fig, path)


def plot_sim(result, path):
    """The run of `sbmb sim` drawn by plot_log, with the push marked."""
    from sbmb.logs.reader import Log

    rows = result.recorder.rows
    s = result.scenario
    push = s.push_at_s if s.push_torque_n_m and s.push_at_s is not None else None
    log = Log(None, "sim", list(rows[0]) if rows else [], rows, {})
    title = "sbmb sim: %s, %s, start %.1f deg" % (s.controller, s.estimator, s.lean_deg)
    plot_log(log, path, result.params, title=title, push_at_s=push)


def _fault_row(log):
    """(t [s], reason) of the first row whose fault field is set, or None."""
    for row in log.rows:
        if row.get("fault"):
            return row["t_s"], row["fault"]
    return None


def _varies(log, name):
    """True when the column holds values and they are not all zero (a riding field on a standing run)."""
    return any(v for v in log.column(name) if v is not None) if name in log.columns else False


def plot_log(log, path, params, title=None, push_at_s=None):
    """Any run, simulated or real (a sbmb.logs.reader.Log): lean and target; PWM and voltage (as thesis
    Fig. 5.7); wheel speed against the wheel's no-load limit at the supply voltage; steer and speed when
    the bike rode; loop lateness when the run was on a real clock (modelled, and labelled so, on the
    simulated board); the stop (fall or fault) marked on every panel. `params`: the bike the run used
    (pwm_max, supply, motor)."""
    _save(log_figure(log, params, title, push_at_s), path)


def log_figure(log, params, title=None, push_at_s=None):
    """plot_log's figure. A panel draws on its axes and returns the twin axes it added (their traces
    join the panel's legend)."""
    plt = _pyplot()
    t = log.column("t_s")
    panels = [_lean_panel, _output_panel, _wheel_panel]
    if _varies(log, "steer_deg") or _varies(log, "speed_m_s") or _varies(log, "speed_cmd_m_s"):
        panels.append(_ride_panel)
    if _varies(log, "lateness_us") or _varies(log, "step_us"):
        panels.append(_timing_panel)
    fig, axes = plt.subplots(len(panels), 1, sharex=True, figsize=(9, 2.7 * len(panels)))
    twins = [panel(ax, log, t, params) or () for ax, panel in zip(axes, panels)]
    if push_at_s is not None:
        axes[0].axvline(push_at_s, color="tab:red", lw=0.8, ls=":", label="push")
    axes[0].set_title(title or "sbmb: %s" % log.path)
    axes[-1].set_xlabel("time since release [s]")
    stop = _fault_row(log)
    for ax, extra in zip(axes, twins):
        ax.grid(True)
        if stop is not None:
            ax.axvline(stop[0], color="tab:red", lw=1.2)
        handles, labels = ax.get_legend_handles_labels()
        for twin in extra:
            more = twin.get_legend_handles_labels()
            handles, labels = handles + more[0], labels + more[1]
        if handles:
            ax.legend(handles, labels, loc="upper right", fontsize=8)
    if stop is not None:
        axes[0].annotate(stop[1], (stop[0], 1.0), xycoords=("data", "axes fraction"), ha="right", va="top",
                         fontsize=7, color="tab:red")
    return fig


def _lean_panel(ax, log, t, params):
    if log.has("true_lean_deg"):
        ax.plot(t, log.column("true_lean_deg"), label="lean (true)", color="tab:blue")
    if log.has("acc_lean_deg"):
        ax.plot(t, log.column("acc_lean_deg"), label="lean (accelerometer only)", color="0.6", lw=0.5)
    ax.plot(t, log.column("lean_deg"), label="lean (estimated)", color="tab:orange", lw=0.8, alpha=0.8)
    ax.plot(t, log.column("target_deg"), label="target", color="k", ls="--", lw=0.8)
    ax.set_ylabel("lean [deg]")


def _output_panel(ax, log, t, params):
    pwm_max = params.actuator.pwm_max
    ax.plot(t, log.column("pwm"), color="tab:green", lw=0.8, label="PWM")
    for level in (-pwm_max, pwm_max):
        ax.axhline(level, color="tab:green", lw=0.6, ls="--")
    ax.set_ylabel("PWM [-%d..%d]" % (pwm_max, pwm_max))
    volts = ax.twinx()
    volts.plot(t, log.column("voltage_v"), color="tab:purple", lw=0.6, alpha=0.6,
               label="voltage (right axis)")
    volts.set_ylabel("motor voltage [V]")
    lo, hi = ax.get_ylim()
    volts_per_pwm = params.actuator.supply_voltage_v / pwm_max
    volts.set_ylim(lo * volts_per_pwm, hi * volts_per_pwm)
    return (volts,)


def _wheel_panel(ax, log, t, params):
    """The wheel speeds, scaled to them; the no-load limit drawn where it is on the scale, else named."""
    peak = 0.0
    for name, label, colour in (("true_wheel_speed_rad_s", "true", "tab:blue"),
                                ("wheel_speed_enc_rad_s", "encoder", "tab:cyan"),
                                ("wheel_speed_est_rad_s", "controller's", "tab:orange")):
        if log.has(name):
            values = log.column(name)
            ax.plot(t, values, label=label, color=colour, lw=0.8)
            peak = max([peak] + [abs(v) for v in values if v is not None and math.isfinite(v)])
    from sbmb.control.plant_constants import PlantConstants

    limit = PlantConstants(params).no_load_speed_rad_s
    if peak >= 0.5 * limit:
        for level in (-limit, limit):
            ax.axhline(level, color="tab:red", lw=0.8, ls="--")
        ax.text(t[0], limit, " no-load limit %.0f rad/s" % limit, va="top", fontsize=8, color="tab:red")
    else:
        span = max(1.2 * peak, 0.1)
        ax.set_ylim(-span, span)
        ax.text(t[0], span, " no-load limit ±%.0f rad/s: off this scale (peak %.2g rad/s)" % (limit, peak),
                va="top", fontsize=8, color="tab:red")
    ax.set_ylabel("wheel speed [rad/s]")


def _ride_panel(ax, log, t, params):
    ax.plot(t, log.column("steer_deg"), label="steer (servo)", color="tab:brown", lw=0.8)
    ax.plot(t, log.column("steer_cmd_deg"), label="steer command", color="tab:brown", lw=0.6, ls="--")
    ax.set_ylabel("steer [deg]")
    speed = ax.twinx()
    if log.has("speed_m_s"):
        speed.plot(t, log.column("speed_m_s"), label="speed", color="tab:olive", lw=0.8)
    speed.plot(t, log.column("speed_cmd_m_s"), label="speed command", color="tab:olive", lw=0.6, ls="--")
    speed.set_ylabel("speed [m/s]")
    speed.legend(loc="lower right", fontsize=8)


def _timing_panel(ax, log, t, params):
    """Start lateness and step duration against the period; on the simulated board (its truth columns)
    these are the timing model's (sbmb.sim.timing), not a measurement, and say so."""
    modelled = " (modelled)" if log.has("true_lean_deg") else ""
    ax.plot(t, log.column("lateness_us"), label="start lateness" + modelled, color="tab:gray", lw=0.6)
    ax.plot(t, log.column("step_us"), label="step duration" + modelled, color="k", lw=0.6)
    ax.axhline(1e6 / params.loop.rate_hz, color="tab:red", lw=0.8, ls="--", label="loop period")
    ax.set_ylabel("loop [us]%s" % (", modelled" if modelled else ""))


def plot_replay(log, replayed_rows, path, summary):
    """Recorded against replayed: lean estimate, and wheel voltage command; returns path."""
    plt = _pyplot()
    t_rec = log.column("t_s")
    t_rep = [r["t_s"] for r in replayed_rows]
    fig, (ax1, ax2) = plt.subplots(2, 1, sharex=True, figsize=(9, 6))
    for ax, name, label in ((ax1, "lean_deg", "lean estimate [deg]"),
                            (ax2, "voltage_v", "wheel voltage [V]")):
        ax.plot(t_rec, log.column(name), label="recorded", color="tab:blue", lw=1.2)
        ax.plot(t_rep, [r.get(name) for r in replayed_rows], label="replayed", color="tab:orange", lw=0.8,
                ls="--")
        c = summary["compare"].get(name)
        if c and c["rows"]:
            label += "\nRMS diff %.3g" % c["rms_diff"]
        ax.set_ylabel(label)
        ax.grid(True)
        ax.legend(loc="upper right", fontsize=8)
    changes = " ".join(summary["changes"]) or "recorded settings"
    ax1.set_title("sbmb replay: %s, %s, %s (%s)"
                  % (log.path, summary["controller"], summary["filter"], changes), fontsize=9)
    ax2.set_xlabel("time since release [s]")
    _save(fig, path)
    return path


def plot_open_loop(times, responses, path):
    """Open-loop responses of the linear model (thesis Fig. 5.5); responses: {label: N x 3 array}."""
    plt = _pyplot()
    names = ("lean [rad]", "lean rate [rad/s]", "wheel speed [rad/s]")
    fig, axes = plt.subplots(3, 1, sharex=True, figsize=(8, 7))
    for label, (t, x) in responses.items():
        step = label != "continuous"
        for i, ax in enumerate(axes):
            if step:
                ax.step(t, x[:, i], where="post", label=label, lw=0.9)
            else:
                ax.plot(t, x[:, i], label=label, lw=1.5, color="k")
    for ax, name in zip(axes, names):
        ax.set_ylabel(name)
        ax.grid(True)
    axes[0].legend(fontsize=8)
    axes[0].set_title("Open loop from x0 = [0.1, 0, 0]: continuous vs discrete (Ts = 0.01 s)")
    axes[-1].set_xlabel("time [s]")
    _save(fig, path)


def plot_ride(result, path, title):
    """A ride: the top-view path beside lean, steer, speed and the wheel speed against its limit."""
    plt = _pyplot()
    rec = result.recorder
    t = rec.column("t_s")
    limit = result.metrics["wheel_speed_limit_rad_s"]
    fig = plt.figure(figsize=(13, 8))
    grid = fig.add_gridspec(4, 2, width_ratios=(1, 1.4))
    top = fig.add_subplot(grid[:, 0])
    top.plot(rec.column("y_m"), rec.column("x_m"), color="tab:blue", lw=1.2)
    top.plot(rec.column("y_m")[:1], rec.column("x_m")[:1], "go", label="start")
    top.plot(rec.column("y_m")[-1:], rec.column("x_m")[-1:], "rs", label="end")
    top.set_xlabel("east [m]")
    top.set_ylabel("north [m]")
    top.set_aspect("equal", adjustable="datalim")
    top.set_title("path (seen from above)")
    top.grid(True)
    top.legend(fontsize=8)
    series = (
        ("lean [deg]", (("true_lean_deg", "true"), ("lean_deg", "estimated"), ("target_deg", "target"))),
        ("steer [deg]", (("true_steer_deg", "true"), ("steer_deg", "commanded"), ("steer_cmd_deg", "rider"))),
        ("speed [m/s]",
         (("true_speed_m_s", "true"), ("speed_m_s", "estimated"), ("speed_cmd_m_s", "commanded"))),
        ("wheel speed [rad/s]",
         (("true_wheel_speed_rad_s", "true"), ("wheel_speed_est_rad_s", "controller's"))),
    )
    axes = []
    for i, (label, columns) in enumerate(series):
        ax = fig.add_subplot(grid[i, 1], sharex=axes[0] if axes else None)
        for column, name in columns:
            ax.plot(t, rec.column(column), lw=1.0 if name == "true" else 0.8, label=name)
        ax.set_ylabel(label)
        ax.grid(True)
        ax.legend(loc="upper right", fontsize=7)
        axes.append(ax)
    for sign in (1, -1):
        axes[-1].axhline(sign * limit, color="tab:red", ls="--", lw=0.8)
    axes[-1].set_xlabel("time since release [s]")
    axes[0].set_title(title)
    _save(fig, path)


def plot_eigenvalues(d, path):
    """Real and imaginary parts of the eigenvalues against speed (as the paper's Fig. 3), with the
    riding-lqr closed loop's real parts when present."""
    import numpy as np

    plt = _pyplot()
    v = np.array(d["speeds_m_s"])
    e = np.array(d["eigenvalues"])  # speeds x 4 x (re, im)
    fig, ax = plt.subplots(figsize=(8, 5.5))
    for j in range(e.shape[1]):
        ax.plot(v, e[:, j, 0], ".", color="k", ms=3, label="real part" if j == 0 else None)
        ax.plot(v, np.abs(e[:, j, 1]), ".", color="tab:blue", ms=2,
                label="|imaginary part|" if j == 0 else None)
    closed = d.get("closed_loop_eigenvalues")
    if closed is not None:
        c = np.array(closed)
        for j in range(c.shape[1]):
            ax.plot(v, c[:, j, 0], "x", color="tab:red", ms=3,
                    label="riding-lqr closed loop, real" if j == 0 else None)
    for name, color in (("weave_speed_m_s", "tab:green"), ("capsize_speed_m_s", "tab:orange")):
        if d[name] is not None:
            ax.axvline(d[name], color=color, ls="--", lw=0.8, label="%s %.4f m/s"
                       % (name.split("_")[0], d[name]))
    ax.axhline(0.0, color="grey", lw=0.6)
    lo = min(-10.0, float(np.min(e[:, :, 0])))
    ax.set_ylim(max(lo, -10.0), 10.0)
    ax.set_xlabel("speed v [m/s]")
    ax.set_ylabel("eigenvalues [1/s]")
    ax.set_title("Eigenvalues against speed (%s)" % d["config"])
    ax.grid(True)
    ax.legend(fontsize=8, loc="lower left")
    _save(fig, path)
    plt.close(fig)
