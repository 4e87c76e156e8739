"""`sbmb identify`: the bike runs its own experiments, a grey-box fit estimates what the signals can
separate, and IDENTIFIED.toml (a complete bike file) with gains designed for it comes out."""

import json
import os
import sys

from sbmb.commands.arguments import positive_seconds, time_seconds
from sbmb.control.controllers import CONTROLLERS
from sbmb.errors import UserError
from sbmb.fusion.registry import ESTIMATORS
from sbmb.identify.experiments import DROP_MAX_LEAN_DEG, DROPS, SWEEP_DEG, SWEEP_S
from sbmb.params import load_params

MAX_DROPS = 10


def drop_count(text):
    import argparse

    if not text.isdigit() or int(text) > MAX_DROPS:
        raise argparse.ArgumentTypeError("expected a whole number from 0 to %d, got %r" % (MAX_DROPS, text))
    return int(text)


def add_arguments(parser):
    parser.add_argument("--board", default="sim",
                        help="board: sim (the simulated bike), pi, bridge or a board TOML "
                        "(default sim)")
    parser.add_argument("--config",
                        help="the believed bike configuration TOML (default: the thesis prototype)")
    parser.add_argument("--plant-config", metavar="TRUE.toml",
                        help="sim only: the simulated bike (the truth) when it differs from what you believe "
                        "(--config)")
    parser.add_argument("--out", default="identified.toml", metavar="IDENTIFIED.toml",
                        help="the identified bike file to write (default identified.toml); its gains go next "
                        "to it as NAME.gains.json")
    parser.add_argument("--json", action="store_true",
                        help="print the result as JSON (keys in docs/identification.md)")
    parser.add_argument("--plot", nargs="?", const="", metavar="PNG",
                        help="draw each experiment's signals beside the identified model's "
                        "(default NAME.png)")
    parser.add_argument("--encoder", action="store_true",
                        help="sim only: fit the simulated bike with a wheel encoder (the held-wheel "
                        "experiment needs one)")
    parser.add_argument("--input-voltage", choices=("measured", "model"),
                        help="the fit's input: the terminal voltage the board measured (default on sim) or "
                        "the PWM through the configured driver model (default elsewhere)")
    parser.add_argument("--controller", default="lqr-fast", choices=CONTROLLERS,
                        help="controller that balances during the experiment (default lqr-fast)")
    parser.add_argument("--filter", default="kalman2", choices=sorted(ESTIMATORS),
                        help="estimator (default kalman2)")
    parser.add_argument("--gains", metavar="JSON", help="gains that balance during the experiment (default: "
                        "the shipped ones when they fit --config, else designed)")
    parser.add_argument("--amplitude", type=float, default=0.5, metavar="DEG",
                        help="PRBS and chirp amplitude on the target lean [deg] (default 0.5)")
    parser.add_argument("--balance-s", type=positive_seconds, default=30.0, metavar="S",
                        help="balancing with the PRBS, fitted [s] (default 30; the chirp for the validation "
                        "is half)")
    parser.add_argument("--sweep-s", type=time_seconds, default=SWEEP_S, metavar="S",
                        help="balancing off upright to one side, the other and back (+-%g deg), fitted: the "
                        "wheel spins up and its back-EMF shows [s] (default %g; 0: none)"
                        % (SWEEP_DEG, SWEEP_S))
    parser.add_argument("--drops", type=drop_count, default=DROPS, metavar="N",
                        help="N drops with the wheel free, then N with it tied to the frame: the motor off, "
                        "you let the bike fall %g deg and catch it (they measure I2 / J, which the lean "
                        "alone hardly shows; default %d; 0: none)" % (DROP_MAX_LEAN_DEG, DROPS))
    parser.add_argument("--spin-s", type=positive_seconds, default=15.0, metavar="S",
                        help="each spin-up of the held wheel [s] (default 15)")
    parser.add_argument("--coast-s", type=positive_seconds, default=25.0, metavar="S",
                        help="each coast-down of the held wheel [s] (default 25: the wheel's time constant "
                        "is about 20 s)")
    parser.add_argument("--seed", type=int, default=0, metavar="N",
                        help="sim only: sensor-noise seed (default 0)")
    parser.add_argument("--yes", action="store_true",
                        help="real boards: start each experiment without waiting for Enter")


