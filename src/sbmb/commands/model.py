"""`sbmb model`: the plant's parameters, linear model, ctrb/obsv ranks and LQR gains; with `--riding`,
the riding bike (Whipple-Carvallo) against speed."""

import json
import logging
import math

import numpy as np

from sbmb.control.design import (
    controllability_rank,
    discretize_euler,
    discretize_zoh,
    observability_by_sensor_set,
)
from sbmb.control.gain_design import design_gains
from sbmb.control.linearize import linear_model
from sbmb.control.plant_constants import RPM_TO_RAD_S, PlantConstants
from sbmb.control.plausibility import inertia_checks, inertia_warnings
from sbmb.control.riding_report import (
    DEFAULT_SPEEDS,
    consistency_warnings,
    describe_riding,
    format_riding_text,
    parse_speeds,
)
from sbmb.errors import UserError
from sbmb.params import load_params
from sbmb.plots import plot_eigenvalues


DEFAULT_PLOT = "default"  # out/model_open_loop.png, or out/model_riding.png with --riding
OPEN_LOOP_X0 = (0.1, 0.0, 0.0)
OPEN_LOOP_TS_S = 0.01
OPEN_LOOP_HORIZON_S = 1.0


def add_arguments(parser):
    parser.add_argument("--config", help="bike configuration TOML (default: the thesis prototype)")
    parser.add_argument("--json", action="store_true",
                        help="print as JSON (keys in docs/controllers.md; --riding: docs/riding.md)")
    parser.add_argument("--plot", nargs="?", const=DEFAULT_PLOT, metavar="PNG",
                        help="draw the continuous vs discrete (Euler, ZOH) open-loop response from [0.1, 0, "
                        "0] at Ts = 0.01 s (thesis Fig. 5.5); default file out/model_open_loop.png; with "
                        "--riding the eigenvalues against speed (the paper's Fig. 3), default "
                        "out/model_riding.png")
    parser.add_argument("--riding", action="store_true",
                        help="the riding bike: the linearized Whipple-Carvallo model from [geometry] "
                        "(reaction wheel locked, free steer), its eigenvalues against speed, weave and "
                        "capsize speeds, and the riding-lqr closed loop; --config may also be a "
                        "geometry-only file such as data/benchmark_bicycle.toml")
    speeds = parser.add_mutually_exclusive_group()
    speeds.add_argument("--speed", type=float, metavar="V", help="with --riding: one speed [m/s]")
    speeds.add_argument("--speeds", metavar="START:STOP:N",
                        help="with --riding: N speeds from START to STOP [m/s] (default 0:10:101)")


def open_loop_responses(A, ts_s=OPEN_LOOP_TS_S, horizon_s=OPEN_LOOP_HORIZON_S, x0=OPEN_LOOP_X0):
    """{label: (t, x)}: the exact continuous response and the Euler / ZOH discrete ones."""
    B = np.zeros((A.shape[0], 1))
    n = int(round(horizon_s / ts_s))
    x0 = np.array(x0, dtype=float)
    eigvals, eigvecs = np.linalg.eig(A)
    coeffs = np.linalg.solve(eigvecs, x0)
    t_fine = np.linspace(0.0, horizon_s, 20 * n + 1)
    continuous = np.real(np.array([eigvecs @ (np.exp(eigvals * t) * coeffs) for t in t_fine]))
    out = {"continuous": (t_fine, continuous)}
    for label, (Ad, _) in (("Euler (eq. 4.8)", discretize_euler(A, B, ts_s)),
                           ("ZOH", discretize_zoh(A, B, ts_s))):
        xs = [x0]
        for _ in range(n):
            xs.append(Ad @ xs[-1])
        out[label] = (np.arange(n + 1) * ts_s, np.array(xs))
    return out


