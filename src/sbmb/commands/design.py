"""`sbmb design`: every controller's gains for a bike configuration, designed offline (python-control)
and written as the gains file `sbmb run --gains` loads."""

import json

from sbmb.commands.arguments import add_rate, at_rate
from sbmb.control.gain_design import design_gains
from sbmb.control.gains import save_gains
from sbmb.params import load_params


def add_arguments(parser):
    parser.add_argument("--config", help="bike configuration TOML (default: the thesis prototype)")
    parser.add_argument("--out", default="gains.json", metavar="JSON",
                        help="gains file to write (default gains.json)")
    add_rate(parser, "the rate the gains are designed for (a Pico's board file runs 20 Hz)")
    parser.add_argument("--json", action="store_true", help="also print the gains file's content")


def run(args):
    params = at_rate(load_params(args.config), args.rate_hz)
    gains = design_gains(params)
    save_gains(args.out, gains)
    if args.json:
        print(json.dumps(gains, indent=2))
        return 0
    print("sbmb design: gains for %s -> %s" % (params.source, args.out))
    for key, value in gains.items():
        if isinstance(value, list) and value and all(isinstance(v, float) for v in value):
            print("  %-20s %s" % (key, ", ".join("%.6g" % v for v in value)))
    print("  designed for %d configuration values; `sbmb run` refuses these gains for any other"
          % len(gains["model"]))
    return 0
