"""`sbmb replay LOG`: re-run the estimator and controller on a recorded log's IMU samples.

What would these gains, this filter or this configuration have commanded, on the same sensor data?
By default everything is as recorded (controller, filter and its settings, configuration, gains: the
log's own record: the gains and tunables the run started with, from its overlay too, and every
parameter change made while it ran, applied at the period it was swapped in), and the replay then
reproduces the recorded commands exactly. Changes:
`--controller`, `--filter`, `--gains FILE`, and `--set KEY=VALUE` with
- `SECTION.KEY=VALUE`: a bike-configuration key (e.g. `controller.fast_lqr_q=[1e4, 1, 1]`,
  `supervisor.fall_lean_deg=20`); the gains are then designed again from the changed configuration
  unless `--gains` is given;
- `filter.KEY=VALUE`: an estimator setting (`sbmb fuse --list`);
- `controller.KEY=VALUE` where KEY is not a configuration key: a gain of the running controller
  (`k_lean`, `k_rate`, `k_wheel` of the LQR controllers [V per SI unit]; `kp`, `ki`, `kd` of pid).
The recorded parameter changes are replayed with the recorded controller and gains (no `--controller`
of another, no `--gains`), except those of a gain `--set` names: that one stays as set.
"""

import json
import os
import time
import tomllib

from sbmb import checks
from sbmb.errors import ConfigError, UserError
from sbmb.live.session import DEFAULT_CLIENTS, add_live_arguments
from sbmb.logs.reader import read_log

COMPARED = ("lean_deg", "voltage_v", "pwm", "wheel_speed_est_rad_s")


def add_arguments(parser):
    from sbmb.control.controllers import CONTROLLERS
    from sbmb.fusion.registry import ESTIMATORS

    parser.add_argument("log", metavar="LOG",
                        help="telemetry log written by sbmb sim or sbmb run (.csv or .mcap)")
    parser.add_argument("--controller", choices=CONTROLLERS, help="controller (default: the recorded one)")
    parser.add_argument("--filter", choices=sorted(ESTIMATORS), help="estimator (default: the recorded one)")
    parser.add_argument("--gains", metavar="JSON", help="gains file (default: the recorded gains)")
    parser.add_argument("--calibration", metavar="JSON", help="apply this IMU calibration to the raw samples "
                                                              "(default: the recorded calibrated values)")
    parser.add_argument("--config", help="bike configuration TOML (default: the recorded one)")
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                        help="change a configuration key (section.key), an estimator setting (filter.key) "
                             "or a controller gain (controller.key); repeatable")
    parser.add_argument("--live", nargs="?", const="", metavar="HOST:PORT",
                        help="also show the replayed rows in the live view at HOST:PORT (default "
                        "127.0.0.1:8765) until Ctrl-C")
    parser.add_argument("--speed", type=float, default=1.0, metavar="X",
                        help="with --live: rows shown at X times real time (default 1; 0: as fast as they "
                        "come)")
    add_live_arguments(parser)
    parser.add_argument("--out", default="out", metavar="DIR",
                        help="folder for replay.csv and replay.png (default out)")
    parser.add_argument("--no-plot", action="store_true", help="skip the PNG")
    parser.add_argument("--json", action="store_true",
                        help="print the summary as JSON (keys in docs/logs.md)")


