"""`sbmb bench rc_fuzz`: can random bytes on the RC link arm a held bike? Can the app's gesture?

A simulated bike held upright and still for good (every pre-arm check passes, so only the RC parser
stands between a byte and an arm), its RC link fed `--bytes` seeded random bytes in bursts and
silences (sbmb.sim.rc_fuzz), the app's arm gesture (X, X 0.3 s later, on an idle link) and a disarm
after every `--gesture-every` of them. Printed: arms the random bytes made per million bytes, beside
the gestures that armed; then the same fuzz (`--baseline-bytes` of it) through a parser that arms on
one X, the rule the gesture replaced. `--json`: both runs' counts on stdout.
"""

import json
import logging
import time

from sbmb.hal.bluetooth import RcProtocol
from sbmb.params import load_params
from sbmb.sim.rc_fuzz import held_bike_fuzz


class OneByteRule(RcProtocol):
    """The rule the gesture replaced: every X byte is an arm request."""

    def _arm_press(self, now_us, events):
        self.arm_presses += 1
        events.append(("arm", True))


def add_arguments(parser):
    parser.add_argument("--config", help="bike configuration TOML (default: the thesis prototype)")
    parser.add_argument("--bytes", type=int, default=1000000,
                        help="random bytes on the link (default 1000000)")
    parser.add_argument("--gesture-every", type=int, default=10000,
                        help="random bytes between two of the app's gestures (default 10000)")
    parser.add_argument("--baseline-bytes", type=int, default=100000,
                        help="random bytes through the one-byte rule (default 100000; 0: not run)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--json", action="store_true", help="the counts as JSON on stdout")


def run(args):
    params = load_params(args.config)
    logging.getLogger("sbmb.supervisor").setLevel(logging.WARNING)  # not every arm and disarm
    start = time.process_time()
    gesture = held_bike_fuzz(params, args.seed, args.bytes, args.gesture_every)
    gesture["cpu_s"] = round(time.process_time() - start, 1)
    baseline = None
    if args.baseline_bytes > 0:
        baseline = held_bike_fuzz(params, args.seed, args.baseline_bytes, args.gesture_every,
                                  protocol_class=OneByteRule)
    if args.json:
        print(json.dumps({"gesture": gesture, "one_byte_rule": baseline}))
        return 0 if gesture["random_arms"] == 0 and gesture["gesture_arms"] == gesture["gestures"] else 1
    print("sbmb bench rc_fuzz: a held bike, seed %d, random bytes in bursts of 1-%d (silence %.0f %% of the "
          "periods); %.1f s of CPU"
          % (args.seed, gesture["burst_max"], 100 * gesture["silence"], gesture["cpu_s"]))
    print("%-34s %12s %12s %16s %10s" % ("RC arming rule", "random bytes", "random arms", "arms per 1M bytes",
                                         "gestures"))
    rows = ([("the gesture (X, X 0.1-1 s later)",
              gesture)] + ([("one X (replaced)", baseline)] if baseline else []))
    for name, r in rows:
        print("%-34s %12d %12d %16.1f %4d of %d" % (name, r["random_bytes"], r["random_arms"],
                                                   r["arms_per_million_bytes"], r["gesture_arms"],
                                                    r["gestures"]))
    print("the random bytes held %d X bytes and %d XX pairs with nothing between"
          % (gesture["x_bytes"], gesture["xx_pairs"]))
    return 0 if gesture["random_arms"] == 0 and gesture["gesture_arms"] == gesture["gestures"] else 1
