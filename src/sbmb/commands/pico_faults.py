"""`sbmb pico faults`: the fault campaign's rows that make sense on a Pico, each on the emulated Pico of
`sbmb pico sim` (sbmb.sim.pico_faults): IMU off, stuck, garbage, a wrong WHO_AM_I, a loop stall (machine.WDT),
the RC link lost while riding, a gains file with NaN. One row per fault: the expected outcome, the
reaction the Pico reported, the deadline, the time from the injection to motor off at the emulated pins
(the drive's for the RC row), whether it was armed then, pass or fail. Exit code 0 when every row passed.
The loop runs at the board file's `[loop] rate_hz` (sbmb.pico.rate), `--rate-hz` at another rate.
"""

import json
import logging

from sbmb.commands.pico_bundle import add_bundle_arguments
from sbmb.errors import UserError


def add_arguments(parser):
    parser.add_argument("--only", nargs="+", metavar="NAME", help="only these rows (see --list)")
    parser.add_argument("--list", action="store_true",
                        help="list the rows and the campaign's rows not run on a Pico (and why), exit")
    parser.add_argument("--json", action="store_true", help="print the rows as JSON")
    parser.add_argument("--seed", type=int, default=0, metavar="N",
                        help="random seed of the sensor noise (default 0)")
    parser.add_argument("--firmware", metavar="BIN",
                        help="MicroPython RPI_PICO flash image (default: the shipped v1.28.0, firmware/pico)")
    add_bundle_arguments(parser)


def run(args):
    from sbmb.sim import pico_faults

    if args.list:
        for f in pico_faults.FAULTS:
            print("%-20s %s" % (f.name, f.expected))
        for name, reason in pico_faults.NOT_ON_PICO.items():
            print("%-20s not run: %s" % (name, reason))
        return 0
    for name in args.only or ():
        if name not in pico_faults.fault_names():
            raise UserError("--only %r: unknown (known: %s)" % (name, ", ".join(pico_faults.fault_names())))
    logging.getLogger("sbmb.supervisor").setLevel(logging.ERROR)
    from sbmb.pico.rate import prepare

    prepared = prepare(args.config, args.gains, args.board, args.rate_hz)
    params = prepared.params
    bundle = {"controller": args.controller, "estimator": args.filter}
    rows = pico_faults.campaign(prepared, args.only, args.seed, args.firmware, bundle)
    if args.json:
        print(json.dumps(rows, indent=2))
    else:
        print("sbmb pico faults: the emulated Pico, loop period %.0f ms; times in emulated seconds, motor "
              "off at the pins (* the drive's)" % (1e3 / params.loop.rate_hz))
        print(pico_faults.format_table(rows))
        print("%d of %d rows passed" % (sum(r["passed"] for r in rows), len(rows)))
    return 0 if all(r["passed"] for r in rows) else 1
