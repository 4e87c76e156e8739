"""`sbmb bench sim_speed`: how fast the full loop simulates, × real time in CPU time (start-up
subtracted), beside the targets: `sbmb sim` on the configured bike (noisy sensors, its driver, battery
and timing, with the CSV log) >= 200x, on its idealized twin >= 500x, `sbmb ride` (figure8 at 1 m/s,
with its CSV) >= 100x; and each part's share of the configured bike's run (cProfile, own time per module).

Start-up subtracted: each case runs twice, `--duration` and `--short` simulated seconds after the
calibration, and the speed is the difference of simulated time over the difference of CPU time.
`--against DIR`: the same measurement of another source tree's sbmb (DIR/src, an older checkout),
each repeat of the two taken in turn, so that both see the same machine load; printed before -> after.
`--json`: the figures as one object (keys in docs/simulation.md).

Two more cases are ceilings: `sim_idealized_no_csv`, the idealized twin without its CSV (the
difference is what writing the log's text costs a period), and `loop_alone`, the idealized twin's loop on
a board whose plant stands upright and whose drivers do nothing (no board, plant or actuator work at
all): what the loop itself costs per period with its IMU model, estimator, controller, supervisor,
telemetry row and CSV, so the ceiling any faster simulation can reach.

`--compiled` (or `sbmb --compiled bench sim_speed`): the same as Python and on this checkout's compiled
build (tools/build_fast.py), in turn, before -> after; with `--against DIR`, DIR as Python -> this
checkout compiled. Each run says which modules ran compiled. cProfile does not see compiled functions,
so the part shares are those of the runs in Python.
"""

import cProfile
import json
import os
import pstats
import subprocess
import sys
import tempfile
import time

from sbmb.control.controllers import make_controller
from sbmb.control.gain_design import gains_for
from sbmb.fusion.registry import make_bike_estimator
from sbmb.logs.meta import run_metadata
from sbmb.logs.sinks import Recorder, open_log
from sbmb.params import load_params
from sbmb.sim.board import SimBoard
from sbmb.sim.hardware import ideal_hardware
from sbmb.sim.rides import builtin, simulate_ride
from sbmb.sim.scenario import Scenario, experiment, run_experiment, simulate

try:
    from sbmb import compiled
except ImportError:  # `--against` an older tree, which has no compiled build
    compiled = None

TARGETS = {"sim": 200.0, "sim_idealized": 500.0, "ride": 100.0, "sim_idealized_no_csv": None,
           "loop_alone": None}
RIDE = ("figure8", 1.0)  # scenario, speed [m/s]

# part -> source files (under src/sbmb/) whose functions' own time counts for it; the rest is "other"
PARTS = (
    ("board sub-steps (sim.board, sim.timing)", ("sim/board.py", "sim/timing.py", "core/clock.py")),
    ("plant RK4 (sim.plant, sim.winding, control.model)",
     ("sim/plant.py", "sim/winding.py", "control/model.py",
      "sim/riding_plant.py", "control/whipple.py")),
    ("actuators: L293D, PWM, battery", ("sim/actuators.py", "sim/battery.py", "control/actuator_model.py")),
    ("controller's driver model", ("control/driver_model.py",)),
    ("controller", ("control/state_feedback.py", "control/pid.py", "control/riding.py", "control/ride.py",
                    "control/wheel_speed.py", "control/speed_estimate.py", "control/drive.py",
                    "control/steer_servo.py", "control/controllers.py")),
    ("IMU model (sim.imu_model, kinematics)", ("sim/imu_model.py", "sim/kinematics.py", "hal/saturation.py",
                                               "random.py")),
    ("estimator (sbmb.fusion)", ("fusion/",)),
    ("supervisor, failsafes", ("core/supervisor.py", "core/failsafe.py", "core/watchdog.py", "core/arming.py",
                               "core/finite.py", "core/stop.py")),
    ("loop step, telemetry row, CSV", ("core/balance.py", "core/telemetry.py", "core/loop.py", "assembly.py",
                                       "logs/", "core/messages.py")),
)


def add_arguments(parser):
    parser.add_argument("--config", help="bike configuration TOML (default: the thesis prototype)")
    parser.add_argument("--duration", type=float, default=60.0, metavar="S",
                        help="simulated seconds per run after the calibration (default 60)")
    parser.add_argument("--short", type=float, default=5.0, metavar="S",
                        help="the short run whose CPU time is subtracted as start-up (default 5)")
    parser.add_argument("--repeat", type=int, default=3, metavar="N",
                        help="runs per case (default 3; the best counts)")
    parser.add_argument("--against", metavar="DIR",
                        help="also measure the sbmb of this source tree (DIR/src), in turn with this one")
    parser.add_argument("--compiled", action="store_true",
                        help="measure this checkout as Python and on its compiled build "
                        "(tools/build_fast.py), in turn: before -> after (with --against: DIR as Python -> "
                        "this checkout compiled)")
    parser.add_argument("--json", action="store_true", help="print the figures as JSON")


