"""The single `sbmb` entry point (also `python -m sbmb`).

Sub-commands are modules under `sbmb.commands`, imported only when used (sbmb.commands.loader).
"""

import argparse
import logging
import os
import signal
import sys

from sbmb import __version__, compiled
from sbmb.commands.loader import LoadError, add_parsers
from sbmb.errors import SensorFault, UserError

COMMANDS = {
    "run": ("sbmb.commands.run",
            "balance on a board (pi, sim, bridge): loop, supervisor, Bluetooth drive, telemetry"),
    "bringup": ("sbmb.commands.bringup", "guided first power-up: chips, IMU mounting, motors, servo, RC "
                "link, calibration, first arm, identify"),
    "probe": ("sbmb.commands.probe",
              "check the Pi board's devices (IMU, magnetometer, serial port; motors only with --motors)"),
    "sim": ("sbmb.commands.sim",
            "simulate the bike: start leaning, get pushed, balance; summary, CSV log and PNG plot"),
    "ride": ("sbmb.commands.ride",
             "simulate a ride through the RC app's commands: drive, steer and turn while balancing"),
    "model": ("sbmb.commands.model",
              "print the plant model: parameters, a..f, A, B, eigenvalues, ctrb/obsv ranks, LQR gains"),
    "envelope": ("sbmb.commands.envelope", "largest lean from rest the controller recovers (ideal and noisy "
                 "sensors) vs the physical limit"),
    "design": ("sbmb.commands.design",
               "design every controller's gains offline for a bike configuration and write the gains file"),
    "identify": ("sbmb.commands.identify",
                 "identify the bike's model from experiments it runs, and design gains for it"),
    "faults": ("sbmb.commands.faults",
               "fault-injection campaign: each fault, the reaction, time to motor off, latching"),
    "plot": ("sbmb.commands.plot",
             "plot a run's log (simulated or real): lean, target, PWM, voltage, wheel speed, faults"),
    "replay": ("sbmb.commands.replay", "re-run the estimator and controller on a recorded log (what would "
               "these settings have done?)"),
    "bench": ("sbmb.commands.bench", "run a benchmark and print our figures beside the peers' (as ratios)"),
    "calibrate": ("sbmb.commands.calibrate", "calibrate the gyro bias, the accelerometer (B, M) or the "
                  "magnetometer (A, b) and save the result"),
    "pico": ("sbmb.commands.pico", "the controller on a Raspberry Pi Pico: bundle, deploy, console"),
    "fuse": ("sbmb.commands.fuse",
             "run an orientation estimator over a recorded IMU log (CSV) or a BROAD .mat trial"),
}


# Commands that may run on the compiled build (sbmb.compiled): the offline ones, never the bike's.
OFFLINE = ("sim", "ride", "envelope", "design", "identify", "faults", "bench", "replay", "model", "fuse",
           "plot")


def build_parser(argv=()):
    """The parser; only the module of the command argv names is imported."""
    parser = argparse.ArgumentParser(
        prog="sbmb",
        description="Self-balancing reaction-wheel bicycle: simulate, design, calibrate, run.",
    )
    parser.add_argument("--version", action="version", version="sbmb " + __version__)
    parser.add_argument("-v", "--verbose", action="count", default=0,
                        help="more log output: -v info (each state change, arm, fault), -vv debug")
    parser.add_argument("-q", "--quiet", action="count", default=0, help="less log output: errors only")
    parser.add_argument("--compiled", action="store_true",
                        help="offline commands run the compiled build of the hot modules "
                        "(tools/build_fast.py; a module whose .py changed since runs as Python); also "
                        "SBMB_COMPILED=1")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    add_parsers(sub, COMMANDS, list(argv), "_run", "sbmb")
    return parser


def log_level(verbose, quiet):
    """WARNING by default (a command's own output stays readable); each -v one level more detail, -q
    errors only."""
    levels = (logging.ERROR, logging.WARNING, logging.INFO, logging.DEBUG)
    return levels[max(0, min(len(levels) - 1, 1 + verbose - quiet))]


def _interrupt(signum, _frame):
    raise KeyboardInterrupt("signal %d" % signum)


def use_compiled(argv):
    """Enables the compiled build when --compiled (before the command) or SBMB_COMPILED asks for it;
    an error message when it cannot be used, else None."""
    leading = []
    for arg in argv:
        if not arg.startswith("-"):
            break
        leading.append(arg)
    if "--compiled" not in leading and not compiled.requested():
        return None
    command = argv[len(leading)] if len(leading) < len(argv) else None
    if command not in OFFLINE:
        return ("--compiled is for the offline commands (%s), not %s" % (", ".join(OFFLINE), command)
                if "--compiled" in leading else None)
    if compiled.enable() is None:
        where = os.environ.get(compiled.ENV, "")
        return ("--compiled: no compiled build for this Python in %s (build it: python tools/build_fast.py)"
                % (where if os.path.isdir(where) else compiled.DEFAULT_DIR))
    return None


def main(argv=None):
    argv = sys.argv[1:] if argv is None else list(argv)
    refused = use_compiled(argv)
    if refused:
        print("sbmb: error: %s" % refused, file=sys.stderr)
        return 2
    try:
        parser = build_parser(argv)
    except LoadError as exc:
        print("%s: error: %s" % (exc.what, exc), file=sys.stderr)
        return 2
    args = parser.parse_args(argv)
    signal.signal(signal.SIGTERM, _interrupt)  # finally blocks run, temporary files go (sbmb run has its own)
    logging.basicConfig(level=log_level(args.verbose, args.quiet),
                        format="sbmb %(levelname)s %(name)s: %(message)s")
    try:
        return args._run(args)
    except UserError as exc:
        print("sbmb %s: error: %s" % (args.command, exc), file=sys.stderr)
        return 2
    except SensorFault as exc:  # at start-up: the loop reports those that come later itself
        print("sbmb %s: sensor fault: %s" % (args.command, exc), file=sys.stderr)
        return 3
    except OSError as exc:  # a file or folder the user named that cannot be read or written
        where = exc.filename if exc.filename is not None else ""
        print("sbmb %s: error: %s%s" % (args.command, where + ": " if where else "", exc.strerror or exc),
              file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("sbmb %s: interrupted" % args.command, file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
