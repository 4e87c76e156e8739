"""`sbmb bringup --board BOARD`: the guided first power-up, one check after another, each saying what it
found and what to change in the board file (sbmb.bringup). --out writes the board file with every fix."""

import json
import os
import sys

from sbmb.bringup.sequence import STEP_NAMES
from sbmb.errors import UserError


def add_arguments(parser):
    parser.add_argument("--board", required=True, metavar="BOARD",
                        help="the board to bring up: sim (the simulated bike and a simulated person), pi, "
                        "bridge or a board TOML file")
    parser.add_argument("--yes", action="store_true",
                        help="go ahead with every step that moves a motor or the servo without asking (the "
                        "bike on its stand, the wheel guard on)")
    parser.add_argument("--json", action="store_true",
                        help='print {"passed", "steps": [{"name", "passed", "finding", "fix"}], ...} on '
                        'stdout')
    parser.add_argument("--out", metavar="FIXED.toml",
                        help="write the board file with every fix applied (comments kept), after each fix")
    parser.add_argument("--from", dest="start", choices=STEP_NAMES, metavar="STEP",
                        help="resume at this step, skipping those before it (they passed in an earlier run "
                        "whose fixes are in --board); steps: %s" % ", ".join(STEP_NAMES))
    parser.add_argument("--to", dest="end", choices=STEP_NAMES, metavar="STEP",
                        help="stop after this step (the rest another time, with --from)")
    parser.add_argument("--config", metavar="BIKE.toml",
                        help="bike configuration TOML (default: the thesis prototype)")
    parser.add_argument("--gains", metavar="JSON",
                        help="gains for the first arm (default: those of sbmb run)")
    parser.add_argument("--calibration", default="calibration.json", metavar="CAL.json",
                        help="the calibration file the calibration step writes (default %(default)s)")
    parser.add_argument("--identified", default="identified.toml", metavar="IDENTIFIED.toml",
                        help="the bike file the identify step writes, its gains beside it (default "
                        "%(default)s)")
    parser.add_argument("--port",
                        help="serial port: the Nano for the bridge board, the Bluetooth module for pi")


def run(args):
    from sbmb.boards import load_board_config
    from sbmb.bringup.person import ConsolePerson
    from sbmb.bringup.rig import SimPhone, is_simulated, make_bringup
    from sbmb.bringup.sequence import run_steps
    from sbmb.params import load_params

    if args.start and args.end and STEP_NAMES.index(args.end) < STEP_NAMES.index(args.start):
        raise UserError("--to %s comes before --from %s" % (args.end, args.start))
    for option, path in (("--out", args.out), ("--calibration", args.calibration),
                         ("--identified", args.identified)):
        folder = os.path.dirname(os.path.abspath(path)) if path else None
        if folder is not None and not (os.path.isdir(folder) and os.access(folder, os.W_OK)):
            raise UserError("%s %s: cannot write there (no such folder, or not writable)" % (option, path))
    params = load_params(args.config)
    config = load_board_config(args.board)
    say = (lambda text: print(text, file=sys.stderr)) if args.json else print
    console = ConsolePerson(yes=args.yes, out=lambda text: print(text, file=sys.stderr))
    phone = hand = None
    hardware = {}
    if is_simulated(config):
        from sbmb.sim.hand import SimulatedHand

        phone = SimPhone()
        hand = SimulatedHand(params, yes=args.yes, fallback=console, phone=phone.send)
        person = hand
    else:
        person = console
        if args.port:
            hardware["port"] = args.port
    try:
        ctx = make_bringup(args.board, params, person, hardware=hardware, hand=hand, phone=phone,
                           out_path=args.out,
                           calibration_path=args.calibration, identified_path=args.identified,
                           config_path=args.config, gains_path=args.gains, yes=args.yes, say=say)
        try:
            report = run_steps(ctx, start=args.start, end=args.end)
            if args.out:
                ctx.board_file()
                report["board_file"] = args.out
        finally:
            ctx.close()
    finally:
        if phone is not None:
            phone.close()
    say(summary(report, args))
    if args.json:
        print(json.dumps(report, indent=2))
    return 0 if report["passed"] else 1


def summary(report, args):
    """The closing lines: what passed, what was fixed, how to go on."""
    fixed = [s["name"] for s in report["steps"] if s["fix"]]
    failed = [s["name"] for s in report["steps"] if not s["passed"] and not s["fix"]]
    lines = ["sbmb bringup: %s" % ("passed" if report["passed"] else "not passed")]
    if report["skipped"]:
        lines.append("  skipped (--from %s): %s" % (args.start, ", ".join(report["skipped"])))
    if fixed:
        where = ("written to %s" % args.out) if args.out else "not written: pass --out FIXED.toml"
        lines.append("  fixed: %s (%s); run sbmb bringup --board %s again to confirm"
                     % (", ".join(fixed), where, args.out or args.board))
    if failed:
        lines.append("  failed: %s" % ", ".join(failed))
    if "stopped_at" in report:
        lines.append("  stopped at %s: fix what it says, then resume with sbmb bringup --board %s --from %s"
                     % (report["stopped_at"], args.out or args.board, report["stopped_at"]))
    elif report["not_run"]:
        lines.append("  not run (--to %s): %s; go on with sbmb bringup --board %s --from %s"
                     % (args.end, ", ".join(report["not_run"]), args.out or args.board, report["not_run"][0]))
    return "\n".join(lines)
