"""`sbmb envelope`: the largest lean from rest a controller recovers, beside the physical limit."""

import json
import logging

from sbmb.commands.arguments import add_jobs, add_rate, at_rate, positive_seconds
from sbmb.control.controllers import CONTROLLERS
from sbmb.fusion.registry import ESTIMATORS
from sbmb.params import load_params
from sbmb.sim.envelope import STEADY_LIMIT_DEG, envelope
from sbmb.sim.hardware import without_driver_model
from sbmb.sim.parallel import Usage


def add_arguments(parser):
    parser.add_argument("--config", help="bike configuration TOML: what the controller and estimator believe "
                                         "(default: the thesis prototype)")
    parser.add_argument("--plant-config", metavar="TRUE.toml",
                        help="the simulated bike itself when it differs from --config; the physical limits "
                        "are its own")
    parser.add_argument("--compare-ideal", action="store_true",
                        help="also the controller's envelope on the idealized twin (ideal driver and supply, "
                        "no time spent: the simulation before the hardware was modelled)")
    parser.add_argument("--no-driver-model", action="store_true",
                        help="the controller believes an ideal driver and a frictionless motor (the design "
                        "model without the L293D and friction); the simulated bike stays --plant-config or "
                        "--config")
    parser.add_argument("--controller", default="lqr-fast", choices=CONTROLLERS,
                        help="controller (default lqr-fast)")
    parser.add_argument("--filter", default="kalman2", choices=sorted(ESTIMATORS),
                        help="estimator (default kalman2)")
    parser.add_argument("--hold", type=positive_seconds, default=60.0, metavar="S",
                        help="the bike must stay up this long after release [s] (default 60)")
    parser.add_argument("--tolerance", type=float, default=0.002, metavar="DEG",
                        help="bisection tolerance [deg]")
    parser.add_argument("--seed", type=int, default=0, metavar="N", help="sensor-noise seed (default 0)")
    add_rate(parser, "with gains designed for it (what a slower board, e.g. the Pico, costs the bike)")
    parser.add_argument("--json", action="store_true", help="print as JSON (keys in docs/simulation.md)")
    add_jobs(parser)


def run(args):
    if not getattr(args, "verbose", 0):  # dozens of runs: their arming and falls only with -v
        logging.getLogger("sbmb.supervisor").setLevel(logging.ERROR)
    params = load_params(args.config)
    truth = load_params(args.plant_config) if args.plant_config else None
    params, truth = at_rate(params, args.rate_hz), at_rate(truth, args.rate_hz)
    if args.no_driver_model:
        truth, params = truth or params, without_driver_model(params)
    usage = Usage(args.jobs)
    e = envelope(params, args.controller, args.hold, args.tolerance, args.seed, args.filter,
                 plant_params=truth, compare_ideal=args.compare_ideal, jobs=args.jobs)
    usage.report("sbmb envelope")
    if args.json:
        print(json.dumps(e, indent=2))
        return 0
    settle = e["settling_time_from_5deg_s"]
    print("sbmb envelope: %s controller%s, %s estimator, hold %.0f s, |steady lean| <= %.1f deg (%s)"
          % (e["controller"], " without its driver model" if args.no_driver_model else "", e["estimator"],
             e["hold_s"], STEADY_LIMIT_DEG,
             params.source if truth is None else "%s; simulated bike %s" % (params.source, truth.source)))
    print("  ideal sensors      %.3f deg  (%.2f %% of the physical limit)"
          % (e["max_lean_deg"], 100 * e["ratio_to_physical_limit"]))
    print("  noisy sensors      %.3f deg  (%.2f %%)"
          % (e["max_lean_noisy_deg"], 100 * e["ratio_noisy_to_physical_limit"]))
    if "steady_lean_noisy_deg" in e:
        print("    steady lean after it: %+.3f deg" % e["steady_lean_noisy_deg"])
    if e["max_lean_deg"] == 0.0:
        why = ("the thesis PID has no wheel-speed feedback: its wheel spins up and it falls after some tens "
               "of seconds; `sbmb bench control` measures how long it survives" if e["controller"] == "pid"
               else
               "it keeps circling upright or falls; `sbmb sim --controller %s` shows which" % e["controller"])
        print("  %s does not hold even 0.1 deg for %.0f s with its lean steady within %.1f deg: it never "
              "settles (%s)" % (e["controller"], e["hold_s"], STEADY_LIMIT_DEG, why))
    print("  physical limit     %.3f deg  (full PWM until upright through the %s driver and the %s supply; "
          "static bound %.3f deg)"
          % (e["physical_limit_deg"], e["driver"], e["supply"], e["static_limit_deg"]))
    print("  idealized twin     %.3f deg  physical limit with an ideal driver and supply (%.0f %% of it here)"
          % (e["ideal_physical_limit_deg"], 100 * e["physical_limit_deg"] / e["ideal_physical_limit_deg"]))
    if "ideal_max_lean_noisy_deg" in e:
        print("    the controller there: %.3f deg (noisy sensors)" % e["ideal_max_lean_noisy_deg"])
    if "latency_ms" in e:
        print("  latency            sample to PWM at the pins: mean %.2f ms" % e["latency_ms"]["mean"])
    print("  settling from 5 deg to within 0.5 deg (noisy): %s"
          % ("never" if settle is None else "%.2f s" % settle))
    return 0
