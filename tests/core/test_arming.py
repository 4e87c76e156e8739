"""One arming entry point: every arm, disarm and reset (RC app, live page, script) is a request the
step serves with the supervisor's checks; a cancelled request never takes effect; the test stand's
privilege is a policy only a simulated board gets; the loop talks to the supervisor through its
documented interface only."""

import pytest

from sbmb.assembly import assemble
from sbmb.control.controllers import make_controller
from sbmb.control.gains import gains_for_run
from sbmb.control.ride import RideControl
from sbmb.core.arming import ARM, DISARM, RESET, SIM_TEST_STAND, Request
from sbmb.core.supervisor import ARMED, DISARMED, LOOP_INTERFACE
from sbmb.errors import ConfigError
from sbmb.fusion.registry import make_bike_estimator
from sbmb.hal.bluetooth import RcLink, RcProtocol
from sbmb.params import load_params
from sbmb.sim.board import SimBoard
from sbmb.sim.rides import ScriptedPort

PARAMS = load_params()
GAINS = gains_for_run(PARAMS)


def runner_on(board, **options):
    return assemble(PARAMS, board, make_controller("lqr-fast", PARAMS, GAINS),
                    make_bike_estimator("kalman2", PARAMS), GAINS, **options)


def held(lean_deg=0.0, **options):
    """A runner on the simulated bike held still by hand for good (the wheel free)."""
    return runner_on(SimBoard(PARAMS, lean_deg=lean_deg, hold_until_s=1e9), **options)


def test_a_request_is_answered_in_the_next_period_with_the_pre_arm_checks():
    runner = held()
    runner.run_for(0.5)
    early = runner.request(Request(ARM, "RC app"))
    assert early.answer is None  # nothing happens between periods
    runner.run_for(0.01)
    assert early.answer == "arm refused: still calibrating the gyro"
    runner.run_for(1.0)
    arm = runner.request(Request(ARM, "the live view"))
    runner.run_for(0.01)
    assert arm.answer == "" and runner.supervisor.state == ARMED
    disarm = runner.request(Request(DISARM, "RC app x"))
    runner.run_for(0.01)
    assert disarm.answer == "" and runner.supervisor.state == DISARMED
    runner.finish()


def test_a_cancelled_request_never_takes_effect():
    runner = held()
    runner.run_for(1.6)
    req = runner.request(Request(ARM, "the live view"))
    assert req.cancel() is True  # the asker gave up before the loop took it
    runner.run_for(0.5)
    assert req.answer is None and runner.supervisor.state == DISARMED
    taken = runner.request(Request(ARM, "the live view"))
    runner.run_for(0.01)
    assert taken.cancel() is False and runner.supervisor.state == ARMED  # too late: it was done
    runner.finish()


def test_a_scripted_request_waits_for_its_time_and_the_calibration():
    runner = held()
    req = runner.request(Request(ARM, "script", at_s=0.3))
    runner.run_for(1.2)  # the calibration ends at 1.0 s: t = 0.2 s from the release
    assert req.answer is None
    runner.run_for(0.11)
    assert req.answer == "" and runner.supervisor.armed_at_s == pytest.approx(0.3)
    runner.finish()


def test_the_test_stand_is_a_policy_not_a_name():
    tilted = held(lean_deg=6.0)
    tilted.run_for(1.6)
    named = tilted.request(Request(ARM, "test stand"))
    tilted.run_for(0.01)
    assert named.answer.startswith("arm refused: not upright")
    stand = held(lean_deg=6.0, arming=SIM_TEST_STAND)
    stand.run_for(1.6)
    req = stand.request(Request(ARM, "the live view"))
    stand.run_for(0.01)
    assert req.answer == ""


def test_only_a_simulated_board_may_have_the_test_stand():
    board = SimBoard(PARAMS)
    board.simulated = False  # as a board whose motors are real
    with pytest.raises(ConfigError, match="simulated boards only"):
        runner_on(board, arming=SIM_TEST_STAND)


def test_unknown_requests_are_refused_at_once():
    with pytest.raises(ValueError, match="unknown request"):
        Request("launch", "RC app")


class Spy:
    """The supervisor, recording every member the loop touches."""

    def __init__(self, inner):
        self.__dict__["_inner"], self.__dict__["used"] = inner, set()

    def __getattr__(self, name):
        self.used.add(name)
        return getattr(self._inner, name)


