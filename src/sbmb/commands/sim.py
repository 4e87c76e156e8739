"""`sbmb sim`: the simulated bike balances; prints a summary, writes a CSV log and a PNG plot."""

import json
import os

from sbmb.commands.arguments import lean_degrees, positive_seconds, push_torque, time_seconds
from sbmb.control.controllers import CONTROLLERS
from sbmb.control.gains import save_gains
from sbmb.fusion.registry import ESTIMATORS
from sbmb.errors import UserError
from sbmb.logs.meta import meta_path
from sbmb.params import load_params
from sbmb.sim.scenario import DEFAULT_PUSH_AT_S, DEFAULT_PUSH_N_M, SETTLE_BAND_DEG, Scenario, simulate



def add_arguments(parser):
    parser.add_argument("--config", help="bike configuration TOML: what the controller and estimator believe "
                                         "(default: the thesis prototype)")
    parser.add_argument("--plant-config", metavar="TRUE.toml",
                        help="the simulated bike itself (motor, friction, H-bridge, battery, timing) when it "
                        "differs from --config (default: --config)")
    parser.add_argument("--controller", default="lqr-fast", choices=CONTROLLERS,
                        help="controller (default: lqr-fast, the best IMU-only one)")
    parser.add_argument("--filter", default="kalman2", choices=sorted(ESTIMATORS),
                        help="estimator feeding the controller (default: kalman2)")
    parser.add_argument("--lean", type=lean_degrees, default=3.0, metavar="DEG",
                        help="initial lean [deg] (default 3)")
    parser.add_argument("--duration", type=positive_seconds, default=20.0, metavar="S",
                        help="simulated time after release [s] (default 20)")
    parser.add_argument("--seed", type=int, default=0, metavar="N",
                        help="random seed of the sensor noise (default 0)")
    parser.add_argument("--push-at", type=time_seconds, metavar="S",
                        help="time of the push [s] (default %g, or no push when the run ends before)"
                        % DEFAULT_PUSH_AT_S)
    parser.add_argument("--push", type=push_torque, default=DEFAULT_PUSH_N_M, metavar="NM",
                        help="push torque on the frame [N m] for 0.05 s, 0 for none (default %g: a kick of "
                        "0.25 rad/s, two thirds of what the shipped bike survives)" % DEFAULT_PUSH_N_M)
    parser.add_argument("--ideal-sensors", action="store_true",
                        help="a perfect IMU (no noise, bias or misalignment)")
    parser.add_argument("--imu", default="model", choices=("model", "emulated"),
                        help="emulated: read the IMU through the real MPU-9250 driver over the emulated chip")
    parser.add_argument("--out", default="out", metavar="DIR",
                        help="output folder for sim.csv, sim.meta.json, sim.png, gains.json (default out)")
    parser.add_argument("--mcap", action="store_true",
                        help="also write DIR/sim.mcap (the same rows, for Foxglove)")
    parser.add_argument("--imu-log", metavar="CSV",
                        help="also write the raw IMU (t, gyr_*, acc_*, mag_*, speed) "
                        "for sbmb fuse and sbmb calibrate --from")
    parser.add_argument("--no-plot", action="store_true", help="skip the PNG plot")
    parser.add_argument("--json", action="store_true",
                        help="print the summary as JSON (keys in docs/simulation.md)")


def run(args):
    push_at = DEFAULT_PUSH_AT_S if args.push_at is None else args.push_at
    push = args.push
    if push and not 0.0 <= push_at < args.duration:
        if args.push_at is not None:
            raise UserError("--push-at %g s is outside the run (0 to --duration %g s); move it, or --push 0 "
                            "for none" % (args.push_at, args.duration))
        push = 0.0  # a run shorter than the default push time: no push
    params = load_params(args.config)
    scenario = Scenario(
        controller=args.controller, estimator=args.filter, lean_deg=args.lean, duration_s=args.duration,
        seed=args.seed, push_at_s=push_at, push_torque_n_m=push, ideal_sensors=args.ideal_sensors,
        imu=args.imu,
    )
    os.makedirs(args.out, exist_ok=True)
    csv_path = os.path.join(args.out, "sim.csv")
    logs = [os.path.join(args.out, "sim.mcap")] if args.mcap else []
    truth = load_params(args.plant_config) if args.plant_config else None
    result = simulate(params, scenario, csv_path=csv_path, logs=logs, imu_log=args.imu_log,
                      plant_params=truth)
    save_gains(os.path.join(args.out, "gains.json"), result.gains)
    written = [csv_path, meta_path(csv_path)] + logs + ([args.imu_log] if args.imu_log else [])
    written.append(os.path.join(args.out, "gains.json"))
    if not args.no_plot:
        from sbmb.plots import plot_sim

        png = os.path.join(args.out, "sim.png")
        plot_sim(result, png)
        written.append(png)
    m = result.metrics
    if args.json:
        print(json.dumps(dict(m, files=written), indent=2))
    else:
        print(format_summary(params, scenario, m, written, truth))
    return 0 if m["recovered"] else 1


