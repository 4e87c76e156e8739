"""`sbmb pico bundle --out DIR`: the folder a Pico needs (sbmb.pico.bundle); copy it with `sbmb pico
deploy` or `mpremote cp -r DIR/. :`."""

from sbmb.commands.arguments import add_rate
from sbmb.control.controllers import CONTROLLERS
from sbmb.fusion.registry import ESTIMATORS


def add_bundle_arguments(parser):
    parser.add_argument("--config", help="bike configuration TOML (default: the thesis prototype)")
    parser.add_argument("--board", default="pico", help="pico board name or board TOML path (default pico)")
    parser.add_argument("--controller", default="lqr-fast", choices=CONTROLLERS,
                        help="controller (default lqr-fast)")
    parser.add_argument("--filter", default="kalman2", choices=sorted(ESTIMATORS),
                        help="estimator (default kalman2)")
    add_rate(parser, "with gains designed for it", default="the board file's [loop] rate_hz, 20 Hz on "
             "the pico board: what the chip holds")
    parser.add_argument("--gains", metavar="JSON",
                        help="gains file from `sbmb design` (default: designed here for the configuration "
                        "at the loop's rate; refused when designed for another rate or model)")


def add_arguments(parser):
    parser.add_argument("--out", required=True, metavar="DIR", help="the folder to write (made if missing)")
    add_bundle_arguments(parser)
    parser.add_argument("--calibration", metavar="JSON",
                        help="IMU calibration file (sbmb calibrate) for the Pico's IMU")


def run(args):
    from sbmb.pico.bundle import write_bundle

    from sbmb.pico.rate import prepare

    prepared = prepare(args.config, args.gains, args.board, args.rate_hz)
    size = write_bundle(args.out, args.controller, args.filter, calibration=args.calibration,
                        prepared=prepared)
    print("sbmb pico bundle: %s: %d files (%d modules as .mpy), %d bytes, loop at %g Hz; copy it with sbmb "
          "pico deploy --port PORT" % (args.out, size["files"], size["modules"], size["bytes"],
                                       prepared.rate_hz))
    return 0
