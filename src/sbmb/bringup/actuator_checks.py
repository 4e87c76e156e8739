"""Bring-up's actuator steps: the reaction-wheel motor against the gyro, the drive motor's direction, and
the servo's direction, centre (trim) and travel, as the owner sees them. Nothing moves without the
owner's consent; every motor is stopped on every way out."""

import math

from sbmb.bringup.result import Result, StepFailed, record, wait_s
from sbmb.control.plant_constants import PlantConstants

WHEEL_PULSE_FRACTION = 0.25  # of pwm_max: about 1.5 V at the wheel of the 6 V bike
WHEEL_PULSE_S = 0.2
WHEEL_WATCH_S = 0.1          # after the pulse, while the frame still turns
MIN_REACTION_DEG_S = 2.0     # a reaction smaller than this, or than 6 noise sigmas, is not seen
DRIVE_PULSE_FRACTION = 0.3
DRIVE_PULSE_S = 0.5
SERVO_TEST_DEG = 15.0        # the direction check's swing
SERVO_SETTLE_S = 0.6         # a hobby servo crosses 60 deg in about 0.1-0.2 s; its rate limit may be lower
TRIM_FIRST_STEP_DEG = 4.0
TRIM_RESOLUTION_DEG = 0.25
TRIM_MAX_DEG = 25.0          # further off than this, move the horn on its splines instead
TRAVEL_STEP_DEG = 5.0


def _stopped(motor):
    try:
        motor.stop()
    except Exception:  # the next motor must still be stopped
        pass


def check_wheel_motor(ctx):
    """A short low pulse on the reaction wheel, the frame held loosely: its reaction on the gyro must have
    the sign of the model's input gain on the lean (B[1]), else [wheel_motor] reverse."""
    board, person, rate = ctx.board, ctx.person, ctx.rate_hz
    pwm = int(round(WHEEL_PULSE_FRACTION * ctx.params.actuator.pwm_max))
    expected = 1 if PlantConstants(ctx.params).letters()["e"] > 0 else -1
    person.do("stand_hold",
              "Put the bike upright on its stand, the wheel guard on. Hold the frame loosely at "
              "the seat with both hands, fingers away from the wheel, so that it can rock a little.")
    if not person.consent("The reaction wheel will get PWM %+d (of %d) for %.1f s: it jerks the frame a "
                          "little." % (pwm, ctx.params.actuator.pwm_max, WHEEL_PULSE_S)):
        return Result(False, "not run: the wheel pulse needs your go-ahead (--yes, or type yes)", stop=True)
    still = record(board, 0.3, rate)
    motor = board.wheel_motor
    try:
        motor.set_pwm(pwm)
        pulse = record(board, WHEEL_PULSE_S, rate)
        motor.stop()
        pulse += record(board, WHEEL_WATCH_S, rate)
    finally:
        _stopped(motor)
    n = len(still)
    bias = sum(s.gyr[0] for _, s in still) / n
    sigma = math.sqrt(sum((s.gyr[0] - bias) ** 2 for _, s in still) / n)
    rates = [s.gyr[0] - bias for _, s in pulse]
    peak = max(rates, key=abs)
    threshold = max(math.radians(MIN_REACTION_DEG_S), 6.0 * sigma)
    seen = "PWM %+d for %.1f s: the frame turned at up to %+.1f deg/s about body x (noise %.2f deg/s)" % (
        pwm, WHEEL_PULSE_S, math.degrees(peak), math.degrees(sigma))
    if abs(peak) < threshold:
        return Result(False, seen + ": no reaction seen. Does the wheel turn? Check the motor's supply, the "
                      "L293D's EN1,2 and 1A/2A, and hold the frame more loosely", stop=True)
    reverse = ctx.setting("wheel_motor", "reverse")
    if (1 if peak > 0 else -1) == expected:
        return Result(True, seen + ": the sign the model expects (a positive command leans the frame %s)"
                      % ("right" if expected > 0 else "left"))
    return Result(False, seen + ": the opposite of the model's sign, the motor runs backwards: [wheel_motor] "
                  "reverse = %s (or swap its leads)" % ("false" if reverse else "true"),
                  {"wheel_motor": {"reverse": not reverse}})