def run(args):
    from sbmb.control.controllers import CONTROLLERS, NEEDS_ENCODER, make_controller
    from sbmb.fusion.registry import ESTIMATORS, make_bike_estimator
    from sbmb.logs.replay import compare, replay
    from sbmb.logs.settings import log_params, recorded, settings_source

    log = read_log(args.log)
    config_changes, filter_pairs, gain_changes = split_settings(args.set)
    params = log_params(log, args.config)
    if config_changes:
        params = params.replace(**config_changes)
    controller_name = args.controller or recorded(log, "controller", "--controller", CONTROLLERS)
    filter_name = args.filter or recorded(log, "filter", "--filter", ESTIMATORS)
    filter_settings = (dict(log.metadata.get("filter_settings")
                            or {}) if filter_name == log.metadata.get("filter") else {})
    if filter_pairs:
        from sbmb.commands.fuse import parse_settings

        filter_settings.update(parse_settings(filter_name, filter_pairs))
    gains = _gains(args, log, params, bool(config_changes or args.config))
    controller = make_controller(controller_name, params, gains)
    as_recorded = controller_name == log.metadata.get("controller") and not args.gains
    user_gains = dict(gain_changes)
    kept = set("controller." + key for key in user_gains)  # the user's --set wins over the recording
    if as_recorded:
        gain_changes = dict(log.metadata.get("controller_settings") or {}, **gain_changes)
    for key, value in gain_changes.items():
        set_gain(controller, controller_name, key, value)
    if user_gains and hasattr(controller, "k_lean"):
        _check_balance(controller, params, user_gains)  # what the recording ran is replayed as it ran
    applied = []
    on_change = _change_applier(controller_name, controller, params, kept, applied) if as_recorded else None
    calibration = None
    if args.calibration:
        from sbmb.calibration.apply import load_calibration

        calibration = load_calibration(args.calibration)
    try:
        estimator = make_bike_estimator(filter_name, params, **filter_settings)
    except (UserError, ValueError, TypeError) as exc:  # settings the log recorded: say where they came from
        if filter_pairs or filter_name != log.metadata.get("filter"):
            raise
        raise UserError("%s: the recorded filter_settings: %s" % (settings_source(log), exc)) from None
    rows = replay(log, params, estimator, controller, calibration, encoder=controller_name in NEEDS_ENCODER,
                  gains=gains, on_change=on_change)
    summary = {
        "log": args.log,
        "controller": controller_name,
        "filter": filter_name,
        "changes": args.set + (["--gains " + args.gains] if args.gains else [])
        + (["--config " + args.config] if args.config else []), "param_changes": len(applied),
        "recorded_rows": len(log.rows),
        "replayed_rows": len(rows),
        "recorded_stop": _stop(log.rows),
        "replayed_stop": _stop(rows),
        "compare": compare(log.rows, rows, COMPARED),
    }
    from sbmb.logs.meta import run_metadata

    meta = run_metadata("replay of %s" % args.log, params, controller_name, filter_name, gains,
                        filter_settings, calibration=args.calibration, controller_settings=gain_changes)
    written = [_write_csv(os.path.join(args.out, "replay.csv"), rows, meta)]
    if not args.no_plot:
        from sbmb.plots import plot_replay

        written.append(plot_replay(log, rows, os.path.join(args.out, "replay.png"), summary))
    summary["files"] = written
    print(json.dumps(summary, indent=2) if args.json else format_summary(summary), flush=True)
    if args.live is not None:
        names = {"log": args.log, "controller": controller_name, "filter": filter_name}
        show_live(rows, args.live, params, names, args.speed, wait_for_ctrl_c, args.live_token == "new",
                  args.live_clients)
    return 0


def _change_applier(controller_name, controller, params, kept, applied):
    """on_change(name, value) for sbmb.logs.replay: a recorded change into the replayed controller
    through the same tunables the run had (sbmb.live.registry); names in `kept` are left as set."""
    from sbmb.core.messages import Setpoint
    from sbmb.live.registry import controller_tunables

    # a setpoint of its own: the rows hold the target
    tunables, _ = controller_tunables(controller_name, controller, Setpoint(), params)

    def on_change(name, value):
        if name not in kept:
            tunables.get(name).apply(value)
            applied.append(name)

    return on_change


def show_live(rows, address, params, names, speed, wait, new_token=False, max_clients=DEFAULT_CLIENTS):
    """Serves the live view (sbmb.live; its /info: the configuration's limits, source "replay" and
    `names`) and plays rows into it paced by their time, `speed` times real time (0: at once); then
    `wait(server)` (the command: until Ctrl-C), and the server stops."""
    try:
        from sbmb.live.feed import TelemetryFeed, play
        from sbmb.live.session import DEFAULT_LIVE, parse_address, start_server, view_info
    except ImportError as exc:
        raise UserError("--live: the live view is not in this install (%s)" % exc) from None
    checks.number(speed, "--speed", lo=0.0)
    host, port = parse_address(address or DEFAULT_LIVE)
    feed = TelemetryFeed()
    server = start_server(host, port, feed, dict(view_info(params), source="replay", **names),
                          new_token=new_token, max_clients=max_clients, what="replay in the live view")
    try:
        play(feed, rows, speed=speed or None)
        wait(server)
    finally:
        server.stop()


def wait_for_ctrl_c(server):
    print("replay shown; Ctrl-C ends it", flush=True)
    try:
        while True:
            time.sleep(1.0)
    except KeyboardInterrupt:
        pass


