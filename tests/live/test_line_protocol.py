"""The text-line protocol on the RC link: how lines mix with the RC-app characters, and `get`, `set`,
`save`, `list` from a terminal over a real pty into a running `sbmb run` loop."""

import math
import os
import re
import select
import time
import tomllib

import pytest

from live_loop import PARAMS, gains, shipped_k
from sbmb.commands.run import StopFlag, ride
from sbmb.control.controllers import make_controller
from sbmb.fusion.registry import make_bike_estimator
from sbmb.hal.bluetooth import LINE_MAX, RcLink, RcProtocol
from sbmb.live.session import RunSession
from sbmb.sim.board import SimBoard


def lines(events):
    return [v for kind, v in events if kind == "line"]


def test_a_line_is_text_between_rc_characters():
    rc = RcProtocol()
    events = rc.feed(b"5Fset controller.k_lean -1.5e2\r\nRlist\n", 0)
    assert lines(events) == ["set controller.k_lean -1.5e2", "list"]
    assert rc.speed == 0.5 and rc.direction == 1 and rc.steer_deg == 91.0  # 5, F, R acted
    assert rc.unknown_bytes == 0 and rc.line_errors == 0  # CR LF is one line end


def test_digits_and_lower_case_rc_characters_inside_a_line_are_text():
    rc = RcProtocol()
    rc.feed(b"W", 0)
    assert lines(rc.feed(b"set controller.kp 90 q w u v\n", 0)) == ["set controller.kp 90 q w u v"]
    assert rc.speed == 1.0 and rc.switches["front_lights"]  # neither "9", "q" nor "w" acted


@pytest.mark.parametrize("byte, check", [
    (b"S", lambda rc, events: rc.direction == 0),             # stop
    (b"D", lambda rc, events: rc.direction == 0),             # stop all
    (b"x", lambda rc, events: ("arm", False) in events),      # x (disarm) is never text
    (b"L", lambda rc, events: rc.steer_deg == 89.0),
])
def test_an_rc_command_in_the_middle_of_a_line_acts_and_drops_the_line(byte, check):
    rc = RcProtocol()
    rc.feed(b"FX", 0)
    events = rc.feed(b"set balance.target_deg 1" + byte + b"5\r\n", 0)
    assert lines(events) == [] and rc.line_errors == 1 and check(rc, events)
    assert rc.speed == 0.5  # the "5" after the abort is an RC character again


def test_a_line_too_long_is_dropped_to_its_end():
    rc = RcProtocol()
    events = rc.feed(b"set " + b"1" * LINE_MAX + b"\nget a\n", 0)
    assert lines(events) == ["get a"] and rc.line_errors == 1 and rc.speed == 1.0  # no "1" became 10 %


def test_an_unfinished_line_expires():
    rc = RcProtocol()
    rc.feed(b"s", 0)
    rc.feed(b"e", 500000)
    assert rc.feed(b"3", 1600000) == [] and rc.speed == 0.3 and rc.line_errors == 1


def test_get_set_save_list_from_a_terminal_reach_the_loop_and_the_overlay(pty_port, tmp_path, capsys):
    master, port = pty_port
    board = SimBoard(PARAMS, hold_until_s=PARAMS.loop.calibration_s)
    board.commands = RcLink(port, board.clock, RcProtocol())
    os.write(master,
             b"list\r\nset balance.target_deg 1.25\r\nget balance.target_deg\r\nset controller.k_lean 9e9\r\n"
             b"set lqr.q_lean 2000\r\nsave\r\nsave it\r\n")
    rows = []

    class Rows:
        def write(self, row):
            rows.append(dict(row))

    overlay = tmp_path / "tunables.toml"

    answered = bytearray()

    class UntilSaved(StopFlag):
        """Ends the loop once the save's answer is on the pty, or after 60 s of wall time: the redesign and
        the save run in the tuner's thread at the machine's pace while the simulated loop may run many
        times faster than real time."""

        deadline_s = time.monotonic() + 60.0

        @property
        def reason(self):
            if select.select([master], [], [], 0)[0]:
                answered.extend(os.read(master, 4096))
            return ("answered" if re.search(rb"saved [^\r]*\r\n", answered) else "no answer in 60 s"
                    if time.monotonic() > self.deadline_s else None)

        @reason.setter
        def reason(self, value):
            pass

    session = RunSession("lqr-fast", PARAMS, str(overlay))
    controller = make_controller("lqr-fast", PARAMS, gains())
    try:
        ride(board, PARAMS, make_bike_estimator("kalman2", PARAMS), controller, [Rows()],
             stop_flag=UntilSaved(), session=session)
    finally:
        session.close()
    answers = bytes(answered).decode().split("\r\n")
    n = len(session.tuner.tunables.names())
    assert answers[:n + 1][-1] == "ok %d parameters" % n
    assert answers[0].startswith("balance.target_deg = 0 deg (saved) [range -5..5]")
    rest = answers[n + 1:]
    assert rest[0].startswith("ok balance.target_deg = 1.25 deg (pending)")
    assert rest[1].startswith("balance.target_deg = 1.25 deg (pending)")
    assert rest[2].startswith("error: controller.k_lean: 9e+09 V/rad is out of range")
    assert rest[3].startswith("ok lqr.q_lean = 2000")
    assert rest[4].startswith("error: 'save it': use: list | get NAME")
    assert rest[5] == "saved %s" % overlay
    assert rows[-1]["target_deg"] == pytest.approx(1.25) and rows[0]["target_deg"] == 0.0
    data = tomllib.loads(overlay.read_text())
    assert data["balance"]["target_deg"] == 1.25 and data["lqr"]["q_lean"] == 2000.0
    assert (controller.k_lean == pytest.approx(data["controller"]["k_lean"])
            and controller.k_lean != shipped_k()[0])
    assert math.isfinite(controller.k_rate)