def check_drive_motor(ctx):
    """A pulse on the drive motor, the rear wheel lifted: the owner says which way it turned."""
    board, person = ctx.board, ctx.person
    motor = board.drive_motor
    if motor is None:
        return Result(True, "no drive motor on this board")
    pwm = int(round(DRIVE_PULSE_FRACTION * ctx.params.actuator.pwm_max))
    person.do("lift_rear", "Lift the rear wheel off the ground (the stand, or a hand under the frame), clear "
                           "of anything it could catch.")
    if not person.consent("The drive motor will get PWM %+d for %.1f s (forward)." % (pwm, DRIVE_PULSE_S)):
        return Result(False, "not run: the drive pulse needs your go-ahead (--yes, or type yes)")
    try:
        motor.set_pwm(pwm)
        wait_s(board, DRIVE_PULSE_S)
    finally:
        _stopped(motor)
    answer = person.ask("drive_turned", "Which way did the rear wheel turn?",
                        [("f", "forward, as when riding"), ("b", "backward"), ("n", "it did not turn")])
    reverse = ctx.setting("drive_motor", "reverse")
    if answer == "f":
        return Result(True, "PWM %+d turned the rear wheel forward" % pwm)
    if answer == "b":
        return Result(False,
                      "PWM %+d turned the rear wheel backward: [drive_motor] reverse = %s (or swap its "
                      "leads)" % (pwm, "false" if reverse else "true"),
                      {"drive_motor": {"reverse": not reverse}})
    return Result(False,
                  "PWM %+d did not turn the rear wheel: check the motor's supply and the L293D's EN3,4 and "
                  "3A/4A" % pwm)


def _servo(ctx):
    servo = ctx.board.steer_servo
    if servo is None:
        return None
    if not ctx.person.consent("The servo will turn the front wheel: keep fingers away from the fork and the "
                              "horn."):
        raise StepFailed("not run: moving the servo needs your go-ahead (--yes, or type yes)")
    return servo


def _move(ctx, servo, deg):
    """Commands the servo and waits until it got there (a rate-limited servo is updated meanwhile)."""
    servo.set_angle_deg(deg)
    board = ctx.board
    update = getattr(servo, "update", None)
    for _ in range(int(SERVO_SETTLE_S / 0.02)):
        wait_s(board, 0.02)
        if update is not None:
            update()


def check_servo_direction(ctx):
    """Centre, then 15 deg to the right: the owner says which way the front wheel moved."""
    servo = _servo(ctx)
    if servo is None:
        return Result(True, "no steering servo on this board")
    cfg = ctx.section("steer_servo")
    centre = cfg["centre_deg"]
    target = min(cfg["max_deg"], centre + SERVO_TEST_DEG)
    _move(ctx, servo, centre)
    ctx.person.do("watch_bars", "Watch the front wheel: it will turn a little.")
    _move(ctx, servo, target)
    answer = ctx.person.ask("steer_moved", "Which way did the front wheel turn (seen from the rider's seat)?",
                            [("r", "right"), ("l", "left"), ("n", "it did not move")])
    _move(ctx, servo, centre)
    if answer == "r":
        return Result(True, "%.0f -> %.0f deg turned the front wheel right" % (centre, target))
    if answer == "l":
        return Result(False, "%.0f -> %.0f deg turned the front wheel left: [steer_servo] reverse = %s"
                      % (centre, target, "false" if cfg["reverse"] else "true"),
                      {"steer_servo": {"reverse": not cfg["reverse"]}})
    return Result(False,
                  "%.0f -> %.0f deg did not move the front wheel: check the servo's signal wire, its 5 V "
                  "supply and the horn's screw" % (centre, target), stop=True)


