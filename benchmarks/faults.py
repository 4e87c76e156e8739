"""`sbmb bench faults`: the whole fault-injection campaign over several seeds, on the sim and emulated
boards (default) and, with `--board bridge`, through the real Nano firmware in simavr: per fault, the
worst time to motor off beside its deadline (as a ratio), and how many runs passed every check
(reaction, deadline, latched, re-arm refused while it lasts, re-armed after)."""

from sbmb.commands.arguments import add_jobs
from sbmb.params import load_params
from sbmb.sim.fault_campaign import campaign
from sbmb.sim.parallel import Usage

BOARDS = ("sim", "emulated", "bridge")


def add_arguments(parser):
    parser.add_argument("--config", help="bike configuration TOML (default: the thesis prototype)")
    parser.add_argument("--seeds", type=int, default=5, help="seeds per board (default 5)")
    parser.add_argument("--board", action="append", choices=BOARDS,
                        help="this board (repeatable; default sim and emulated; bridge: the firmware in "
                        "simavr, about 4 minutes per seed, needs a source checkout)")
    add_jobs(parser)


def run(args):
    params = load_params(args.config)
    boards = args.board or ("sim", "emulated")
    usage = Usage(args.jobs)
    results = {}
    skipped = []
    for board in boards:
        if board == "bridge":
            from sbmb.sim import bridge_campaign
            from sbmb.sim.simavr_harness import build_firmware, firmware_dir
            import tempfile

            firmware_dir()
            firmware = build_firmware(tempfile.mkdtemp(prefix="sbmb-firmware-"))
            skipped = bridge_campaign.not_run()
        for seed in range(args.seeds):
            rows = (bridge_campaign.campaign(params, seed=seed, firmware=firmware) if board == "bridge"
                    else campaign(params, board, seed=seed, jobs=args.jobs))
            for row in rows:
                results.setdefault((row["fault"], board), []).append(row)
    print("sbmb bench faults: %d seeds per board, simulated time; %s" % (args.seeds, usage))
    print("%-22s %-9s %-16s %9s %10s %7s %7s"
          % ("fault", "board", "reaction", "deadline", "worst off", "ratio", "passed"))
    all_passed = True
    for (name, board), rows in results.items():
        times = [r.get("motor_off_s") if r.get("motor_off_s") is not None else r.get("drive_off_s")
                 for r in rows]
        times = [t for t in times if t is not None]
        worst = max(times) if times else None
        deadline = rows[0]["deadline_s"]
        passed = sum(r["passed"] for r in rows)
        all_passed = all_passed and passed == len(rows)
        reactions = sorted(set(r["reaction"] for r in rows))
        print("%-22s %-9s %-16s %9s %10s %7s %4d/%d" % (
            name, board, "/".join(reactions)[:16], "-" if deadline is None else "%.2f s" % deadline,
            "-" if worst is None else "%.3f s" % worst,
            "-" if worst is None or not deadline else "%.2f" % (worst / deadline), passed, len(rows)))
    for name, reason in skipped:
        print("%-22s %-9s not run: %s" % (name, "bridge", reason))
    return 0 if all_passed else 1