def _cpu_s(run, repeat):
    best = None
    for _ in range(max(1, repeat)):
        c0 = time.process_time()
        run()
        cpu = time.process_time() - c0
        best = cpu if best is None else min(best, cpu)
    return best


def _cases(params, gains, tmp):
    """({name: run(duration_s)} of the timed cases, the ride's length [s])."""
    csv = os.path.join(tmp, "run.csv")
    idealized = ideal_hardware(params)
    ride_params = params.replace(ride__top_speed_m_s=RIDE[1])
    ride = builtin(RIDE[0], ride_params, RIDE[1])

    def sim(truth, path=csv):
        return lambda d: simulate(params, Scenario(duration_s=d), csv_path=path, gains=gains,
                                  plant_params=truth)

    def ride_run(d):
        ride.duration_s = d
        return simulate_ride(ride_params, ride, gains=gains, csv_path=csv)

    def loop_alone(d):
        board = _StillBoard(idealized, hold_until_s=params.loop.calibration_s)
        sinks = [Recorder(),
                 open_log(csv, run_metadata("sim", params, "lqr-fast", "kalman2", gains, board="sim"),
                          flush_every=50)]
        runner = experiment(params, board, make_controller("lqr-fast", params, gains),
                            make_bike_estimator("kalman2", params), gains, sinks)
        run_experiment(runner, d, sinks)
        if runner.supervisor.fault:
            raise RuntimeError("sim_speed: the loop on a still board stopped: %s" % runner.supervisor.reason)

    return {"sim": sim(params), "sim_idealized": sim(idealized), "ride": ride_run,
            "sim_idealized_no_csv": sim(idealized, None), "loop_alone": loop_alone}, ride.duration_s


class _StillBoard(SimBoard):
    """A sim board whose time passes with nothing integrated: the plant stands upright, the drivers and
    the supply do nothing; the IMU model still reads it (noise, quantization)."""

    def _advance(self, t0_us, t1_us):
        self.plant.t_s = t1_us * 1e-6


def part_shares(run):
    """[(part, share of the run's CPU time)] from cProfile's own time per function."""
    profile = cProfile.Profile()
    profile.runcall(run)
    stats = pstats.Stats(profile).stats
    own = {label: 0.0 for label, _ in PARTS}
    own["other"] = 0.0
    for (path, _, _), (_, _, tottime, _, _) in stats.items():
        path = path.replace(os.sep, "/")
        for label, files in PARTS:
            if any(("/sbmb/" + f) in path
                   or (f == "random.py" and path.endswith("/random.py")) for f in files):
                own[label] += tottime
                break
        else:
            # the interpreter's builtins (math, min/max, repr) and the standard library
            own["other"] += tottime
    total = sum(own.values()) or 1.0
    return [(label, own[label] / total) for label, _ in PARTS] + [("other", own["other"] / total)]


def _compiled():
    """Which modules run compiled: {"modules": names, "build": one line}."""
    if compiled is None:
        return {"modules": [], "build": "pure Python (no compiled build in use)"}
    return {"modules": compiled.loaded(), "build": compiled.describe()}


def measure(params, duration_s, short_s, repeat, with_shares=True):
    gains = gains_for(params)
    calibration = params.loop.calibration_s
    out = {"duration_s": duration_s, "short_s": short_s, "repeat": repeat, "loop_hz": params.loop.rate_hz,
           "physics_hz": params.loop.physics_rate_hz, "driver": params.actuator.driver,
           "supply": params.battery.model, "targets": TARGETS, "cases": {},
           "compiled": _compiled()}
    with_shares = with_shares and not out["compiled"]["modules"]
    with tempfile.TemporaryDirectory() as tmp:
        runs, ride_s = _cases(params, gains, tmp)
        for name, run in runs.items():
            long_s = min(duration_s, ride_s) if name == "ride" else duration_s
            cpu_long = _cpu_s(lambda: run(long_s), repeat)
            cpu_short = _cpu_s(lambda: run(short_s), repeat)
            x = (long_s - short_s) / (cpu_long - cpu_short) if cpu_long > cpu_short else None
            out["cases"][name] = {"simulated_s": calibration + long_s, "cpu_s": cpu_long,
                                  "startup_cpu_s": cpu_short
                                  - short_s * (cpu_long - cpu_short) / (long_s - short_s),
                                  "x_real_time": x, "target": TARGETS[name],
                                  # CPU time of one loop period, start-up subtracted
                                  "us_per_period": 1e6 / (x * params.loop.rate_hz) if x else None,
                                  "met": None if TARGETS[name] is None else x is not None
                                  and x >= TARGETS[name]}
        out["ride"] = {"scenario": RIDE[0], "speed_m_s": RIDE[1], "duration_s": min(duration_s, ride_s)}
        out["compiled"] = _compiled()  # the modules the cases imported too (the 4-state plant's kernel)
        for name in ("sim", "ride") if with_shares else ():
            shares = part_shares(lambda: runs[name](duration_s if name != "ride" else ride_s))
            out["shares_" + name] = [{"part": label, "share": share} for label, share in shares]
    return out


