"""`sbmb bench ride`: the riding controllers on scripted rides of the simulated riding plant.

1. figure8, slalom and tour at 0.5, 1 and 2 m/s for riding-wheel (a), riding-lqr (b) and the standing
   lqr-fast with an upright target: stays up, peak wheel speed over its limit (the wheel motor's no-load
   speed at full voltage), RMS wheel voltage; the goal: (b) at >= 1 m/s needs <= 0.5x the RMS voltage
   of (a), on the issue's figure8 and slalom and on the rides riding-lqr's weights were not tuned on
   (TUNED_ON: figure8; scored on slalom and tour).
   Twice: with the speed from the drive model alone (the thesis's hardware), and with an 8-pulse
   rear-wheel sensor.
2. The speed estimate over a ride (drive model alone, and with an 8-pulse rear-wheel sensor): on the
   configured bike (its L293D and battery), on its idealized twin (lossless H-bridge at the supply voltage
   the controller assumes: the drive model's own assumption), and on the configured bike on a carpet
   (4x rolling resistance) and stalled (more resistance than the drive can push).
3. The lean estimate in the loop, fed the estimated speed: bike beside ahrs9 and kalman2, same rides;
   and bike fed the speed with the 8-pulse sensor.
4. Simulation speed of `sbmb ride` (with its CSV log, and without), beside the 100x real-time target and
   the standing `sbmb sim` with the same estimator and log over the same time, measured in the same run
   (the machine's load slows both alike; CPU time of this single-threaded process); on the configured
   hardware model and on its idealized twin.
Every ride: the bike estimator (except in 3), sensor noise seed --seed, the configured bike (--config) as
the controller's belief and as the simulated truth (its [actuator], [battery], [timing] hardware).
"""

import os
import tempfile
import time

from sbmb.commands.arguments import add_jobs
from sbmb.control.gain_design import gains_for
from sbmb.params import load_params
from sbmb.sim.hardware import ideal_hardware
from sbmb.sim.parallel import Usage, run_calls
from sbmb.sim.rides import builtin, simulate_ride
from sbmb.sim.scenario import Scenario, simulate

SPEEDS_M_S = (0.5, 1.0, 2.0)
CONTROLLERS = (("(a) riding-wheel", "riding-wheel"), ("(b) riding-lqr", "riding-lqr"),
               ("standing lqr-fast", "lqr-fast"))
GOAL_RATIO = 0.5
RIDES = ("figure8", "slalom", "tour")
ISSUE_RIDES = ("figure8", "slalom")
TUNED_ON = ("figure8",)  # the rides riding-lqr's weights ([controller] riding_lqr_*) were tuned on
TARGET_X_REAL_TIME = 100.0
SENSOR_PULSES = 8


def add_arguments(parser):
    parser.add_argument("--config", help="bike configuration TOML (default: the thesis prototype)")
    parser.add_argument("--seed", type=int, default=0, metavar="N",
                        help="random seed of the sensor noise (default 0)")
    parser.add_argument("--repeat", type=int, default=3, metavar="N",
                        help="timed runs of sbmb ride (default 3; the best counts)")
    add_jobs(parser)


def _ride(params, gains, scenario, speed, controller="riding-lqr", estimator="bike", seed=0, **kw):
    p = params.replace(ride__top_speed_m_s=speed)
    return simulate_ride(p, builtin(scenario, p, speed), controller=controller, estimator=estimator,
                         gains=gains, seed=seed, **kw)


def _controller_row(params, gains, scenario, speed, seed, pulses):
    """(cells, volts) of one ride and speed: each controller's stays up, peak wheel speed, RMS voltage."""
    cells, volts = [], {}
    for _, name in CONTROLLERS:
        m = _ride(params, gains, scenario, speed, name, seed=seed, speed_sensor_pulses=pulses).metrics
        volts[name] = m["rms_wheel_voltage_v"] if m["stayed_up"] else None
        up = "up" if m["stayed_up"] else "FELL %.1fs" % m["ride_s"]
        cells.append("%-10s %5.1f %% %7.3f V"
                     % (up, 100 * m["peak_wheel_speed_fraction"], m["rms_wheel_voltage_v"]))
    return cells, volts


