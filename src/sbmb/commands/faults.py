"""`sbmb faults`: the fault-injection campaign on a simulated bike (sbmb.sim.fault_campaign).

One row per fault: the expected reaction, its deadline, the measured time to motor off (virtual time,
from the injection to the wheel motor's last command other than 0), the fault code the supervisor
latched, whether it stayed latched after the fault was removed, whether a reset and an arm request
were refused while it lasted, and whether the bike could be reset, re-armed and balanced again once it
was gone. Exit code 0 when every row passed, 1 otherwise.

`--board bridge` runs the rows through the real Nano firmware in simavr (sbmb.sim.bridge_campaign;
builds it first, which needs a source checkout): times to motor off at the Nano's pins, in simulated
time; the faults the bridge cannot show are listed with the reason.
"""

import json
import logging

from sbmb.commands.arguments import add_jobs
from sbmb.errors import UserError
from sbmb.params import load_params


def add_arguments(parser):
    parser.add_argument("--board", default="sim", choices=("sim", "emulated", "bridge"),
                        help="sim: the IMU error model, faults at imu.read(); emulated: the real MPU-9250 "
                        "driver on the register-level chip, faults in the chip; bridge: the bridge board on "
                        "a pty to the real Nano firmware in simavr, faults in its emulated chip, on the link "
                        "and in the loop, motor off timed at the Nano's pins (needs a source checkout) "
                        "(default sim)")
    parser.add_argument("--fault", action="append", metavar="NAME",
                        help="only this fault (repeatable; see --list)")
    parser.add_argument("--list", action="store_true", help="list the faults and exit")
    parser.add_argument("--config", help="bike configuration TOML (default: the thesis prototype)")
    parser.add_argument("--seed", type=int, default=0, help="sensor noise and injection seed (default 0)")
    parser.add_argument("--json", action="store_true", help="print the rows as JSON (keys in docs/safety.md)")
    add_jobs(parser)


def run(args):
    from sbmb.sim import bridge_campaign
    from sbmb.sim.fault_campaign import FAULTS, campaign, format_table
    from sbmb.sim.parallel import Usage

    faults = {f.name: f for f in FAULTS}
    faults.update((f.name, f) for f in bridge_campaign.BRIDGE_ONLY)
    if args.list:
        bridge = set(f.name for f in bridge_campaign.bridge_faults())
        for fault in faults.values():
            boards = (tuple(b for b in fault.boards if b != "bridge")
                      + (("bridge",) if fault.name in bridge else ()))
            print("%-22s %-22s %s" % (fault.name, ",".join(boards), fault.expected))
        return 0
    if args.board == "bridge":
        on_board = [f.name for f in bridge_campaign.bridge_faults()] + list(bridge_campaign.NOT_ON_BRIDGE)
    else:
        on_board = [f.name for f in FAULTS if args.board in f.boards]
    for name in args.fault or ():
        if name not in faults:
            raise UserError("--fault %r: unknown (known: %s)" % (name, ", ".join(faults)))
        if name not in on_board:
            raise UserError("--fault %r: not a row of the %s board (see --list)" % (name, args.board))
    params = load_params(args.config)
    if not getattr(args, "verbose", 0):  # the injected faults' own warnings: the table reports them
        logging.getLogger("sbmb.supervisor").setLevel(logging.ERROR)
    usage = Usage(args.jobs)
    skipped = []
    if args.board == "bridge":
        rows = bridge_campaign.campaign(params, args.fault, args.seed)
        skipped = bridge_campaign.not_run(args.fault)
    else:
        rows = campaign(params, args.board, args.fault, args.seed, args.jobs)
    usage.report("sbmb faults")
    if args.json:
        print(json.dumps(rows + [{"fault": name, "board": args.board, "not_run": reason, "passed": None}
                                 for name, reason in skipped], indent=2))
    else:
        print("sbmb faults: %s board, seed %d; times in simulated seconds%s" % (
            args.board, args.seed, ", motor off at the Nano's pins" if args.board == "bridge" else ""))
        print(format_table(rows))
        for name, reason in skipped:
            print("%-22s not run: %s" % (name, reason))
        print("%d of %d rows passed" % (sum(r["passed"] for r in rows), len(rows)))
    return 0 if all(r["passed"] for r in rows) else 1
