"""What `sbmb model --riding` prints (offline): the free-steer bicycle's canonical matrices, eigenvalues
against speed, weave and capsize speeds, the riding-lqr closed loop, and the standing-model check."""

import logging

import numpy as np

from sbmb.control import riding_model
from sbmb.control.whipple import canonical_matrices
from sbmb.errors import UserError
from sbmb.params import load_geometry, load_params
from sbmb.tomlfile import read_toml

log = logging.getLogger(__name__)

DEFAULT_SPEEDS = "0:10:101"


def parse_speeds(text):
    """"START:STOP:N" -> N speeds [m/s] from START to STOP inclusive."""
    parts = text.split(":")
    try:
        if len(parts) != 3:
            raise ValueError
        start, stop, n = float(parts[0]), float(parts[1]), int(parts[2])
    except ValueError:
        raise UserError("--speeds %r: expected START:STOP:N, e.g. 0:10:101" % text) from None
    if n < 1 or not np.isfinite(start) or not np.isfinite(stop) or start < 0 or stop < start:
        raise UserError("--speeds %r: expected 0 <= START <= STOP and N >= 1" % text)
    return np.linspace(start, stop, n) if n > 1 else np.array([start])


def consistency_warnings(params):
    """One line per quantity where the standing model and the riding model at v = 0 differ by > 5 %."""
    d = riding_model.standing_consistency(params)
    lines = []
    for key in ("roll_inertia_kg_m2", "gravity_torque_n_m"):
        standing, riding, rel = d[key]
        if abs(rel) > riding_model.CONSISTENCY_TOLERANCE:
            lines.append("%s: [geometry] gives %s = %.5g, the standing model ([bike]) %.5g: %+.1f %% (more "
                         "than 5 %%); the riding and standing models describe different bikes"
                         % (params.source, key, riding,
                            standing, 100 * rel))
    return lines


def _pairs(values):
    return [[float(e.real), float(e.imag)] for e in values]


def describe_riding(path, speeds):
    """The dict of `sbmb model --riding --json` for the file at path (a bike, or a bicycle's geometry)."""
    has_wheel = path is None or "motor" in read_toml(path)
    if has_wheel:
        params = load_params(path)
        g = params.bike.g_m_s2
        matrices = riding_model.bike_matrices(params)
        source = params.source
    else:
        geometry, g = load_geometry(path)
        matrices = tuple(np.array(m) for m in canonical_matrices(geometry, g))
        source = path
    out = {"config": source, "reaction_wheel": "locked" if has_wheel else "none"}
    for name, m in zip(("M", "C1", "K0", "K2"), matrices):
        out[name] = np.asarray(m).tolist()
    out["g_m_s2"] = g
    out["speeds_m_s"] = [float(v) for v in speeds]
    out["eigenvalues"] = [_pairs(riding_model.eigenvalues(matrices, v, g)) for v in speeds]
    out["weave_speed_m_s"] = riding_model.weave_speed_m_s(matrices, g)
    out["capsize_speed_m_s"] = riding_model.capsize_speed_m_s(matrices, g)
    out["warnings"] = []
    if has_wheel:
        from sbmb.control.riding_design import closed_loop_eigenvalues, design_riding

        gains = design_riding(params)
        closed = closed_loop_eigenvalues(params, gains, speeds)
        out["closed_loop_controller"] = "riding-lqr"
        out["closed_loop_eigenvalues"] = [_pairs(e) for e in closed]
        out["closed_loop_max_real"] = [float(max(e.real)) for e in closed]
        out["schedule_speeds_m_s"] = gains["speeds_m_s"]
        d = riding_model.standing_consistency(params)
        out["standing_consistency"] = {k: {"standing": v[0], "riding_v0": v[1], "relative_difference": v[2]}
                                       for k, v in d.items() if k != "ok"}
        out["warnings"] = consistency_warnings(params)
        for line in out["warnings"]:
            log.warning(line)
    return out


def _speed_label(v):
    return "%.3g" % v


def format_riding_text(d):
    lines = ["sbmb model --riding (%s): linearized Whipple-Carvallo bicycle, reaction wheel %s"
             % (d["config"], d["reaction_wheel"]), "canonical matrices, q = (lean, steer):"]
    for name in ("M", "C1", "K0", "K2"):
        rows = d[name]
        lines.append("  %-2s [[%12.6g %12.6g]  [%12.6g %12.6g]]"
                     % (name, rows[0][0], rows[0][1], rows[1][0], rows[1][1]))
    w, c = d["weave_speed_m_s"], d["capsize_speed_m_s"]
    lines.append("weave speed %s, capsize speed %s; self-stable in between when weave < capsize"
                 % ("%.6f m/s" % w if w is not None else "none", "%.6f m/s" % c if c is not None else "none"))
    lines.append("free-steer eigenvalues [1/s] (re, im):")
    closed = d.get("closed_loop_eigenvalues")
    for i, v in enumerate(d["speeds_m_s"]):
        row = ("  v = %5s m/s: %s"
               % (_speed_label(v), ", ".join("%.4g%+.4gi" % tuple(e) for e in d["eigenvalues"][i])))
        lines.append(row)
    if closed is not None:
        lines.append("riding-lqr closed loop (sampled, s = ln z / Ts; the table spans %g..%g m/s):"
                     % (d["schedule_speeds_m_s"][0], d["schedule_speeds_m_s"][-1]))
        for i, v in enumerate(d["speeds_m_s"]):
            lines.append("  v = %5s m/s: max re %.4g; %s"
                         % (_speed_label(v), d["closed_loop_max_real"][i],
                            ", ".join("%.4g%+.4gi" % tuple(e) for e in closed[i])))
        for k, s in d["standing_consistency"].items():
            lines.append("standing vs riding at v = 0: %s %.6g vs %.6g (%+.3f %%)"
                         % (k, s["standing"], s["riding_v0"], 100 * s["relative_difference"]))
    return "\n".join(lines)
