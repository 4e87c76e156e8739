"""`sbmb bench loop`: how punctually the fixed-rate loop starts its periods on this machine's real clock.

Four loops in one run, each for --seconds at the configured rate: a bare loop that only sleeps, the same
with a spin tail (sleep until --spin-tail-us before the deadline, spin the rest), and the full balancing
step (simulated IMU sample, estimator, controller, supervisor, and the plant advanced one period) with
each way of waiting. Wake-up lateness = start - deadline, p50 / p99 / max, overruns, and the step's own
duration. Goal: p99 lateness <= 100 us.

Then the balancing step with the spin tail at real-time priority (sbmb.hal.realtime, as the Pi's service
runs it) and without, idle and under load: --load busy processes (default one per core) and, in this
process, a thread that takes the GIL for 1 ms in every 5 (what the live server's threads do).
"""

import json
import math
import os
import subprocess
import sys
import threading
import time

from sbmb.assembly import assemble
from sbmb.control.controllers import make_controller
from sbmb.control.gain_design import gains_for
from sbmb.core.arming import ARM, SIM_TEST_STAND, Request
from sbmb.core.clock import MonotonicClock
from sbmb.core.loop import FixedRateLoop
from sbmb.errors import UserError
from sbmb.fusion.registry import make_bike_estimator
from sbmb.hal.realtime import loop_at_realtime
from sbmb.params import load_params
from sbmb.sim.board import SimBoard

GOAL_P99_US = 100.0


def add_arguments(parser):
    parser.add_argument("--config", help="bike configuration TOML (default: the thesis prototype)")
    parser.add_argument("--seconds", type=float, default=10.0, metavar="S",
                        help="length of each loop [s] (default 10)")
    parser.add_argument("--spin-tail-us", type=int, metavar="US",
                        help="how long before each deadline the spinning loops stop sleeping (default: the "
                        "configuration's [loop] spin_tail_us, what sbmb run uses)")
    parser.add_argument("--realtime-priority", type=int, default=50, metavar="N",
                        help="SCHED_FIFO priority of the real-time cases (default 50, the service's)")
    parser.add_argument("--json", action="store_true",
                        help="print the figures as JSON (the tables on stderr)")
    parser.add_argument("--load", type=int, default=os.cpu_count() or 1, metavar="N",
                        help="busy processes of the loaded cases (default: one per core)")


def percentile(values, q):
    """The q-th percentile (0-100) by the nearest rank."""
    ordered = sorted(values)
    return ordered[min(len(ordered) - 1, max(0, int(math.ceil(q / 100.0 * len(ordered))) - 1))]


def balancing_step(params):
    """The full step on a simulated board: each call advances the simulation one period, then balances."""
    board = SimBoard(params, seed=1, lean_deg=1.0, hold_until_s=params.loop.calibration_s)
    gains = gains_for(params)
    runner = assemble(params, board, make_controller("lqr-fast", params, gains),
                      make_bike_estimator("kalman2", params), gains, arming=SIM_TEST_STAND)
    runner.request(Request(ARM, "test stand", at_s=0.0))  # armed as it lets go
    period_us = runner.period_us

    def step(_t_us):
        board.clock.advance_us(period_us)
        return runner.step(board.clock.now_us())

    return step, runner.supervisor


def measure(clock, period_us, step, seconds):
    """(lateness samples [us], step durations [us], loop stats) for one loop."""
    lateness, durations = [], []

    def timed(t_us):
        ok = step(t_us)
        durations.append(clock.now_us() - t_us)
        return ok

    loop = FixedRateLoop(clock, period_us, lateness)
    stats = loop.run(timed, int(seconds * 1e6 / period_us))
    return lateness, durations, stats


class Load:
    """`processes` busy processes and (`gil_thread`) a GIL-taking thread in this process, while the
    block lasts."""

    def __init__(self, processes, gil_thread=True):
        self.processes = processes
        self.gil_thread = gil_thread

    def __enter__(self):
        self._busy = [subprocess.Popen([sys.executable, "-c",
                                        "while True: pass"]) for _ in range(self.processes)]
        self._stop = threading.Event()

        def take_the_gil():  # as the live server encoding rows: 1 ms of Python in every 5 ms
            while not self._stop.wait(0.004):
                until = time.perf_counter() + 0.001
                while time.perf_counter() < until:
                    sum(range(200))

        self._thread = threading.Thread(target=take_the_gil, daemon=True) if self.gil_thread else None
        if self._thread is not None:
            self._thread.start()
        return self

    def __exit__(self, *exc):
        self._stop.set()
        if self._thread is not None:
            self._thread.join()
        for p in self._busy:
            p.kill()
            p.wait()


