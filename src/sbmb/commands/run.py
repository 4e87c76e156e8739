"""`sbmb run --board pi|sim|bridge`: the balancing loop with the supervisor, logging telemetry.

The same loop as `sbmb sim` (calibration hold, estimator, controller, supervisor) on any board. The
telemetry logs are flushed as they are written (CSV every row, MCAP every chunk), so a kill loses at
most the last row or chunk. Bluetooth commands (the board's `commands`) drive and steer through
sbmb.control.ride, the same path as `sbmb ride`, only while the supervisor has the bike armed; otherwise the
drive motor is stopped and the bars held straight.
The controller's tunables start from the overlay when it exists (`--tunables PATH`, else the one
beside `--config`; `--tunables none`: none; sbmb.live.session); the RC link also takes the text lines
`get`, `set`, `save`, `list` (sbmb.live.line_commands). The logs are opened once the overlay is
applied, so their metadata records every tunable the run started with, and each change is in the
rows. `--live` serves the web view (sbmb.live.server); on the sim board it makes the simulation run
in real time.
Arming is explicit (the RC app's X; x disarms): a fall or a fault turns the motor off and latches;
the process stays up, disarmed, until the fault is reset (X while upright, once its cause is gone) and
the bike armed again. SIGTERM (systemd stop), SIGINT (Ctrl-C) and SIGHUP end the run with every motor
off; an output watchdog turns the motors off when the loop stalls beyond [supervisor] stall_s.
`--outputs-off` only drives every output of the board to its safe state (systemd's ExecStopPost, which
runs after any exit, SIGKILL included).
Exit code: 3 when the run reached its --duration with a fault latched, else 0 (a signal is how a person
or systemd stops it; the latched fault is in the summary and the log).
"""

import atexit
import os
import time

from sbmb.assembly import assemble
from sbmb.boards import imu_identity, load_board_config, open_board
from sbmb.commands.arguments import positive_seconds
from sbmb.control.controllers import CONTROLLERS, NEEDS_ENCODER, make_controller
from sbmb.control.gains import gains_for_run
from sbmb.core.arming import ARM, RIDER, SIM_TEST_STAND, Request
from sbmb.core.clock import MonotonicClock, PacedClock, VirtualClock
from sbmb.control.ride import RideControl
from sbmb.core.stop import StopFlag
from sbmb.errors import ConfigError
from sbmb.fusion.registry import ESTIMATORS, make_bike_estimator
from sbmb.hal.realtime import check_priority, loop_at_realtime
from sbmb.live.rc_input import PagePort, drive_info, with_rc_inputs
from sbmb.live.rc_pty import PtyPort
from sbmb.live.session import (DEFAULT_LIVE, RunSession, add_live_arguments, overlay_path, parse_address,
                               view_info)
from sbmb.logs.meta import run_metadata
from sbmb.logs.sinks import ImuLog, close_all, open_log
from sbmb.params import load_params

EXIT_FAULT = 3
DEFAULT_CONTROLLER, DEFAULT_FILTER = "lqr-fast", "kalman2"
# sbmb ride's: they balance a bike that rides and turns
RIDING_CONTROLLER, RIDING_FILTER = "riding-lqr", "bike"


def add_arguments(parser):
    parser.add_argument("--board", default="pi",
                        help="board name (pi, sim, bridge) or board TOML path (default pi)")
    parser.add_argument("--config", help="bike configuration TOML (default: the thesis prototype)")
    parser.add_argument("--duration", type=positive_seconds, metavar="S",
                        help="stop after this many seconds (default: run until stopped)")
    parser.add_argument("--port",
                        help="serial port: the Nano for the bridge board, the Bluetooth module for pi")
    parser.add_argument("--controller", choices=CONTROLLERS,
                        help="controller (default lqr-fast; riding-lqr on the sim board, as sbmb ride)")
    parser.add_argument("--filter", choices=sorted(ESTIMATORS),
                        help="estimator (default kalman2; bike on the sim board, as sbmb ride)")
    parser.add_argument("--gains", metavar="JSON",
                        help="gains file from `sbmb design` (default: the shipped gains of "
                        "the default bike; refused when designed for another model)")
    parser.add_argument("--calibration", metavar="JSON", help="IMU calibration file (sbmb calibrate)")
    parser.add_argument("--sensor-id", help="the IMU's identity the calibration file must name "
                                            "(default: the board's name + ':MPU-9250', as sbmb calibrate "
                        "writes it)")
    parser.add_argument("--log", action="append", metavar="PATH",
                        help="telemetry log, CSV or MCAP by the extension (.csv, .mcap); repeatable (default "
                        "out/run.csv); {time} in the name becomes the UTC start time")
    parser.add_argument("--imu-log", metavar="CSV",
                        help="also write the raw IMU (t, gyr_*, acc_*, mag_*, speed) "
                        "for sbmb fuse and sbmb calibrate --from")
    parser.add_argument("--tunables", metavar="TOML",
                        help="overlay of tuned parameters: applied at start when it exists, written by the "
                        "live view's save and the RC link's `save` (default: beside --config, "
                        "NAME.tunables.toml; none with the shipped configuration); 'none': no overlay")
    parser.add_argument("--live", nargs="?", const=DEFAULT_LIVE, metavar="HOST:PORT",
                        help="serve the live view (telemetry, 3-D attitude, parameters) at HOST:PORT "
                        "(default %s); prints the page's URL with its token; the sim board then runs in real "
                        "time" % DEFAULT_LIVE)
    add_live_arguments(parser)
    parser.add_argument("--rc-pty", action="store_true",
                        help="also open the RC link as a pseudo-terminal and print its path: a terminal, a "
                        "script (pyserial) or a phone's Bluetooth bridge types the RC app's characters there")
    parser.add_argument("--realtime-priority", type=int, metavar="N",
                        help="run the loop's thread at SCHED_FIFO priority N (2-98; Linux), the process's "
                        "other threads below it at 1 (the Pi's service uses 50)")
    parser.add_argument("--outputs-off", action="store_true",
                        help="only turn every output of the board off and exit (systemd ExecStopPost)")