def _controllers(params, gains, seed, pulses, jobs):
    speed_from = "an %d-pulse rear-wheel sensor" % pulses if pulses else "the drive model alone"
    print("1%s. Controllers (bike estimator, speed from %s): stays up, peak |wheel speed| / limit, RMS wheel"
          " voltage [V]" % ("b" if pulses else "a", speed_from))
    print("%-15s %6s  "
          % ("ride", "m/s") + "  ".join("%-26s" % label for label, _ in CONTROLLERS) + "  (b)/(a) V")
    ratios = []
    cases = [(scenario, speed) for scenario in RIDES for speed in SPEEDS_M_S]
    rows = run_calls([(_controller_row, (params, gains, scenario, speed, seed, pulses),
                       {}) for scenario, speed in cases],
                     jobs)
    for (scenario, speed), (cells, volts) in zip(cases, rows):
        a_v, b_v = volts["riding-wheel"], volts["riding-lqr"]
        ratio = float("inf") if b_v is None else b_v / a_v if a_v else None  # None: (a) fell, (b) did not
        if speed >= 1.0:
            ratios.append((scenario, speed, ratio))
        label = "%s (%s)" % (scenario, "tuned" if scenario in TUNED_ON else "scored")
        print("%-15s %6.1f  " % (label, speed) + "  ".join("%-26s" % c for c in cells)
              + ("  - (a) fell" if ratio is None else "  - (b) fell" if ratio == float("inf") else "  %.2f"
                 % ratio))
    for rides, what in ((ISSUE_RIDES, "the issue's rides"),
                        ([r for r in RIDES if r not in TUNED_ON], "the rides not tuned on")):
        _goal([r for r in ratios if r[0] in rides], "%s (%s)" % (what, ", ".join(rides)))
    print()


def _goal(ratios, rides):
    """The goal line over (ride, speed, ratio): None when (a) fell and (b) did not (nothing to compare),
    inf when (b) fell (not met)."""
    known = [r for r in ratios if r[2] is not None]
    met = bool(known) and all(r[2] <= GOAL_RATIO for r in known)
    worst = max(known, key=lambda r: r[2]) if known else None
    print("goal on %s: (b) <= %.1fx the RMS wheel voltage of (a) at >= 1 m/s: %s%s"
          % (rides, GOAL_RATIO, "met" if met else "NOT met",
             " (worst %.2f, %s at %.1f m/s; %d of %d with both up)"
             % (worst[2], worst[0], worst[1], len(known), len(ratios)) if worst else ""))


def _speed_cell(belief, gains, scenario, seed, truth, pulses):
    result = _ride(belief, gains, scenario, 1.0, seed=seed, plant_params=truth, speed_sensor_pulses=pulses)
    rows = [r for r in result.recorder.rows if r["t_s"] >= 0.0 and r["state"] == "armed"]
    worst = max(abs(r["speed_m_s"] - r["true_speed_m_s"]) for r in rows)
    m = result.metrics
    up = "" if m["stayed_up"] else ", FELL %.1fs" % m["ride_s"]
    return "%.3f / %.3f, top %.2f%s" % (m["speed_rms_error_m_s"], worst, m["max_speed_m_s"], up)


def _speed_estimate(params, gains, seed, jobs):
    rolling = params.drive.rolling_resistance
    truths = (
        ("idealized twin", ideal_hardware(params), ideal_hardware(params)),
        ("configured bike", params, params),
        ("  on a carpet (4x rolling)", params, params.replace(drive__rolling_resistance=4 * rolling)),
        ("  stalled (25x rolling)", params, params.replace(drive__rolling_resistance=25 * rolling)),
    )
    print("2. Speed estimate over a ride (riding-lqr, 1 m/s asked): RMS / max |error| [m/s], top true speed "
          "[m/s]")
    print("%-27s %-11s %-36s %-36s"
          % ("true bike", "ride", "drive model alone", "model + %d-pulse sensor" % SENSOR_PULSES))
    lines = [(label, belief, truth,
              scenario) for label, belief, truth in truths for scenario in ("start-stop", "figure8")]
    cells = iter(run_calls([(_speed_cell, (belief, gains, scenario, seed, truth, pulses), {})
                            for _, belief, truth, scenario in lines for pulses in (0, SENSOR_PULSES)], jobs))
    for label, _, _, scenario in lines:
        print("%-27s %-11s %-36s %-36s" % (label, scenario, next(cells), next(cells)))


def _lean_error(params, gains, scenario, speed, name, seed, pulses):
    m = _ride(params, gains, scenario, speed, estimator=name, seed=seed, speed_sensor_pulses=pulses).metrics
    return m["lean_rms_error_deg"], m["stayed_up"]