def _horn_command(cfg, horn_deg):
    """The command that puts the horn at horn_deg under the board file's centre and reverse."""
    return 2.0 * cfg["centre_deg"] - horn_deg if cfg["reverse"] else horn_deg


def check_servo_centre(ctx):
    """The horn angle at which the front wheel is straight, by halving steps from the owner's answers."""
    servo = _servo(ctx)
    if servo is None:
        return Result(True, "no steering servo on this board")
    cfg = ctx.section("steer_servo")
    centre = cfg["centre_deg"]
    sign = -1.0 if cfg["reverse"] else 1.0  # the horn's direction that turns the bars right
    horn, step, last, asked = centre, TRIM_FIRST_STEP_DEG, None, 0
    while True:
        _move(ctx, servo, _horn_command(cfg, horn))
        answer = ctx.person.ask("steer_straight", "Is the front wheel straight (in line with the frame)?",
                                [("s", "straight"), ("l", "it points left"), ("r", "it points right")])
        asked += 1
        if answer == "s" or step < TRIM_RESOLUTION_DEG or asked > 40:
            break
        if last is not None and answer != last:
            step /= 2.0
        last = answer
        horn += (-sign if answer == "r" else sign) * step
        if abs(horn - centre) > TRIM_MAX_DEG:
            _move(ctx, servo, centre)
            return Result(False, "the front wheel is still not straight %.0f deg from centre_deg %.1f: take "
                          "the horn off and put it back on the splines nearest straight, then run this step "
                          "again" % (TRIM_MAX_DEG, centre), stop=True)
    horn = round(horn / TRIM_RESOLUTION_DEG) * TRIM_RESOLUTION_DEG
    _move(ctx, servo, _horn_command(cfg, horn))
    if abs(horn - centre) < TRIM_RESOLUTION_DEG:
        return Result(True, "the front wheel is straight at centre_deg %.2f (%d answers)" % (centre, asked))
    fix = {"centre_deg": horn}
    shift = horn - centre
    if not cfg["min_deg"] <= horn <= cfg["max_deg"]:  # the limits move with it (the travel step checks them)
        fix.update(min_deg=cfg["min_deg"] + shift, max_deg=cfg["max_deg"] + shift)
    return Result(False, "the front wheel is straight with the horn at %.2f deg, not at centre_deg %.2f (%d "
                  "answers): [steer_servo] centre_deg = %.2f" % (horn, centre, asked, horn),
                  {"steer_servo": fix})


def check_servo_travel(ctx):
    """From straight towards each limit in 5 deg steps: where the owner says the bars stop or strain, the
    limit comes in to the last free angle."""
    servo = _servo(ctx)
    if servo is None:
        return Result(True, "no steering servo on this board")
    cfg = ctx.section("steer_servo")
    centre = cfg["centre_deg"]
    found, fix = [], {}
    for key, side, name in (("max_deg", 1.0, "right"), ("min_deg", -1.0, "left")):
        limit = cfg[key]
        angle = centre
        while (limit - angle) * side > 1e-9:
            target = angle + side * TRAVEL_STEP_DEG
            target = min(target, limit) if side > 0 else max(target, limit)
            _move(ctx, servo, target)
            answer = ctx.person.ask("steer_free",
                                    "Does the front wheel still turn freely (not at its stop, the servo "
                                    "not straining or buzzing)?", [("y", "yes"), ("n", "no")])
            if answer == "n":
                fix[key] = angle
                break
            angle = target
        found.append("%s to %.1f deg%s"
                     % (name, angle, "" if key not in fix else " (stops before %.1f)" % limit))
        _move(ctx, servo, centre)
    if not fix:
        return Result(True, "the front wheel turns freely %s" % " and ".join(found))
    return Result(False, "the front wheel turns freely only %s: [steer_servo] %s"
                  % (" and ".join(found), ", ".join("%s = %.1f" % kv for kv in sorted(fix.items()))),
                  {"steer_servo": fix})