def realtime_cases(args, params, period_us, out):
    """Lateness of the balancing step, spin tail, {idle, loaded} x {normal, SCHED_FIFO}: a dict per case."""
    print("\nreal-time priority: the balancing step, spin tail %d us; loaded = %d busy processes and a "
          "thread taking the GIL 1 ms in 5" % (args.spin_tail_us, args.load), file=out)
    print("%-34s %7s %7s %7s %9s" % ("loop", "p50", "p99", "max", "overruns"), file=out)
    rows = []
    for loaded in (False, True):
        for priority in (None, args.realtime_priority):
            row = {"loaded": loaded, "priority": priority or None,
                   "label": "%s, %s" % ("loaded" if loaded else "idle",
                                        "SCHED_FIFO %d" % priority if priority else "normal priority")}
            step, _supervisor = balancing_step(params)
            # The load first: what this thread starts after it is raised would inherit its priority.
            with Load(args.load if loaded else 0, gil_thread=loaded):
                try:
                    restore = loop_at_realtime(priority) if priority else None
                except UserError as exc:
                    print("%-34s %s" % (row["label"], exc), file=out)
                    continue
                try:
                    late, _durations, stats = measure(MonotonicClock(args.spin_tail_us), period_us, step,
                                                      args.seconds)
                finally:
                    if restore is not None:
                        restore()
            row.update(lateness_us(late), overruns=stats.overruns)
            rows.append(row)
            print("%-34s %7d %7d %7d %9d" % (row["label"], row["p50_us"], row["p99_us"], row["max_us"],
                                             row["overruns"]), file=out)
    return rows


def lateness_us(late):
    return {"p50_us": percentile(late, 50), "p99_us": percentile(late, 99), "max_us": max(late)}


def run(args):
    out = sys.stderr if args.json else sys.stdout  # --json: the JSON alone on stdout
    params = load_params(args.config)
    period_us = int(round(1e6 / params.loop.rate_hz))
    if args.spin_tail_us is None:
        args.spin_tail_us = params.loop.spin_tail_us
    cases = (
        ("bare loop, sleep", 0, False),
        ("bare loop, spin tail %d us" % args.spin_tail_us, args.spin_tail_us, False),
        ("balancing step, sleep", 0, True),
        ("balancing step, spin tail %d us" % args.spin_tail_us, args.spin_tail_us, True),
    )
    print("sbmb bench loop: %.0f Hz, %.0f s per loop, wake-up lateness = start - deadline [us]; goal p99 <= "
          "%.0f us" % (params.loop.rate_hz, args.seconds, GOAL_P99_US), file=out)
    print("%-34s %7s %7s %7s %9s %12s %12s %8s" % ("loop", "p50", "p99", "max", "overruns", "step p50 us",
                                                  "step p99 us", "p99/goal"), file=out)
    loops = []
    for label, tail, balancing in cases:
        step, supervisor = balancing_step(params) if balancing else (lambda t: True, None)
        late, durations, stats = measure(MonotonicClock(tail), period_us, step, args.seconds)
        if supervisor is not None and supervisor.reason:
            print("  (the simulated bike stopped: %s)" % supervisor.reason, file=out)
        row = dict(lateness_us(late), label=label, overruns=stats.overruns,
                   step_p50_us=percentile(durations, 50), step_p99_us=percentile(durations, 99))
        row["p99_over_goal"] = row["p99_us"] / GOAL_P99_US
        loops.append(row)
        print("%-34s %7d %7d %7d %9d %12d %12d %8.2f" % (label, row["p50_us"], row["p99_us"], row["max_us"],
                                                        row["overruns"], row["step_p50_us"],
                                                         row["step_p99_us"],
                                                         row["p99_over_goal"]), file=out)
    realtime = realtime_cases(args, params, period_us, out)
    if args.json:
        print(json.dumps({"rate_hz": params.loop.rate_hz, "seconds": args.seconds, "goal_p99_us": GOAL_P99_US,
                          "spin_tail_us": args.spin_tail_us, "load_processes": args.load, "loops": loops,
                          "realtime": realtime}, indent=1))
    return 0
