"""The identification's report: the JSON document (`--json`), the text summary, the comment block of
IDENTIFIED.toml and the plot (offline)."""

import math

import numpy as np

from sbmb.control.plant_constants import PlantConstants
from sbmb.identify.model import GROUPS, GROUP_NAMES, time_constant_s
from sbmb.identify.session import ENTRIES, INPUTS, INTERVAL_SIGMAS, NOT_IDENTIFIED_FRACTION, interval
from sbmb.plots import save_png

NOT_SEPARABLE = (
    "each mass, length and inertia: only a = M g l / J and r = I2 / J (the scale: I2 kept as believed)",
    "the motor's constant k (k_t = k_e) and R apart: only g = k / (R I2) (R kept as believed, k = g R I2)",
    "the back-EMF's braking k^2 / R and the viscous friction b apart: they brake the wheel alike, only their "
    "sum shows in D (b = D I2 - k^2 / R with the kept R)",
    "the winding's inductance: its L/R of about 0.3 ms is far below the 10 ms loop period (the fitted input "
    "delay takes it in)",
)
DELAY_MEANING = {"input_delay_s": "the input's effect after the loop's tick (actuation latency, the "
                 "current's lag)", "imu_delay_s": "the gyro's lag behind the encoder (the IMU's filter)"}
SIGNAL_UNITS = {"gyro": "gyro_rad_s", "encoder": "encoder_rad"}


def scale_kept(believed):
    c = PlantConstants(believed)
    return {"i2_kg_m2": c.wheel_inertia_kg_m2, "resistance_ohm": c.resistance_ohm}


def _rms(values):
    return {SIGNAL_UNITS[k]: v for k, v in values.items() if k in SIGNAL_UNITS}


def document(ident, believed, runs, files, notes):
    """The --json document: exactly A, B, std_A, std_B, parameters, fit, experiments."""
    parameters = {}
    for name in GROUP_NAMES:
        unit, meaning = GROUPS[name]
        parameters[name] = {"value": ident.groups[name], "std": ident.std[name],
                            "interval": list(interval(ident.groups[name], ident.std[name])),
                            "believed": ident.believed_groups[name], "identified": name in ident.identified,
                            "unit": unit, "meaning": meaning}
    for name, value in ident.delays.items():
        if name in ident.delay_std:
            parameters[name] = {"value": value, "std": ident.delay_std[name], "believed": None,
                                "identified": True, "unit": "s", "meaning": DELAY_MEANING[name]}
    parameters["wheel_time_constant_s"] = {"value": time_constant_s(ident.groups), "std": None,
                                           "believed": time_constant_s(ident.believed_groups),
                                           "identified": True,
                                           "unit": "s", "meaning": "1 / D: the held wheel's time constant"}
    fit = {
        "input_voltage": ident.input_source,
        "input_voltage_meaning": INPUTS[ident.input_source],
        "imu_samples_per_read": ident.imu_samples_per_read,
        "residual_rms": _rms(ident.fit_rms),
        "samples": {SIGNAL_UNITS.get(k, k): v for k, v in ident.result.samples.items()},
        "cross_validation": None if ident.validation is None else {
            "identified": _rms(ident.validation["identified"]),
            "believed": _rms(ident.validation["believed"])},
        "solver": ident.result.solver,
        "identified": ident.identified,
        "not_identified": ident.not_identified,
        "entries": {entry: {"value": ident.letters[k], "std": ident.std_letters[k],
                            "interval": list(interval(ident.letters[k], ident.std_letters[k])),
                            "identified": ident.letter_identified[k]} for entry, k in ENTRIES.items()},
        "interval_sigmas": INTERVAL_SIGMAS,
        "not_separable": list(NOT_SEPARABLE),
        "scale_kept": scale_kept(believed),
        "notes": notes,
        "config": files["config"],
        "gains": files["gains"],
    }
    experiments = []
    for experiment, record, note in runs:
        entry = record.summary() if record is not None else {
            "kind": experiment.kind, "samples": 0, "duration_s": 0.0, "stop_reason": None, "encoder": False,
            "phases": [{"name": p.name, "duration_s": p.duration_s, "use": p.use} for p in experiment.phases]}
        entry["note"] = note
        experiments.append(entry)
    return {"A": ident.A, "B": [row[0] for row in ident.B], "std_A": ident.std_A, "std_B": ident.std_B,
            "parameters": parameters, "fit": fit, "experiments": experiments}


def _pm(value, std, fmt="%.5g"):
    return (fmt % value) + ("" if std is None else " +- " + (fmt % std))


def gyro_model(ident):
    n = ident.imu_samples_per_read
    if n > 1:
        return ("the lean rate's mean over the loop period (the configuration's IMU averages %d FIFO samples "
                "a read)" % n)
    return "the lean rate at its sample (the configuration's IMU reads one sample at a time)"


def header_lines(ident, believed, board, date, gains_path):
    """The comment block on top of IDENTIFIED.toml."""
    lines = ["# Identified by `sbmb identify --board %s` on %s from the believed %s;"
             % (board, date, believed.source),
             "# input: %s; gyro: %s." % (INPUTS[ident.input_source], gyro_model(ident)),
             "# What the lean and wheel signals separate (value +- standard deviation, believed):"]
    for name in GROUP_NAMES:
        unit, meaning = GROUPS[name]
        shown = (_pm(ident.groups[name],
                     ident.std[name]) + ("" if name in ident.identified else " (not identified)"))
        lines.append("#   %-24s %s %s (believed %.5g): %s"
                     % (name, shown, unit, ident.believed_groups[name], meaning))
    scale = scale_kept(believed)
    lines.append("# Kept as believed, the scale no signal fixes: I2 = %.6g kg m^2, R = %.5g ohm (k_t = k_e = "
                 "g R I2)." % (scale["i2_kg_m2"], scale["resistance_ohm"]))
    lines.append("# The values marked \"identified\" below reproduce the groups with them; every other line "
                 "is the believed file's.")
    lines.append("# Gains designed for this file: %s" % gains_path)
    return lines