class _Progress:
    """calibrate's progress bar over an experiment's (fraction, advice)."""

    def __init__(self, bar, kind):
        self.bar = bar
        self.kind = kind
        self.fraction = 0.0
        self.text = ""

    def __call__(self, fraction, advice):
        self.fraction, self.text = fraction, "%s: %s" % (self.kind, advice)
        self.bar.update(self)

    def progress(self):
        return self.fraction

    def advice(self):
        return self.text


def _prompt(yes):
    def prompt(text):
        print(text, file=sys.stderr)
        if yes:
            return
        if not sys.stdin.isatty():
            raise UserError("the experiments need you at the bike: run sbmb identify in a terminal, or pass "
                            "--yes to start each one without waiting")
        input("Press Enter when ready (Ctrl-C stops with the motor off) ")
    return prompt


def run(args):
    from sbmb.calibration.calfile import utc_now
    from sbmb.commands.calibrate import ProgressBar
    from sbmb.control.gain_design import design_gains, gains_for
    from sbmb.control.gains import check_gains, load_gains, save_gains
    from sbmb.identify import report
    from sbmb.identify.bikefile import write_identified
    from sbmb.identify.experiments import identify_experiments
    from sbmb.identify.session import identify, is_sim_board, run_experiments

    believed = load_params(args.config)
    sim = is_sim_board(args.board)
    if not sim and (args.plant_config or args.encoder):
        raise UserError("--plant-config and --encoder describe the simulated bike: use them with --board sim")
    if not sim and args.input_voltage == "measured":
        raise UserError("--input-voltage measured: board %s cannot measure its motor's voltage; use model"
                        % args.board)
    if not 0.0 < args.amplitude <= 3.0:
        raise UserError("--amplitude %g deg: expected more than 0 and at most 3 deg (the bike must stay far "
                        "from its physical limit of about 7 deg)" % args.amplitude)
    base = os.path.splitext(args.out)[0]
    files = {"config": args.out, "gains": base + ".gains.json"}
    if args.plot is not None:
        files["plot"] = args.plot or base + ".png"
    for path in files.values():  # before the experiments: a bike's minutes of data must not be lost on a path
        folder = os.path.dirname(os.path.abspath(path))
        if not (os.path.isdir(folder) and os.access(folder, os.W_OK)):
            raise UserError("%s: cannot write there (no such folder, or not writable)" % path)
    truth = load_params(args.plant_config) if args.plant_config else None
    if args.gains:
        gains = load_gains(args.gains)
        check_gains(gains, believed, args.gains)
    else:
        gains = gains_for(believed)
    experiments = identify_experiments(args.amplitude, args.balance_s, args.sweep_s, args.drops, args.spin_s,
                                       args.coast_s)
    bar = ProgressBar()
    try:
        runs = run_experiments(args.board, experiments, believed, gains, plant_params=truth,
                               encoder=args.encoder,
                               seed=args.seed, controller=args.controller, estimator=args.filter,
                               progress=lambda e: _Progress(bar, e.kind), prompt=_prompt(args.yes))
    finally:
        bar.finish()
    records = [r for _, r, _ in runs if r is not None]
    ident = identify(records, believed, args.input_voltage or ("measured" if sim else "model"))
    _, written = write_identified(args.out, believed, ident.groups,
                                  report.header_lines(ident, believed, args.board, utc_now(),
                                                      files["gains"]) +
                                  ["# note: " + n for n in ident.notes])
    notes = ident.notes + written
    save_gains(files["gains"], design_gains(load_params(args.out)))
    if "plot" in files:
        report.plot(files["plot"], ident, runs)
    if args.json:
        print(json.dumps(report.document(ident, believed, runs, files, notes), indent=2))
    else:
        lines = report.summary_lines(ident, believed, runs, files, notes, args.board, args.plant_config)
        if "plot" in files:
            lines.append("  plot: %s" % files["plot"])
        print("\n".join(lines))
    return 0