def _s(value, fmt, unit=""):
    return "never" if value is None else (fmt % value) + unit


def format_summary(params, scenario, m, written, truth=None):
    loop = m["loop"]
    push = "no push" if not scenario.push_torque_n_m else "push %.3g N m x %.2f s at %.1f s" % (
        scenario.push_torque_n_m, scenario.push_duration_s, scenario.push_at_s)
    if scenario.push_torque_n_m and scenario.push_at_s is not None and scenario.push_at_s > m["simulated_s"]:
        push += " (not reached: the run stopped at %.2f s)" % m["simulated_s"]
    lines = [
        "sbmb sim: %s controller, %s estimator, lean %.2f deg, %s, %.1f s, seed %d (%s)"
        % (scenario.controller, scenario.estimator, scenario.lean_deg, push, scenario.duration_s,
           scenario.seed,
           params.source if truth is None else "%s; simulated bike %s" % (params.source, truth.source)),
        "  recovered        %s" % ("yes" if m["recovered"] else "NO"),
        "  max |lean|       %.2f deg" % m["max_abs_lean_deg"],
        "  settling time    %s (to within +-%.1f deg)"
        % (_s(m["settling_time_s"], "%.2f", " s"), SETTLE_BAND_DEG),
    ]
    if "push_settling_time_s" in m:
        lines.append("  after the push   %s" % _s(m["push_settling_time_s"], "%.2f", " s"))
    lines += [
        "  steady lean      %s" % ("none: it stopped at %.2f s" % m["simulated_s"]
                                   if m["steady_lean_deg"] is None else "%+.3f deg" % m["steady_lean_deg"]),
        "  RMS voltage      %.2f V" % m["rms_voltage_v"],
        "  loop             %d steps at %.0f Hz, %d overruns, start lateness mean %.0f us, max %d us"
        % (loop["iterations"], params.loop.rate_hz, m["overruns"], loop["lateness_mean_us"],
           loop["lateness_max_us"]),
    ]
    if "hardware" in m:
        lines += _hardware_lines(m["hardware"])
    lines += [
        "  stopped          %s" % m["stop_reason"],
        "  wrote            %s" % ", ".join(written),
    ]
    return "\n".join(lines)


def _hardware_lines(hw):
    """What the simulated driver, supply and timing went through (sim.board.SimBoard.hardware_report)."""
    lines = []
    d, s, lat = hw["wheel_driver"], hw["supply"], hw["latency_ms"]
    if d["driver"] == "l293d":
        lines.append("  L293D            peak %.2f A (rated %.1f A peak, %.1f A continuous; above it %.2f "
                     "s), junction max %.0f C, %d thermal shutdowns"
                     % (d["peak_current_a"], d["peak_rating_a"], d["continuous_rating_a"], d["overload_s"],
                        d["max_junction_temp_c"], d["thermal_shutdowns"]))
    if s["supply"] == "battery":
        lines.append("  battery          %s, lowest %.2f V under load, %.1f mAh drawn, charge %.1f %%"
                     % (s["cells"], s["min_voltage_v"], s["charge_drawn_mah"], 100 * s["state_of_charge"]))
    if lat["mean"] is not None:
        lines.append("  latency          sample to PWM at the pins: mean %.2f ms, max %.2f ms"
                     % (lat["mean"], lat["max"]))
    return lines