CHECKOUT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def _measure_in(src, config, duration_s, short_s, with_shares, on_compiled=False):
    """measure() with repeat 1 in a fresh interpreter on the sbmb under src (None: this checkout's), on
    this checkout's compiled build if on_compiled, else as Python."""
    path = [src or os.path.join(CHECKOUT, "src"), CHECKOUT]
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(path))
    env.pop("SBMB_COMPILED", None)
    if on_compiled:
        env["SBMB_COMPILED"] = compiled.finder().build_dir if compiled.finder() else "1"
    code = ("import json, logging; logging.disable(logging.CRITICAL); "
            + ("from sbmb import compiled; assert compiled.enable(); " if on_compiled else "")
            + "from benchmarks import sim_speed; "
            "from sbmb.params import load_params; "
            "print(json.dumps(sim_speed.measure(load_params(%r), %r, %r, 1, %r)))"
            % (config, duration_s, short_s,
               with_shares))
    out = subprocess.run([sys.executable, "-c", code], env=env, check=True, capture_output=True,
                         text=True).stdout
    return json.loads(out)


def _best(runs):
    """The runs merged: each case's best (fastest) run."""
    best = runs[-1]  # the one with the shares
    for m in runs[:-1]:
        for name, c in m["cases"].items():
            if (c["x_real_time"] or 0.0) > (best["cases"][name]["x_real_time"] or 0.0):
                best["cases"][name] = c
    best["repeat"] = len(runs)
    return best


def run(args):
    on_compiled = args.compiled or bool(compiled and compiled.loaded())  # `sbmb --compiled bench ...`
    if on_compiled and not (compiled.finder() or compiled.read_stamp(compiled.DEFAULT_DIR)):
        print("sbmb bench sim_speed: --compiled: no compiled build in %s (build it: python "
              "tools/build_fast.py)" % compiled.DEFAULT_DIR, file=sys.stderr)
        return 2
    if args.against or args.compiled:
        src = os.path.join(os.path.abspath(args.against), "src") if args.against else None
        before, after = [], []
        rounds = max(1, args.repeat)
        for k in range(rounds):
            before.append(_measure_in(src, args.config, args.duration, args.short, k == rounds - 1))
            after.append(_measure_in(None, args.config, args.duration, args.short, k == rounds - 1,
                                     on_compiled))
        m = {"before": _best(before), "after": _best(after),
             "against": args.against or "this checkout as Python"}
        m["gain"] = {name: c["x_real_time"] / m["before"]["cases"][name]["x_real_time"]
                     for name, c in m["after"]["cases"].items()
                     if c["x_real_time"] and m["before"]["cases"][name]["x_real_time"]}
        if args.json:
            print(json.dumps(m, indent=1))
            return 0
        _print(m["before"], "before (%s)" % m["against"])
        _print(m["after"], "after (this checkout%s)" % (", compiled" if on_compiled else ""))
        print("\nbefore -> after, x real time (CPU time):")
        for name, gain in m["gain"].items():
            print("  %-14s %6.0f -> %6.0f  (%.2fx)" % (name, m["before"]["cases"][name]["x_real_time"],
                                                       m["after"]["cases"][name]["x_real_time"], gain))
        return 0
    params = load_params(args.config)
    m = measure(params, args.duration, args.short, args.repeat)
    if args.json:
        print(json.dumps(m, indent=1))
        return 0
    _print(m, "this checkout")
    return 0


def _print(m, label):
    args_repeat, duration, short = m["repeat"], m["duration_s"], m["short_s"]
    print("sbmb bench sim_speed, %s: loop %.0f Hz, plant RK4 %.0f Hz, %s driver, %s supply; CPU time, best "
          "of %d, start-up subtracted (%.0f s minus %.0f s simulated)"
          % (label, m["loop_hz"], m["physics_hz"], m["driver"],
             m["supply"], args_repeat, duration, short))
    print("modules: %s" % m.get("compiled", {}).get("build", "pure Python"))
    print("%-34s %12s %12s %12s %12s %8s" % ("case", "CPU [s]", "start-up [s]", "us a period", "x real time",
                                              "target"))
    labels = {"sim": "sbmb sim, configured bike, CSV", "sim_idealized": "sbmb sim, idealized twin, CSV",
              "ride": "sbmb ride %s %.0f m/s, CSV" % RIDE, "sim_idealized_no_csv": "idealized twin, no CSV",
              "loop_alone": "the loop alone (still board), CSV"}
    for name, c in m["cases"].items():
        target = "%7.0fx %s" % (c["target"], "met" if c["met"] else "NOT met") if c["target"] else "(ceiling)"
        print("%-34s %12.3f %12.3f %12.1f %12.0f %s"
              % (labels[name], c["cpu_s"], c["startup_cpu_s"], c.get("us_per_period") or 0.0,
                 c["x_real_time"], target))
    if "shares_sim" not in m:
        print("\neach part's share: not measured (cProfile does not see compiled functions; run without "
              "--compiled)")
        return
    for name in ("sim", "ride"):
        print("\neach part's share of the CPU time (%s, cProfile's own time):" % labels[name])
        for row in m["shares_" + name]:
            print("  %-44s %5.1f %%" % (row["part"], 100 * row["share"]))