def test_the_loop_uses_only_the_supervisors_documented_interface():
    board = SimBoard(PARAMS, hold_until_s=1e9)  # held upright by hand: the RC app may arm it
    servo = PARAMS.steer_servo
    # The RC app: X X (arm), x (disarm), X X again, then silence (a lost link), as the app sends them.
    events = [(0.5, b"X"), (0.8, b"X"), (0.9, b"x"), (1.3, b"X"), (1.6, b"X"), (1.7, b"S")]
    board.commands = RcLink(ScriptedPort(board.clock, events, 1.0), board.clock,
                            RcProtocol(servo.min_angle_deg, servo.max_angle_deg, servo.centre_angle_deg))
    v_max, pwm_max = PARAMS.actuator.supply_voltage_v, PARAMS.actuator.pwm_max
    rows = []
    runner = runner_on(board, ride=RideControl(board, PARAMS, v_max, pwm_max), sinks=[type("Rows", (), {
        "write": lambda self, row: rows.append(row["event"])})()])
    spy = runner.balance.supervisor = Spy(runner.supervisor)
    runner.request(Request(RESET, "the live view"))
    runner.run(3.5)
    said = [e for e in rows if e]
    assert said[:5] == ["calibrated: disarmed, waiting to be armed", "armed by RC app", "disarmed: RC app x",
                        "armed by RC app", "failsafe rc_link_lost: RC link silent: drive off, bars straight, "
                                           "balancing on"]
    assert spy.used <= set(LOOP_INTERFACE), sorted(spy.used - set(LOOP_INTERFACE))
    assert {"serve", "update", "describe"} <= spy.used


def test_every_way_in_is_refused_by_the_same_pre_arm_checks():
    """The RC app's gesture, the live page, a script and the line protocol on a bike held at 6°: each
    arm is a request to the one entry point, refused for the same reason; the line protocol has no arm."""
    import threading

    from sbmb.live import line_commands
    from sbmb.live.arming import Arming

    board = SimBoard(PARAMS, lean_deg=6.0, hold_until_s=1e9)
    servo = PARAMS.steer_servo
    gesture = [(2.0, b"X"), (2.3, b"X")]  # the clock's time: 1 s of calibration, then 1.0 and 1.3 s
    board.commands = RcLink(ScriptedPort(board.clock, gesture), board.clock,
                            RcProtocol(servo.min_angle_deg, servo.max_angle_deg, servo.centre_angle_deg))
    v_max, pwm_max = PARAMS.actuator.supply_voltage_v, PARAMS.actuator.pwm_max
    runner = runner_on(board, ride=RideControl(board, PARAMS, v_max, pwm_max))
    submitted = []
    entry = runner.balance.request  # the one entry point, whoever asks (the RC app's events inside the step)
    runner.balance.request = lambda req: submitted.append(req.by) or entry(req)
    script = runner.request(Request(ARM, "script", at_s=0.8))
    runner.run_for(2.5)
    page = {}
    asking = threading.Thread(target=lambda: page.update(answer=Arming(runner.request, runner.supervisor)
                                                         .request("arm")))
    asking.start()
    while asking.is_alive():
        runner.run_for(0.01)
    replies = []
    line_commands.execute(None, "arm", replies.append)
    runner.finish()
    refusals = {m.split("(", 1)[1].split(")")[0]: m.split("): ", 1)[1]
                for _, _, m in runner.supervisor.events if m.startswith("arm refused (")}
    assert submitted == ["script", "RC app", "the live view"]
    assert set(refusals) == {"script", "RC app", "the live view"}
    assert {reason.split(":")[0] for reason in refusals.values()} == {"not upright"}  # the lean's noise aside
    assert script.answer == "arm refused: " + refusals["script"] and page["answer"][0] is False
    assert replies == ["error: 'arm': " + line_commands.USAGE]


def test_random_bytes_on_the_rc_link_never_arm_a_held_bike_and_the_gesture_always_does():
    """A seeded fuzz (sbmb.sim.rc_fuzz; `sbmb bench rc_fuzz` runs a million bytes): every pre-arm check
    passes, so only the RC parser stands between the random X bytes and an arm."""
    from sbmb.sim.rc_fuzz import held_bike_fuzz

    counts = held_bike_fuzz(PARAMS, seed=3, random_bytes=20000, gesture_every=5000)
    assert counts["x_bytes"] > 50  # one-byte arming would have had that many chances
    assert counts["random_arms"] == 0 and counts["gestures"] == 4 and counts["gesture_arms"] == 4
