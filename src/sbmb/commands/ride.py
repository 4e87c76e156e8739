"""`sbmb ride`: a scripted ride of the simulated bike through the RC app's commands (the real RC parser):
drive, steer and turn while balancing; summary, CSV log and PNG plot."""

import json
import os
import time

from sbmb.commands.arguments import positive_speed
from sbmb.control.controllers import CONTROLLERS
from sbmb.errors import UserError
from sbmb.fusion.registry import ESTIMATORS
from sbmb.params import load_params
from sbmb.sim.rides import BUILTIN, builtin, load_scenario_file, simulate_ride

NAME = "ride"
HELP = "simulate a ride through the RC app's commands: drive, steer and turn while balancing"


def add_arguments(parser):
    parser.add_argument("--scenario", default="figure8", metavar="NAME|FILE",
                        help="built in: %s; or a file of 'TIME CHARACTERS' lines (default figure8)"
                        % ", ".join(BUILTIN))
    parser.add_argument("--controller", default="riding-lqr", choices=CONTROLLERS,
                        help="controller (default riding-lqr: steering and reaction wheel)")
    parser.add_argument("--filter", default="bike", choices=sorted(ESTIMATORS),
                        help="estimator feeding the controller (default bike: it uses the speed)")
    parser.add_argument("--speed", type=positive_speed, metavar="M_S",
                        help="the speed of the app's 100 %% (q) for this ride, which the built-in scenarios "
                        "ride at (default: [ride] top_speed_m_s)")
    parser.add_argument("--config", help="bike configuration TOML the controller believes (default: the "
                        "thesis prototype)")
    parser.add_argument("--plant-config", metavar="TOML",
                        help="the simulated bike's configuration, the truth (default: --config)")
    parser.add_argument("--speed-sensor", type=int, default=0, metavar="PULSES",
                        help="fit a rear-wheel pulse sensor with this many pulses per turn (default 0: none; "
                        "the speed then comes from the drive motor's model)")
    parser.add_argument("--seed", type=int, default=0, metavar="N",
                        help="random seed of the sensor noise (default 0)")
    parser.add_argument("--ideal-sensors", action="store_true",
                        help="a perfect IMU (no noise, bias or misalignment)")
    parser.add_argument("--out", default="out", metavar="DIR",
                        help="output folder for ride.csv and ride.png (default out)")
    parser.add_argument("--no-plot", action="store_true", help="skip the PNG plot")
    parser.add_argument("--json", action="store_true",
                        help="print the summary as JSON (keys in docs/riding.md)")


def run(args):
    if args.speed_sensor < 0:
        raise UserError("--speed-sensor %d: expected a number of pulses per turn >= 0" % args.speed_sensor)
    params = load_params(args.config)
    if args.speed is not None:
        params = params.replace(ride__top_speed_m_s=args.speed)
    plant_params = load_params(args.plant_config) if args.plant_config else None
    speed = params.ride.top_speed_m_s
    if args.scenario in BUILTIN:
        scenario = builtin(args.scenario, params, speed)
    elif os.path.exists(args.scenario):
        scenario = load_scenario_file(args.scenario)
    else:
        raise UserError("--scenario %r: neither a built-in scenario (%s) nor a file"
                        % (args.scenario, ", ".join(BUILTIN)))
    os.makedirs(args.out, exist_ok=True)
    csv_path = os.path.join(args.out, "ride.csv")
    wall = time.perf_counter()
    result = simulate_ride(params, scenario, controller=args.controller, estimator=args.filter,
                           plant_params=plant_params, seed=args.seed, csv_path=csv_path,
                           speed_sensor_pulses=args.speed_sensor, ideal_sensors=args.ideal_sensors)
    wall = time.perf_counter() - wall
    written = [csv_path]
    if not args.no_plot:
        from sbmb.plots import plot_ride

        png = os.path.join(args.out, "ride.png")
        plot_ride(result, png, "%s, %s, %s at %.2f m/s"
                  % (scenario.name, args.controller, args.filter, speed))
        written.append(png)
    m = dict(result.metrics)
    simulated_s = params.loop.calibration_s + m["ride_s"]
    m.update({"scenario": scenario.name, "controller": args.controller, "estimator": args.filter,
              "speed_m_s": speed, "x_real_time": simulated_s / wall if wall > 0 else None, "files": written})
    if args.json:
        print(json.dumps(m, indent=2))
    else:
        print(format_summary(scenario, m, params, plant_params))
    return 0 if m["stayed_up"] else 1


def format_summary(scenario, m, params, plant_params):
    truth = "" if plant_params is None else ", truth %s" % plant_params.source
    lines = [
        "sbmb ride: %s (%s), %s controller, %s estimator, app 100 %% = %.2f m/s (%s%s)"
        % (scenario.name, scenario.description, m["controller"], m["estimator"], m["speed_m_s"],
           params.source, truth),
        "  stayed up        %s" % ("yes" if m["stayed_up"] else "NO"),
        "  max |lean|       %.2f deg" % m["max_abs_lean_deg"],
        "  max |steer|      %.2f deg" % m["max_abs_steer_deg"],
        "  peak wheel speed %.1f rad/s = %.0f %% of its %.1f rad/s limit"
        % (m["max_abs_wheel_speed_rad_s"], 100 * m["peak_wheel_speed_fraction"],
           m["wheel_speed_limit_rad_s"]),
        "  RMS wheel volts  %.3f V" % m["rms_wheel_voltage_v"],
        "  steer torque     %.3g N m at peak, %.0f %% of the servo's %.3g N m stall "
        "([steer_servo] stall_torque_n_m)%s"
        % (m["max_steer_torque_n_m"], 100 * m["steer_torque_fraction"], m["steer_servo_stall_torque_n_m"],
           "" if m["steer_torque_fraction"] <= 1.0
           else ": MORE THAN THE SERVO CAN GIVE, this ride needs a stronger servo or a slower steer"),
        "  distance         %.2f m, top speed %.2f m/s" % (m["distance_m"], m["max_speed_m_s"]),
        "  estimates        speed RMS error %.3f m/s, lean RMS error %.3f deg"
        % (m["speed_rms_error_m_s"], m["lean_rms_error_deg"]),
        "  speed check      %s"
        % ("the gyro contradicted the speed estimate for %.2f s (failsafe speed_implausible)"
           % m["speed_implausible_s"] if m["speed_implausible_s"] else "the gyro agreed"),
        "  simulated        %.1f s at %.0fx real time" % (m["ride_s"], m["x_real_time"] or 0.0),
        "  stopped          %s" % m["stop_reason"],
        "  wrote            %s" % ", ".join(m["files"]),
    ]
    return "\n".join(lines)