def run(args):
    if args.outputs_off:
        return outputs_off(args.board)
    if args.realtime_priority is not None:
        check_priority(args.realtime_priority)
    params = load_params(args.config)
    options = {"port": args.port} if args.port else {}
    simulated = load_board_config(args.board).get("name") == "sim"
    if simulated:
        options.update(params=params, plant="riding")  # the bike rides, as in `sbmb ride`
    args.controller = args.controller or (RIDING_CONTROLLER if simulated else DEFAULT_CONTROLLER)
    args.filter = args.filter or (RIDING_FILTER if simulated else DEFAULT_FILTER)
    gains = gains_for_run(params, args.gains)
    calibration = None
    if args.calibration:
        from sbmb.calibration.apply import load_calibration

        calibration = load_calibration(args.calibration, sensor=args.sensor_id or imu_identity(args.board))
    stamp = time.strftime("%Y%m%d-%H%M%S", time.gmtime())
    log_paths = [p.replace("{time}", stamp) for p in (args.log or [os.path.join("out", "run.csv")])]
    meta = run_metadata("run", params, args.controller, args.filter, gains, board=args.board,
                        calibration=args.calibration)
    live = parse_address(args.live) if args.live else None
    page_rc = PagePort() if live is not None else None
    session = RunSession(args.controller, params, overlay_path(args.tunables, args.config), live,
                         dict(view_info(params), board=args.board, controller=args.controller,
                              filter=args.filter, drive=drive_info(params)),
                         args.live_token == "new", args.live_clients, rc=page_rc)
    board = open_board(args.board, **options)
    atexit.register(stop_outputs, board)  # the last resort if anything below escapes the finally blocks
    pty = None
    try:
        if args.rc_pty:
            pty = PtyPort()
            print("rc link: %s (the RC app's characters, e.g. picocom %s)" % (pty.path, pty.path), flush=True)
        if page_rc is not None or pty is not None:
            with_rc_inputs(board, params, [page_rc] if page_rc is not None else [], link_port=pty)
        if args.controller in NEEDS_ENCODER and board.wheel_encoder is None:
            raise ConfigError("controller %r needs a wheel encoder; board %r has none"
                              % (args.controller, args.board))
        sinks = []

        def open_logs(settings):
            meta.update(settings)
            for path in log_paths:
                sinks.append(open_log(path, meta))
            if args.imu_log:
                sinks.append(ImuLog(args.imu_log.replace("{time}", stamp)))
            return sinks

        try:
            result = ride(board, params, make_bike_estimator(args.filter, params),
                          make_controller(args.controller, params, gains),
                          (), args.duration, calibration, session=session, realtime=live is not None,
                          gains=gains, realtime_priority=args.realtime_priority, open_logs=open_logs)
        finally:
            close_all(sinks)
            session.close()
    finally:
        board.close()
        atexit.unregister(stop_outputs)
        if pty is not None:
            pty.close()
    print(format_summary(result, [s.path for s in sinks]))
    return EXIT_FAULT if result["fault"] and not result["signalled"] else 0


