"""`sbmb bench control`: every controller's recovery envelope, settling and steady lean, beside the
physical limit of the same bike and the thesis's own figures; then a heavier bike with the datasheet
torque, which gets its own limit and gains.

`--bikes`: instead, each controller's noisy envelope on the simulated bikes from the thesis model to
the shipped one (sbmb.sim.hardware: the thesis model, the idealized twin, with the shipped timing, with
the L293D and battery, shipped), each controller believing the bike it runs on, as `sbmb envelope
--config` each bike; the PID, which never settles, as the largest lean it survives 10 s from. `--json`
prints those figures as JSON on stdout (the table goes to stderr).
"""

import logging

from sbmb.commands.arguments import add_jobs
from sbmb.control.controllers import CONTROLLERS
from sbmb.control.gain_design import gains_for
from sbmb.errors import UserError
from sbmb.params import load_params
from sbmb.sim.envelope import holds, max_recoverable_lean_deg
from sbmb.sim.hardware import ideal_actuator, ideal_hardware, ideal_timing, thesis_model
from sbmb.sim.parallel import run_calls
from sbmb.sim.limits import dynamic_limit_deg, static_limit_deg
from sbmb.sim.scenario import Scenario, simulate
from benchmarks.output import tables_or_json


THESIS_PID_RANGE_DEG = 5.0  # thesis 5.3.4: "the potential of the prototype to control is around 5 deg"
BIKE_CONTROLLERS = ("lqr-fast", "lqr-encoder", "lqr", "pid")
PID_SURVIVE_S = 10.0
# (key, label, the simulated bike made from the configured one)
BIKES = (
    ("thesis", "thesis model: 3-state plant, ideal driver and supply, no time spent", thesis_model),
    ("idealized", "idealized twin: the 4-state plant, ideal driver and supply, no time spent",
     ideal_hardware),
    ("timing", "idealized twin with the configured timing", ideal_actuator),
    ("driver", "with the L293D and the battery, no time spent", ideal_timing),
    ("configured", "the configured bike: L293D, battery, timing", lambda params: params),
)


def add_arguments(parser):
    parser.add_argument("--config", help="bike configuration TOML (default: the thesis prototype)")
    parser.add_argument("--hold", type=float, default=60.0, metavar="S",
                        help="hold time after recovery [s] (default 60)")
    parser.add_argument("--tolerance", type=float, default=0.002, metavar="DEG",
                        help="bisection tolerance [deg]")
    parser.add_argument("--bikes", action="store_true", help="each controller's noisy envelope on the "
                        "simulated bikes from the thesis model to the configured one")
    parser.add_argument("--json", action="store_true", help="with --bikes: the figures as JSON on stdout "
                        "(the table goes to stderr)")
    add_jobs(parser)


def _fmt(v, f="%.3f"):
    return "-" if v is None else f % v


def _row(params, gains, name, hold_s, tol):
    ideal = max_recoverable_lean_deg(params, name, hold_s, True, tol, gains=gains)
    noisy = max_recoverable_lean_deg(params, name, hold_s, False, tol, gains=gains)
    steady = holds(params, name, noisy, hold_s, False, gains=gains)[1]["steady_lean_deg"] if noisy else None
    five = holds(params, name, 5.0, 10.0, False, gains=gains)[1]
    survives = max_recoverable_lean_deg(params, name, 10.0, False, tol, gains=gains, criterion="survive")
    return ideal, noisy, steady, five["settling_time_s"], five["rms_voltage_v"], survives


def _time_to_fall(params, gains, name):
    m = simulate(params, Scenario(controller=name, lean_deg=3.0, duration_s=120.0, push_torque_n_m=0.0),
                 gains=gains).metrics
    return m["simulated_s"] if m["stop_reason"].startswith("fell") else None


def _table(params, hold_s, tol, controllers):
    gains = gains_for(params)
    limit = dynamic_limit_deg(params)
    print("physical limit %.3f deg (full voltage until upright), static bound %.3f deg"
          % (limit, static_limit_deg(params)))
    print("gains (discrete, u = -K x): lqr %s, lqr-fast %s"
          % (["%.4g" % k for k in gains["lqr_discrete"]], ["%.4g" % k for k in gains["lqr_fast_discrete"]]))
    head = ("controller", "ideal [deg]", "/limit", "noisy [deg]", "/limit", "steady [deg]", "5deg settle [s]",
            "5deg RMS [V]", "up 10 s [deg]", "falls after [s]")
    print("%-12s %11s %7s %11s %7s %12s %15s %12s %14s %15s" % head)
    for name in controllers:
        ideal, noisy, steady, settle, rms, short = _row(params, gains, name, hold_s, tol)
        fall = _time_to_fall(params, gains, name)
        print("%-12s %11.3f %7.4f %11.3f %7.4f %12s %15s %12.2f %14.3f %15s"
              % (name, ideal, ideal / limit, noisy, noisy / limit, _fmt(steady, "%+.3f"),
                 _fmt(settle, "%.2f"), rms,
                 short, _fmt(fall, "%.1f") if fall is not None else "never (120 s)"))