def summary_lines(ident, believed, runs, files, notes, board, plant_source):
    deg = math.degrees
    lines = ["sbmb identify: board %s%s; believed %s"
             % (board, " (the simulated bike: %s)" % plant_source if plant_source else "",
                believed.source)]
    for experiment, record, note in runs:
        if record is None:
            lines.append("  %-8s %s" % (experiment.kind, note))
        else:
            lines.append("  %-8s %.1f s, %d samples (%s)"
                         % (experiment.kind, record.t_s[-1], len(record), note))
    lines.append("  input: %s" % INPUTS[ident.input_source])
    lines.append("  gyro: %s" % gyro_model(ident))
    not_identified = "not identified: std above %.0f %% of the value" % (100 * NOT_IDENTIFIED_FRACTION)
    lines.append("  identified (value +- std, believed, change):")
    for name in GROUP_NAMES:
        value, before = ident.groups[name], ident.believed_groups[name]
        change = "%+.2f %%" % (100.0 * (value / before - 1.0)) if before else ""
        lines.append("    %-24s %-24s %-10s believed %.5g  %s%s" % (
            name, _pm(value, ident.std[name]), GROUPS[name][0], before, change,
            "" if name in ident.identified else "  (%s)" % not_identified))
    for name, std in ident.delay_std.items():
        lines.append("    %-24s %.2f +- %.2f ms" % (name, 1e3 * ident.delays[name], 1e3 * std))
    lines.append("  A = %s" % _matrix(ident.A))
    lines.append("  B = [%s]" % ", ".join("%.5g" % row[0] for row in ident.B))
    lines.append("  entries (value, interval of +-%g std):" % INTERVAL_SIGMAS)
    for entry, k in ENTRIES.items():
        low, high = interval(ident.letters[k], ident.std_letters[k])
        lines.append("    %-4s %-3s %11.5g  [%.5g, %.5g]%s"
                     % (entry, "(%s)" % k, ident.letters[k], low, high,
                        "" if ident.letter_identified[k] else "  " + not_identified))
    rms = ident.fit_rms
    parts = []
    if "gyro" in rms:
        parts.append("gyro %.4f deg/s" % deg(rms["gyro"]))
    if "encoder" in rms:
        parts.append("encoder %.4f deg" % deg(rms["encoder"]))
    lines.append("  fit residual RMS: " + ", ".join(parts))
    if ident.validation is not None:
        cv = []
        for key, unit, scale in (("gyro", "deg/s", deg), ("encoder", "deg", deg)):
            if key in ident.validation["identified"]:
                mine, theirs = ident.validation["identified"][key], ident.validation["believed"][key]
                cv.append("%s %.4f %s (believed model %.4f: %.1fx)"
                          % (key, scale(mine), unit, scale(theirs), theirs / mine))
        lines.append("  cross-validation on data not fitted: " + ", ".join(cv))
    lines.append("  not separable by these signals:")
    lines += ["    - " + text for text in NOT_SEPARABLE]
    lines += ["  note: " + n for n in notes]
    lines.append("  wrote %s (a complete bike file: --config %s) and its gains %s"
                 % (files["config"], files["config"], files["gains"]))
    return lines


def _matrix(rows):
    return "[" + "; ".join(", ".join("%.5g" % v for v in row) for row in rows) + "]"


def plot(path, ident, runs):
    """Each record's measured signal beside the identified model's (fit and cross-validation)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from sbmb.identify import fit as fitting

    panels = []
    for label, segments, problem, p in _simulations(ident, fitting):
        for s, (index, lean, rate, w) in zip(segments, problem.simulated(p)):
            panels.append((label, s, index, rate, w))
    if not panels:
        return
    fig, axes = plt.subplots(len(panels), 1, figsize=(10, 2.6 * len(panels)), squeeze=False)
    for ax, (label, s, index, rate, w) in zip(axes[:, 0], panels):
        t = index * s.period_s
        if s.held:
            measured = np.gradient(s.encoder, s.period_s, axis=1)
            ax.plot(t.ravel(), measured.ravel(), ".", ms=1.5, color="0.5", label="encoder speed")
            _segments_plot(ax, t, w, "model wheel speed")
            ax.set_ylabel("wheel [rad/s]")
        else:
            ax.plot(t.ravel(), np.degrees(s.gyro).ravel(), ".", ms=1.5, color="0.5", label="roll gyro")
            _segments_plot(ax, t, np.degrees(rate), "model lean rate")
            ax.set_ylabel("lean rate [deg/s]")
        ax.set_title("%s experiment, %s" % (s.kind, label))
        ax.legend(loc="upper right", fontsize=8)
    axes[-1, 0].set_xlabel("time since arming [s]")
    fig.tight_layout()
    save_png(fig, path)


def _segments_plot(ax, t, values, label):
    for i in range(t.shape[0]):
        ax.plot(t[i], values[i], color="C0", lw=0.8, label=label if i == 0 else None)


def _simulations(ident, fitting):
    out = [("fit", ident.fit_segments, ident.result.problem, ident.result.p)]
    if ident.validation_segments:
        problem, p = fitting.fit_states(ident.validation_segments, ident.groups, ident.delays,
                                        ident.result.problem.sigma)
        out.append(("cross-validation", ident.validation_segments, problem, p))
    return out
