"""Bring-up's later steps: the RC link, calibration and identification through their own commands
(`sbmb calibrate`, `sbmb identify`, run on the board file with the fixes so far)."""

import contextlib
import io
import json

from sbmb.bringup.result import Result, wait_s

RC_WAIT_S = 60.0  # for the owner to pair the phone and press a button


def check_rc_link(ctx):
    """A character from the phone's RC app through the board's Bluetooth link."""
    commands = ctx.board.commands
    if commands is None:
        return Result(True,
                      "no RC link on this board ([bluetooth] enabled = false, or none): nothing to check")
    protocol = commands.protocol
    before, unknown_before = protocol.bytes_seen, protocol.unknown_bytes
    ctx.person.do("rc_send",
                  "Connect the phone's RC app to the HC-05 (pair it first; PIN 1234 or 0000) and press "
                  "any button, e.g. stop.")
    clock = ctx.board.clock
    start = clock.now_us()
    events = []
    while protocol.bytes_seen == before and clock.now_us() - start < RC_WAIT_S * 1e6:
        events += [e for e in commands.poll() if e[0] != "link"]
        wait_s(ctx.board, 0.02)
    events += [e for e in commands.poll() if e[0] != "link"]
    waited = (clock.now_us() - start) * 1e-6
    if protocol.bytes_seen == before:
        return Result(False,
                      "nothing from the phone in %.0f s: is the app connected (the HC-05's LED blinks slowly "
                      "when paired)? Check the baud rate ([bluetooth] baud, the HC-05's default 9600) and "
                      "that HC-05 TXD goes to the board's RX" % waited)
    unknown = protocol.unknown_bytes - unknown_before
    what = ", ".join("%s %s" % (kind, value) for kind, value in events) or (
        "characters the RC protocol does not know: is the app in its car-controller mode?" if unknown else
        "a known command that changed nothing (e.g. stop while stopped)")
    return Result(True, "%d byte%s from the phone after %.1f s: %s" % (
        protocol.bytes_seen - before, "" if protocol.bytes_seen - before == 1 else "s", waited, what))


def run_command(argv):
    """(exit code, stdout) of `sbmb ARGV...` run in this process (its progress and questions on stderr)."""
    from sbmb.cli import main

    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        code = main(argv)
    return code, out.getvalue()


def check_calibration(ctx):
    """`sbmb calibrate gyro`, `accel` and `mag` on the board file with the fixes so far."""
    path = ctx.board_file()
    ctx.close_board()
    sensors = ["gyro", "accel"] + (["mag"] if ctx.has_magnetometer() else [])
    found = []
    for sensor, text in (("gyro", "Set the bike down and leave it still until the bar is full."),
                         ("accel",
                          "Hold the bike still in one orientation after another (upright, on each side, "
                          "nose down, nose up, upside down, and between), each for a second or two, as the "
                          "advice says."),
                         ("mag",
                          "Turn the bike slowly through every orientation, away from steel and magnets, "
                          "until the bar is full.")):
        if sensor not in sensors:
            continue
        ctx.person.say(text)
        argv = (["calibrate", sensor, "--board", path, "--out", ctx.calibration_path,
                 "--json"] + ctx.config_args)
        code, out = run_command(argv)
        if code != 0:
            return Result(False,
                          "sbmb %s exited %d (its message is above): calibrate again when it says what to "
                          "change" % (" ".join(argv[:2]), code), stop=True)
        found.append(_calibration_summary(sensor, json.loads(out)))
    return Result(True, "; ".join(found) + "; saved to %s" % ctx.calibration_path)


def _calibration_summary(sensor, report):
    q = report["quality"]
    if sensor == "gyro":
        return "gyro bias (%s) deg/s" % ", ".join("%+.3f" % (b * 57.29577951308232) for b in report["bias"])
    return "%s: norm spread %.2f %% -> %.2f %%, coverage %.0f %%" % (
        sensor, q["norm_spread_before_pct"], q["norm_spread_after_pct"], q["coverage_pct"])


def check_identify(ctx):
    """`sbmb identify` on the board file with the fixes so far: the bike's model and gains for it."""
    path = ctx.board_file()
    ctx.close_board()
    ctx.person.say("Identification: the bike balances by itself on its stand while its lean target moves a "
                   "little; keep a hand near, not on, the frame.")
    argv = (["identify", "--board", path, "--out", ctx.identified_path, "--json"] + ctx.config_args
            + (["--yes"] if ctx.yes else []) + list(ctx.identify_args))
    code, out = run_command(argv)
    if code != 0:
        return Result(False, "sbmb identify exited %d (its message is above)" % code)
    doc = json.loads(out)
    return Result(True,
                  "a = M g l / J = %.2f 1/s^2, B = (%s); the identified bike file is %s, with its gains "
                  "beside it (sbmb run --config %s --gains ...)" % (
                            doc["A"][1][0], ", ".join("%.3f" % b for b in doc["B"]), ctx.identified_path,
                            ctx.identified_path))