def split_settings(pairs):
    """--set strings -> (config changes {section__key: value}, filter KEY=VALUE strings, gains {key:
    value})."""
    from sbmb.params import SCHEMA

    config, filt, gains = {}, [], {}
    for pair in pairs:
        key, sep, text = pair.partition("=")
        section, dot, name = key.strip().partition(".")
        if not sep or not dot or not name:
            raise ConfigError("--set %r: expected SECTION.KEY=VALUE" % pair)
        if section == "filter":
            filt.append("%s=%s" % (name, text))
        elif section in SCHEMA and name in SCHEMA[section]:
            config["%s__%s" % (section, name)] = _toml_value(text, pair)
        elif section == "controller":
            gains[name] = checks.parse_number(text, "--set %s" % pair)
        elif section in SCHEMA:
            raise ConfigError("--set %s: no key %s in [%s] (known: %s)"
                              % (pair, name, section, ", ".join(SCHEMA[section])))
        else:
            raise ConfigError("--set %s: unknown section %r (a configuration section: %s; or filter, "
                              "controller)" % (pair, section, ", ".join(SCHEMA)))
    return config, filt, gains


def _toml_value(text, pair):
    try:
        return tomllib.loads("v = " + text.strip())["v"]
    except tomllib.TOMLDecodeError:
        return text.strip()  # a bare word: a string value (checked by the configuration's schema)


GAIN_KEYS = {"pid": ("kp", "ki", "kd"), "lqr": ("k_lean", "k_rate", "k_wheel")}


def set_gain(controller, name, key, value):
    known = GAIN_KEYS["pid" if name == "pid" else "lqr"]
    if key not in known:
        raise ConfigError("--set controller.%s: %s has no such gain (known: %s; configuration keys: lqr_q, "
                          "lqr_r, fast_lqr_q)" % (key, name, ", ".join(known)))
    setattr(controller, key, value)


def _check_balance(controller, params, changes):
    """--set gains that cannot balance the believed model are refused, as at a run's load."""
    from sbmb.control.stability import standing_model, standing_refusal

    Ad, Bd = standing_model(params)
    K = [controller.k_lean, controller.k_rate, controller.k_wheel]
    named = ", ".join("controller.%s=%s"
                      % (k, changes[k]) for k in ("k_lean", "k_rate", "k_wheel") if k in changes)
    refusal = standing_refusal(Ad, Bd, K, 1.0 / params.loop.rate_hz, "--set " + named)
    if refusal:
        raise ConfigError(refusal)


def _gains(args, log, params, config_changed):
    """--gains as given (the question may be what another bike's gains would do, so another bike's
    model is allowed; gains that cannot balance this one are not), else the recorded gains, else those
    for the configuration (shipped when they fit, designed otherwise)."""
    from sbmb.control.gain_design import gains_for
    from sbmb.control.gains import check_gains_file, load_gains
    from sbmb.control.stability import check_gains_balance

    if args.gains:
        gains = load_gains(args.gains)
        check_gains_balance(gains, params, args.gains)
        return gains
    if config_changed or not log.metadata.get("gains"):
        return gains_for(params)
    from sbmb.logs.settings import settings_source

    return check_gains_file(log.metadata["gains"], "%s: the recorded gains" % settings_source(log))


def _stop(rows):
    for row in rows:
        if row.get("fault"):
            return "%s (t = %.2f s)" % (row["fault"], row["t_s"])
    return None


def _write_csv(path, rows, meta):
    """The replayed rows as a log of their own (with the settings they were made with)."""
    from sbmb.logs.sinks import open_log

    log = open_log(path, meta, flush_every=100)
    try:
        for row in rows:
            log.write(row)
    finally:
        log.close()
    return path


def format_summary(s):
    lines = ["sbmb replay: %s, %s controller, %s estimator%s"
             % (s["log"], s["controller"], s["filter"],
                ", " + " ".join(s["changes"]) if s["changes"] else ""),
             "  rows       %d replayed of %d recorded, %d recorded parameter change%s applied"
             % (s["replayed_rows"], s["recorded_rows"], s["param_changes"],
                "" if s["param_changes"] == 1 else "s")]
    for name, c in s["compare"].items():
        if c["rows"]:
            lines.append("  %-22s RMS diff %.3g, max %.3g, %d of %d rows identical"
                         % (name, c["rms_diff"], c["max_abs_diff"], c["equal_rows"], c["rows"]))
    lines.append("  stop       recorded: %s; replayed: %s"
                 % (s["recorded_stop"] or "none", s["replayed_stop"] or "none"))
    lines.append("  wrote      %s" % ", ".join(s["files"]))
    return "\n".join(lines)
