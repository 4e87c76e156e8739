"""`sbmb pico sim`: Pico-in-the-loop. A bundle (sbmb.pico.bundle, the same as `sbmb pico bundle` makes,
with the simulated test stand's arm request) boots on the shipped MicroPython firmware in the emulated
RP2040 (rp2040js) and balances the simulated bike through its pins (sbmb.sim.pico_sim), the loop at the
board file's `[loop] rate_hz` (or --rate-hz). From the default 3 deg lean with `sbmb sim`'s default push
(when the run lasts past it).

--json keys: recovered, max_abs_lean_deg (true lean after the release), simulated_s, step_us (mean,
p99, max: each period's step as the Pico's ticks_us measure it), heap_free_min_bytes, firmware (the
board's sys.implementation machine and version). The text summary adds the parts (IMU read, estimator,
controller, PWM writes), the allocation per step, the heap free after start and the fault.
"""

import json
import os
import tempfile

from sbmb.commands.arguments import lean_degrees, positive_seconds
from sbmb.commands.pico_bundle import add_bundle_arguments
from sbmb.errors import UserError

DEFAULT_DURATION_S = 5.0
ARM_PERIODS = 3  # the Pico's arm answer comes 1-2 periods after the calibration's time
JSON_KEYS = ("recovered", "max_abs_lean_deg", "simulated_s", "step_us", "heap_free_min_bytes", "firmware")


def add_arguments(parser):
    parser.add_argument("--duration", type=positive_seconds, default=DEFAULT_DURATION_S, metavar="S",
                        help="simulated time after the release [s], at least (default %g)"
                        % DEFAULT_DURATION_S)
    parser.add_argument("--lean", type=lean_degrees, default=3.0, metavar="DEG",
                        help="initial lean [deg] (default 3)")
    parser.add_argument("--json", action="store_true", help="print the figures as JSON")
    parser.add_argument("--firmware", metavar="BIN",
                        help="MicroPython RPI_PICO flash image (default: the shipped "
                        "v1.28.0, firmware/pico)")
    parser.add_argument("--seed", type=int, default=0, metavar="N",
                        help="random seed of the sensor noise (default 0)")
    parser.add_argument("--parts", action="store_true",
                        help="time the step's parts too (IMU read, estimator, "
                        "supervisor, controller, PWM writes, ride; the probes cost time and heap)")
    add_bundle_arguments(parser)


def run(args):
    from sbmb.pico.bundle import write_bundle
    from sbmb.pico.rate import prepare
    from sbmb.sim.pico_sim import DEFAULTS, PicoSim, standing_rc_keys

    if args.firmware and not os.path.isfile(args.firmware):
        raise UserError("--firmware %s: no such file" % args.firmware)
    prepared = prepare(args.config, args.gains, args.board, args.rate_hz)
    params = prepared.params
    with tempfile.TemporaryDirectory(prefix="sbmb-pico-bundle-") as folder:
        # the Pico runs a number of periods and the bike is let go when it answers its arm: the periods
        # to the answer are added so the run after the release lasts at least S
        write_bundle(folder, args.controller, args.filter,
                     duration_s=args.duration + ARM_PERIODS / params.loop.rate_hz,
                     run_extra={"test_stand_arm_s": 0.0, "profile": args.parts}, prepared=prepared)
        pico = PicoSim(params, folder, args.firmware, args.lean, args.seed, prepared.sections,
                       standing_rc_keys(params.loop.calibration_s + args.duration + 1.0))
        try:
            push = DEFAULTS["push_n_m"] if DEFAULTS["push_at_s"] < args.duration else 0.0
            pico.run(push_at_s=DEFAULTS["push_at_s"], push_n_m=push)
            m = pico.metrics()
        finally:
            pico.close()
    if m["error"]:
        raise UserError("the Pico stopped with an error: %s (at %s)" % ("; ".join(m["error"]),
                                                                       " < ".join(reversed(m["traceback"]))))
    if args.json:
        print(json.dumps(dict((k, m[k]) for k in JSON_KEYS), indent=2))
    else:
        print(format_summary(args, m, params.loop.rate_hz))
    return 0 if m["recovered"] else 1


def format_summary(args, m, rate_hz):
    s, parts = m["step_us"] or {}, m["step_parts_us"] or {}
    lines = ["sbmb pico sim: %s on %s, %s / %s at %g Hz, lean %.1f deg, %.1f s" % (
        "recovered" if m["recovered"] else "NOT recovered", m["firmware"], args.controller, args.filter,
        rate_hz, args.lean, m["simulated_s"]),
             "  max |lean|   %.2f deg, final %.2f deg"
             % (m["max_abs_lean_deg"] or 0.0, m["final_lean_deg"] or 0.0),
             "  step         mean %.0f us, p99 %d us, max %d us (the Pico's ticks_us)" % (
            s.get("mean", 0), s.get("p99", 0), s.get("max", 0))]
    for name in ("imu", "estimator", "supervisor", "controller", "pwm", "ride"):
        p = parts.get(name)
        if p:
            lines.append("    %-10s mean %.0f us, p99 %d us" % (name, p["mean"], p["p99"]))
    g = m.get("gc_us") or {}
    lines.append("  collection   mean %.0f us, p99 %d us after each step, in the period's slack" % (
        g.get("mean", 0), g.get("p99", 0)))
    lines += ["  allocation   %s bytes per step (%s steps with a collection)" % (
        "%.0f" % m["alloc_bytes_per_step"] if m["alloc_bytes_per_step"] is not None else "-",
        m["steps_with_gc"]),
              "  heap free    %s bytes after start, %s at least"
              % (m["heap_free_after_start_bytes"], m["heap_free_min_bytes"]),
              "  boot         %.2f s to the loop's start; state %s %s"
              % (m["boot_s"] or 0.0, m["state"], m["fault_code"] or "")]
    return "\n".join(lines)