def outputs_off(board_name):
    """Every output of the board to its safe state, then exit (systemd ExecStopPost after any exit,
    SIGKILL included: the Pi's hardware PWM outlives the process)."""
    config = load_board_config(board_name)
    factory = config["factory"]
    if factory == "sbmb.hal.pi_board:open_pi_board":
        from sbmb.hal.pi_board import outputs_off as pi_outputs_off

        print("sbmb run: %s" % pi_outputs_off(config))
    elif factory == "sbmb.hal.bridge.board:open_bridge_board":
        print("sbmb run: nothing to do on the bridge board: the Nano's 200 ms link watchdog stops its "
              "outputs once the Pi is quiet")
    else:
        print("sbmb run: nothing to do on the %s board: its outputs end with the process"
              % config.get("name", board_name))
    return 0


def ride(board, params, estimator, controller, sinks=(), duration_s=None, calibration=None, stop_flag=None,
         session=None, realtime=False, clock=None, gains=None, open_logs=None, realtime_priority=None):
    """Runs the loop until the duration or a signal; a fall or a fault leaves it running with the motor
    off, waiting for a reset and an arm request (the RC app's X). Every motor off at the end. `sinks`
    get one telemetry row per period (sbmb.core.telemetry). `session` (sbmb.live.session.RunSession):
    tunables, line protocol, live view; `realtime`: a simulated board's clock is held to the wall clock;
    `clock`: the loop's clock (default the board's); `gains` carry the capture region; `open_logs(settings)`
    -> sinks: called once the session's overlay is applied, with what the metadata records of it
    (RunSession.start_settings), its sinks added to `sinks`; `realtime_priority`: the loop's thread at
    that SCHED_FIFO priority while it runs (sbmb.hal.realtime)."""
    rides = board.commands is not None or board.drive_motor is not None or board.steer_servo is not None
    v_max, pwm_max = params.actuator.supply_voltage_v, params.actuator.pwm_max
    scripted = getattr(board, "scripted_arm_s", None)  # a simulated test stand's arm; never on hardware
    clock = clock or board.clock
    if realtime and isinstance(clock, VirtualClock):
        clock = PacedClock(clock)
    if isinstance(clock, MonotonicClock):
        clock.spin_tail_us = params.loop.spin_tail_us
    stop_flag = stop_flag or StopFlag()
    runner = assemble(params, board, controller, estimator, gains, sinks, calibration,
                      ride=RideControl(board, params, v_max, pwm_max) if rides else None,
                      arming=SIM_TEST_STAND if scripted is not None else RIDER, clock=clock,
                      stop_flag=stop_flag, signals=True)
    if scripted is not None:
        runner.request(Request(ARM, "test stand", at_s=scripted))
    if session is not None:
        session.attach(runner.balance)
    if open_logs is not None:
        runner.balance.sinks.extend(open_logs(session.start_settings() if session is not None else {}))
    restore = None
    if realtime_priority is not None:  # after the session's threads started: they stay below the loop
        watchdog_thread = getattr(runner.watchdog, "thread", None)
        restore = loop_at_realtime(realtime_priority,
                                   [watchdog_thread] if watchdog_thread is not None else [])
    try:
        stats = runner.run(duration_s)
    finally:
        if restore is not None:
            restore()
    supervisor = runner.supervisor
    imu_counters = getattr(board.imu, "counters", None)
    loop_stats = stats.as_dict()
    if isinstance(clock, PacedClock):  # a simulation in real time: its own clock says nothing of the wall's
        loop_stats.update(clock.wall_stats())
    return {"reason": supervisor.reason, "fault": supervisor.fault, "signalled": stop_flag.reason is not None,
            "loop": loop_stats, "imu": imu_counters,
            "commands": getattr(board.commands, "protocol", None)}


def stop_outputs(board):
    board.wheel_motor.stop()
    if board.drive_motor is not None:
        board.drive_motor.stop()


def format_summary(result, log_paths):
    loop = result["loop"]
    lines = [
        "sbmb run: %s" % result["reason"],
        "  loop      %d steps, %d overruns, start lateness mean %.0f us, max %d us"
        % (loop["iterations"], loop["overruns"], loop["lateness_mean_us"], loop["lateness_max_us"]),
    ]
    if "wall_lateness_us" in loop:
        late = loop["wall_lateness_us"]
        lines.append("  wall clock loop.wall_lateness_us p50 %d, p99 %d, max %d; loop.longest_gap_ms %.1f"
                     % (late["p50"], late["p99"], late["max"], loop["longest_gap_ms"]))
    if result["imu"]:
        lines.append("  imu       " + ", ".join("%s %d" % kv for kv in sorted(result["imu"].items())))
    rc = result["commands"]
    if rc is not None:
        lines.append("  bluetooth %d bytes, %d unknown, %d link losses" % (rc.bytes_seen, rc.unknown_bytes,
                                                                         rc.link_losses))
    lines.append("  log       %s" % ", ".join(log_paths))
    return "\n".join(lines)