def _estimators(params, gains, seed, jobs):
    cases = (("bike", 0), ("ahrs9", 0), ("kalman2", 0), ("bike", SENSOR_PULSES))
    print()
    print("3. Lean estimate in the loop with the estimated speed (riding-lqr): RMS lean error [deg] (FELL: "
          "the bike fell)")
    print("%-9s %6s "
          % ("ride", "m/s") + " ".join("%12s" % e for e, _ in cases[:3]) + "  bike+sensor   bike/ahrs9")
    lines = [(scenario, speed) for scenario in ("figure8", "slalom") for speed in (1.0, 2.0)]
    done = iter(run_calls([(_lean_error, (params, gains, scenario, speed, name, seed, pulses), {})
                           for scenario, speed in lines for name, pulses in cases], jobs))
    for scenario, speed in lines:
        errors = [next(done) for _ in cases]
        cells = ["%12s" % ("%.3f" % e if up else "FELL %.1f" % e) for e, up in errors]
        print("%-9s %6.1f " % (scenario, speed) + " ".join(cells) + "   %.3f" % (errors[0][0] / errors[1][0]))


def _best_x_real_time(simulated_s, run, repeat):
    """(x real time by CPU time, by wall clock), best of repeat runs."""
    cpu, wall = [], []
    for _ in range(max(1, repeat)):
        c0, w0 = time.process_time(), time.perf_counter()
        run()
        cpu.append(time.process_time() - c0)
        wall.append(time.perf_counter() - w0)
    return simulated_s / min(cpu), simulated_s / min(wall)


def _sim_speed(params, gains, seed, repeat, label):
    p = params.replace(ride__top_speed_m_s=1.0)
    scenario = builtin("figure8", p, 1.0)
    simulated = p.loop.calibration_s + scenario.duration_s
    standing = Scenario(estimator="bike", duration_s=scenario.duration_s, seed=seed, push_torque_n_m=0.0)
    print()
    print("4. Simulation speed on %s (figure8 at 1 m/s, riding-lqr, bike; %.1f s simulated, best of %d): x "
          "real time" % (label, simulated, max(1, repeat)))
    print("%-44s %10s %10s %10s %12s" % ("case", "CPU time", "wall", "/ target", "/ sbmb sim"))
    with tempfile.TemporaryDirectory() as tmp:
        log = os.path.join(tmp, "ride.csv")
        cases = (
            ("sbmb ride (with its CSV log)",
             lambda: simulate_ride(p, scenario, gains=gains, seed=seed, csv_path=log)),
            ("  same, no log", lambda: simulate_ride(p, scenario, gains=gains, seed=seed)),
            ("sbmb sim, standing, bike, CSV log", lambda: simulate(p, standing, csv_path=log, gains=gains)),
        )
        results = [(label, _best_x_real_time(simulated, run, repeat)) for label, run in cases]
    reference = results[-1][1][0]
    for label, (x_cpu, x_wall) in results:
        print("%-44s %10.0f %10.0f %10.2f %12.2f"
              % (label, x_cpu, x_wall, x_cpu / TARGET_X_REAL_TIME, x_cpu / reference))
    x_ride = results[0][1][0]
    print("target: sbmb ride >= %.0fx real time: %s (%.0fx by CPU time)"
          % (TARGET_X_REAL_TIME, "met" if x_ride >= TARGET_X_REAL_TIME else "NOT met", x_ride))


def run(args):
    params = load_params(args.config)
    gains = gains_for(params)
    print("sbmb bench ride: %s, seed %d, loop %.0f Hz, riding plant RK4 %.0f Hz" % (
        params.source, args.seed, params.loop.rate_hz, params.sim.ride_physics_rate_hz))
    usage = Usage(args.jobs)
    _controllers(params, gains, args.seed, 0, args.jobs)
    _controllers(params, gains, args.seed, SENSOR_PULSES, args.jobs)
    _speed_estimate(params, gains, args.seed, args.jobs)
    _estimators(params, gains, args.seed, args.jobs)
    usage.report("sbmb bench ride, sections 1-3")
    # 4 times single runs one after the other in this process: never in parallel
    _sim_speed(params, gains, args.seed, args.repeat, "the configured hardware")
    _sim_speed(ideal_hardware(params), gains, args.seed, args.repeat, "its idealized twin")
    return 0
