"""`sbmb bench control`: every controller's recovery envelope, settling and steady lean, beside the
physical limit of the same bike and the thesis's own figures; then a heavier bike with the datasheet
torque, which gets its own limit and gains."""

from sbmb.control.controllers import CONTROLLERS
from sbmb.control.gain_design import gains_for
from sbmb.params import load_params
from sbmb.sim.envelope import holds, max_recoverable_lean_deg
from sbmb.sim.limits import dynamic_limit_deg, static_limit_deg
from sbmb.sim.scenario import Scenario, simulate


THESIS_PID_RANGE_DEG = 5.0  # thesis 5.3.4: "the potential of the prototype to control is around 5 deg"


def add_arguments(parser):
    parser.add_argument("--config", help="bike configuration TOML (default: the thesis prototype)")
    parser.add_argument("--hold", type=float, default=60.0, metavar="S",
                        help="hold time after recovery [s] (default 60)")
    parser.add_argument("--tolerance", type=float, default=0.002, metavar="DEG",
                        help="bisection tolerance [deg]")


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


def run(args):
    params = load_params(args.config)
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