def describe(params):
    c = PlantConstants(params)
    stall = PlantConstants(params.replace(motor__torque_constant_from="stall_torque"))  # the other choice's k
    A, B = linear_model(c, 3)
    eig = np.linalg.eigvals(A)
    order = np.argsort(-eig.real)
    eig = eig[order]
    obsv = observability_by_sensor_set(A)
    thesis_A, thesis_B = linear_model(PlantConstants(params, as_in_thesis=True), 3)
    gains = design_gains(params)
    resp = open_loop_responses(A)
    euler, zoh = resp["Euler (eq. 4.8)"][1], resp["ZOH"][1]
    models = {}
    for n in (2, 3, 4):
        An, Bn = linear_model(c, n)
        models["%dstate" % n] = {"A": An.tolist(), "B": Bn.ravel().tolist(),
                                 "eigenvalues": sorted(np.linalg.eigvals(An).real.tolist(), reverse=True),
                                 "controllability_rank": controllability_rank(An, Bn)}
    return {
        "config": params.source,
        "parameters": {"bike": params.bike.as_dict(), "motor": params.motor.as_dict()},
        "derived": {
            "inertia_total_kg_m2": c.inertia_total_kg_m2,
            "lean_inertia_kg_m2": c.lean_inertia_kg_m2,
            "gravity_torque_n_m": c.gravity_torque_n_m,
            "resistance_ohm": c.resistance_ohm,
            "k_e_v_s": c.k_e_v_s,
            "k_t_n_m_a": c.k_t_n_m_a,
            "stall_torque_from_k_n_m": c.stall_torque_from_k_n_m,
            "stall_torque_datasheet_n_m": c.stall_torque_datasheet_n_m,
            "torque_constant_from": params.motor.torque_constant_from,
            "free_run_speed_rpm": c.free_run_speed_rad_s / RPM_TO_RAD_S,
            "free_run_speed_datasheet_rpm": c.free_run_speed_datasheet_rad_s / RPM_TO_RAD_S,
            "stall_torque_k_n_m_a": stall.k_t_n_m_a,
            "stall_torque_free_run_speed_rpm": stall.free_run_speed_rad_s / RPM_TO_RAD_S,
        },
        "inertia_checks": inertia_checks(params),
        "letters": c.letters(),
        "A": A.tolist(),
        "B": B.ravel().tolist(),
        "thesis_eq_5_25": {"A": thesis_A.tolist(), "B": thesis_B.ravel().tolist(),
                           "note": "the thesis's form: It (with the wheel's spin inertia) in the lean "
                           "equation"},
        "eigenvalues": eig.real.tolist(),
        "eigenvalues_imag": eig.imag.tolist(),
        "controllability_rank": controllability_rank(A, B),
        "controllable": controllability_rank(A, B) == 3,
        "observability_rank": obsv,
        "observable": {name: rank == 3 for name, rank in obsv.items()},
        "K_lqr": gains["lqr"],
        "K_lqr_discrete": gains["lqr_discrete"],
        "K_lqr_fast_discrete": gains["lqr_fast_discrete"],
        "lqr_q": gains["q_diag"], "lqr_r": gains["r"], "fast_lqr_q": gains["fast_q_diag"],
        "sample_time_s": gains["sample_time_s"],
        "euler_vs_zoh_max_lean_diff_rad": float(np.max(np.abs(euler[:, 0] - zoh[:, 0]))),
        "models": models,
    }


def _row(values, fmt="%11.5g"):
    return "[" + " ".join(fmt % v for v in values) + " ]"