def _sample_to_actuation_ms(bike):
    """The mean sample-to-actuation latency of a short run of lqr-fast from 1 deg (None: not measured)."""
    m = holds(bike, "lqr-fast", 1.0, 2.0, False, plant_params=bike)[1]
    latency = (m.get("hardware") or {}).get("latency_ms")
    return latency.get("mean") if isinstance(latency, dict) else None


def bikes_table(params, hold_s, tol, jobs=None):
    """Prints and returns {"hold_s", "tolerance_deg", "controllers", "bikes": [{key, label,
    physical_limit_deg, latency_ms, envelope_deg: {controller: deg}, of_limit: {...}}]}."""
    calls, rows = [], []
    for key, label, make in BIKES:
        bike = make(params)
        gains = gains_for(bike)
        rows.append((key, label, bike))
        for name in BIKE_CONTROLLERS:
            if name == "pid":
                calls.append((max_recoverable_lean_deg, (bike, name, PID_SURVIVE_S, False, tol),
                              {"gains": gains, "criterion": "survive", "plant_params": bike}))
            else:
                calls.append((max_recoverable_lean_deg, (bike, name, hold_s, False, tol),
                              {"gains": gains, "plant_params": bike}))
        calls.append((_sample_to_actuation_ms, (bike,), {}))
    done = iter(run_calls(calls, jobs))
    print("envelope [deg], noisy sensors, hold %.0f s, tolerance %.3f deg (pid: survives %.0f s); each "
          "controller believes the bike it runs on (%s)" % (hold_s, tol, PID_SURVIVE_S, params.source))
    print("%-72s %8s %s %9s" % ("simulated bike", "limit", " ".join("%11s" % c for c in BIKE_CONTROLLERS),
                                "latency"))
    out = {"config": params.source, "hold_s": hold_s, "tolerance_deg": tol, "pid_survive_s": PID_SURVIVE_S,
           "controllers": list(BIKE_CONTROLLERS), "bikes": []}
    for key, label, bike in rows:
        envelopes = {name: next(done) for name in BIKE_CONTROLLERS}
        latency = next(done)
        limit = dynamic_limit_deg(bike)
        print("%-72s %8.3f %s %9s"
              % (label, limit, " ".join("%11.3f" % envelopes[c] for c in BIKE_CONTROLLERS),
                 _fmt(latency, "%.2f ms")))
        out["bikes"].append({"key": key, "label": label, "physical_limit_deg": limit, "latency_ms": latency,
                             "envelope_deg": envelopes,
                             "of_limit": {c: e / limit for c, e in envelopes.items()}})
    idealized = out["bikes"][1]["physical_limit_deg"]
    for bike in out["bikes"]:
        bike["limit_of_idealized"] = bike["physical_limit_deg"] / idealized
    return out


def run(args):
    if getattr(args, "json", False) and not getattr(args, "bikes", False):
        raise UserError("bench control: --json needs --bikes")
    params = load_params(args.config)
    if getattr(args, "bikes", False):
        if not getattr(args, "verbose", 0):  # a hundred runs: their arming and falls only with -v
            logging.getLogger("sbmb.supervisor").setLevel(logging.ERROR)
        return tables_or_json(args, bikes_table, params, args.hold, args.tolerance,
                              getattr(args, "jobs", None))
    print("sbmb bench control: hold %.0f s after release, |steady lean| <= 0.3 deg, sensor noise and the "
          "config's gyro bias %s deg/s (calibrated at start) for 'noisy' (%s)"
          % (args.hold, list(params.sensor_model.gyro_bias_dps), params.source))
    _table(params, args.hold, args.tolerance,
           [c for c in CONTROLLERS if c != "lqr-encoder"] + ["lqr-encoder"])
    print("thesis: the PID prototype controlled about +-%.0f deg (section 5.3.4); targets: best IMU-only >= "
          "7.20 deg noisy, settles from 5 deg within 1.3 s, |steady lean| <= 0.3 deg" % THESIS_PID_RANGE_DEG)
    other = params.replace(bike__m2_kg=2 * params.bike.m2_kg, bike__i2_kg_m2=2 * params.bike.i2_kg_m2,
                           motor__torque_constant_from="stall_torque")
    print("\na different bike: wheel mass and inertia doubled, torque constant from the datasheet stall "
          "torque")
    _table(other, args.hold, args.tolerance, ["lqr-fast"])
    return 0
