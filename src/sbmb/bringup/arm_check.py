"""Bring-up's first arm: the balancing loop on the stand with its wheel limited to a fraction of the
PWM range (inside the loop: the controller and its wheel-speed estimate know the limit), armed for a
few seconds from a gentle release and disarmed again. At half the range the shipped bike recovers
about 1 deg (a full-range loop about 5): enough for a careful release, not enough to hurt."""

import os

from sbmb.bringup.result import Result

FIRST_ARM_PWM_FRACTION = 0.5  # of pwm_max (and of the supply voltage the controller may ask for)
FIRST_ARM_S = 3.0
STAND_LEAN_DEG = 5.0  # beyond this the stand, or the hand, is holding the bike, not the loop


class Rows:
    """A telemetry sink keeping the rows' time, state, lean, PWM, fault and event."""

    def __init__(self):
        self.rows = []

    def write(self, row):
        self.rows.append((row["t_s"], row["state"], row["lean_deg"], row["pwm"], row["fault"], row["event"]))


def check_first_arm(ctx):
    """Armed on the stand with the wheel at most FIRST_ARM_PWM_FRACTION of the range for FIRST_ARM_S."""
    from sbmb.boards import imu_identity
    from sbmb.control.gains import gains_for_run

    params = ctx.params
    limit = int(round(FIRST_ARM_PWM_FRACTION * params.actuator.pwm_max))
    path = ctx.board_file()
    calibration = None
    if os.path.exists(ctx.calibration_path):
        from sbmb.calibration.apply import load_calibration

        calibration = load_calibration(ctx.calibration_path, sensor=imu_identity(path))
    gains = gains_for_run(params, ctx.gains_path)
    board = ctx.board
    ctx.person.do("stand_arm",
                  "The first arm: the bike upright on its stand, the wheel guard on, one hand at the "
                  "seat. Hold it still and upright until the wheel starts (after %.0f s of gyro "
                  "calibration), then let go gently, the hand an inch away, ready to catch it."
                  % params.loop.calibration_s)
    if not ctx.person.consent("The loop will arm for %.0f s with the reaction wheel limited to PWM +-%d "
                              "(of %d), then disarm." % (FIRST_ARM_S, limit, params.actuator.pwm_max)):
        return Result(False, "not run: arming needs your go-ahead (--yes, or type yes)", stop=True)
    rows = Rows()
    try:
        run = first_arm_loop(board, params, gains, calibration, limit, rows)
    finally:
        board.wheel_motor.stop()
        ctx.close_board()
    armed = [r for r in rows.rows if r[1] == "armed"]
    refusals = sorted(set(r[5] for r in rows.rows if r[5] and "refused" in r[5]))
    if not armed:
        return Result(False, "the loop did not arm: %s" % (run["answer"] or "; ".join(refusals)
                                                          or run["reason"]), stop=True)
    worst = max(abs(r[2]) for r in armed)
    peak = max(abs(r[3]) for r in armed)
    at_limit = sum(1 for r in armed if abs(r[3]) >= limit)
    seen = ("armed %.2f s after the calibration for %.1f s: lean within %.1f deg, PWM up to %d of the +-%d "
            "allowed (at the limit in %d of %d periods)"
            % (armed[0][0], armed[-1][0] - armed[0][0], worst, peak, limit,
               at_limit, len(armed)))
    if run["fault"]:
        return Result(False, "%s; then %s" % (seen, run["reason"]),
                      stop=True)
    if worst > STAND_LEAN_DEG:
        return Result(False, seen + ": the bike leaned onto its stand; check the steps above", stop=True)
    return Result(True, seen + "; disarmed at the end, motors off")


def first_arm_loop(board, params, gains, calibration, pwm_limit, sinks):
    """The balancing loop on board (sbmb.assembly, the RIDER arming policy: every pre-arm check) with the
    wheel's range cut to pwm_limit, an arm requested for the end of its calibration hold, run for
    FIRST_ARM_S and disarmed; returns {"reason", "fault", "answer"} (the arm request's answer)."""
    from sbmb.assembly import assemble
    from sbmb.control.controllers import make_controller
    from sbmb.core.arming import ARM, RIDER, Request
    from sbmb.fusion.registry import make_bike_estimator

    controller = make_controller("lqr-fast", params, gains)
    runner = assemble(params, board, controller, make_bike_estimator("kalman2", params), gains, [sinks],
                      calibration, arming=RIDER, pwm_limit=pwm_limit)
    arm = runner.request(Request(ARM, "bring-up (first arm)", at_s=0.0))
    runner.run(FIRST_ARM_S)
    supervisor = runner.supervisor
    return {"reason": supervisor.reason, "fault": supervisor.fault, "answer": arm.answer}