def format_text(d):
    dv, L = d["derived"], d["letters"]
    diff_rad = d["euler_vs_zoh_max_lean_diff_rad"]
    lines = ["sbmb model (%s)" % d["config"], "parameters:"]
    for section, values in d["parameters"].items():
        lines.append("  [%s] " % section + ", ".join("%s = %s" % kv for kv in values.items()))
    lines += [
        "derived:",
        "  It = %.6g kg m^2 (wheel locked), lean inertia J = It - I2 = %.6g kg m^2, M g l = %.6g N m, R = "
        "%.4g ohm, k_e = %.6g V s, k_t = %.6g N m/A (%s)"
        % (dv["inertia_total_kg_m2"], dv["lean_inertia_kg_m2"], dv["gravity_torque_n_m"],
           dv["resistance_ohm"], dv["k_e_v_s"], dv["k_t_n_m_a"], dv["torque_constant_from"]),
        "  stall torque: back-EMF k x I_stall = %.4g N m, datasheet %.4g N m (they disagree; parameter "
        "estimation settles it); k_t = k_e: free run at the nominal voltage %.5g rpm with this k (datasheet "
        "%.5g rpm; the stall torque's k = %.4g gives %.4g rpm)"
        % (dv["stall_torque_from_k_n_m"], dv["stall_torque_datasheet_n_m"], dv["free_run_speed_rpm"],
           dv["free_run_speed_datasheet_rpm"], dv["stall_torque_k_n_m_a"],
           dv["stall_torque_free_run_speed_rpm"]),
        "  a..f (eq. 5.24 with J): " + ", ".join("%s = %.6g" % (k, L[k]) for k in "abcdef"),
        "linear 3-state model, x = (lean, lean rate, wheel speed), u = voltage; beside it eq. 5.25 as the "
        "thesis",
        "prints it (It in the lean equation, which breaks the angular-momentum balance when the motor "
        "pushes):",
    ]
    thesis = d["thesis_eq_5_25"]
    for i, row in enumerate(d["A"]):
        lines.append("  A %s   B [%11.5g ]    thesis A %s   B [%11.5g ]"
                     % (_row(row), d["B"][i], _row(thesis["A"][i], "%9.4g"), thesis["B"][i]))
    lines += [
        "  eigenvalues: " + ", ".join("%.5g" % e for e in d["eigenvalues"]),
        "  controllability rank %d of 3 (%s)"
        % (d["controllability_rank"], "controllable" if d["controllable"] else "NOT controllable"),
        "  observability rank: " + ", ".join("%s %d" % kv for kv in d["observability_rank"].items()),
        "LQR, u = -K x (Q = diag%s, R = %g):" % (tuple(d["lqr_q"]), d["lqr_r"]),
        "  continuous            K = %s" % _row(d["K_lqr"], "%.5g"),
        "  discrete (ZOH, %.3g s) K = %s" % (d["sample_time_s"], _row(d["K_lqr_discrete"], "%.5g")),
        "  lqr-fast, Q = diag%s: discrete K = %s"
        % (tuple(d["fast_lqr_q"]), _row(d["K_lqr_fast_discrete"], "%.5g")),
        "discretization: forward Euler vs ZOH from a lean of 0.1 rad (%.2f deg) at rest, open loop, over 1 "
        "s: lean differs by up to %.3g rad = %.0f deg in the linear model, which falls past any real lean: a "
        "check of the discretization, not a lean the bike reaches (ZOH is exact)"
        % (math.degrees(0.1), diff_rad, math.degrees(diff_rad)),
    ]
    for name, m in d["models"].items():
        lines.append("  %s model: eigenvalues %s, controllability rank %d"
                     % (name, ", ".join("%.4g" % e for e in m["eigenvalues"]), m["controllability_rank"]))
    return "\n".join(lines)


def run(args):
    if args.riding:
        return run_riding(args)
    if args.speed is not None or args.speeds is not None:
        raise UserError("--speed and --speeds go with --riding")
    params = load_params(args.config)
    d = describe(params)
    d["warnings"] = inertia_warnings(params) + consistency_warnings(params)
    for line in d["warnings"]:
        logging.getLogger(__name__).warning(line)
    plot = "out/model_open_loop.png" if args.plot == DEFAULT_PLOT else args.plot
    if plot:
        from sbmb.plots import plot_open_loop

        plot_open_loop(None, open_loop_responses(np.array(d["A"])), plot)
        d["plot"] = plot
    print(json.dumps(d, indent=2) if args.json else format_text(d) + ("\n  plot: %s" % plot if plot else ""))
    return 0


def run_riding(args):
    if args.speed is not None:
        if not np.isfinite(args.speed) or args.speed < 0:
            raise UserError("--speed %r: expected a speed >= 0 [m/s]" % args.speed)
        speeds = np.array([args.speed])
    else:
        speeds = parse_speeds(args.speeds or DEFAULT_SPEEDS)
    d = describe_riding(args.config, speeds)
    plot = "out/model_riding.png" if args.plot == DEFAULT_PLOT else args.plot
    if plot:
        plot_eigenvalues(d, plot)
        d["plot"] = plot
    print(json.dumps(d, indent=2) if args.json else format_riding_text(d)
          + ("\nplot: %s" % plot if plot else ""))
    return 0
