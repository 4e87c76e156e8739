"""POST /rc against a real server on a real socket, the page's port feeding the board's RC parser of a
real loop on the simulated riding bike: only the owner's page drives (token, own origin, own host);
only the drive characters pass (arming stays the Arm button, text lines the parameter panel); the
link's rate holds; a replay has nothing to drive; and a disarmed bike does not move for any of it."""

import json
import time

import pytest

from live_loop import SimLoop
from sbmb.live.arming import Arming
from sbmb.live.feed import TelemetryFeed
from sbmb.live.rc_input import BURST, MAX_CHARS, RATE_BYTES_S, PagePort
from sbmb.live.server import LiveServer
from test_access import EVIL, raw
from test_server import TOKEN, Live, get_json

WAIT_S = 60.0  # generous: the machine may be loaded; every wait is on a condition
OWN = {"Content-Type": "application/json", "Authorization": "Bearer " + TOKEN}


class Clock:
    """A hand-moved clock for the port's rate limit (real time would make the test a timing test)."""

    def __init__(self):
        self.t_s = 100.0

    def __call__(self):
        return self.t_s


class RcLive:
    """The riding sim loop, disarmed, with the page's port on its RC parser and a server with arming."""

    def __init__(self, now_s=time.monotonic):
        self.port = PagePort(now_s=now_s)
        self.loop = SimLoop("riding-lqr", riding=True, rc_sources=[self.port])
        self.loop.scripted_arm.cancel()  # no scripted arm: only a request arms it
        self.protocol = self.loop.board.commands.protocol
        self.feed = TelemetryFeed(rate_hz=25.0)
        self.loop.balance.sinks.append(self.feed)
        arming = Arming(self.loop.balance.request, self.loop.supervisor)
        self.server = LiveServer("127.0.0.1", 0, self.feed, {"source": "live", "board": "sim"}, None, arming,
                                 TOKEN, rc=self.port).start()
        self.url = self.server.url
        self.loop.run(200)  # past the calibration hold: disarmed, upright

    def rc(self, chars, headers=OWN):
        return get_json(self.url + "rc", "POST", {"chars": chars}, headers=headers)

    def close(self):
        self.loop.stop()
        self.server.stop()


@pytest.fixture
def stepped():
    """Stepped in virtual time by the test (loop.run), the port's rate on a hand-moved clock."""
    clock = Clock()
    s = RcLive(now_s=clock)
    s.clock = clock
    yield s
    s.close()


@pytest.fixture
def realtime():
    s = RcLive()
    s.loop.start_realtime()
    yield s
    s.close()


def nothing_driven(s):
    assert s.port.received == 0
    assert s.protocol.drive_fraction() == 0 and s.protocol.steer_deg == s.protocol.centre_deg


EVIL_HEADERS = [
    ("no token", {}, 401),
    ("wrong token", {"Authorization": "Bearer " + TOKEN[:-1] + "x"}, 401),
    ("another origin with the token", {"Origin": EVIL, "Authorization": "Bearer " + TOKEN}, 403),
    ("Origin null with the token", {"Origin": "null", "Authorization": "Bearer " + TOKEN}, 403),
    ("rebinding Host with the token", {"Host": "evil.example:PORT", "Origin": "http://evil.example:PORT",
                                       "Authorization": "Bearer " + TOKEN}, 403),
    ("rebinding Host 127.0.0.1.nip.io", {"Host": "127.0.0.1.nip.io:PORT", "Authorization": "Bearer " + TOKEN},
     403),
]


@pytest.mark.parametrize("label, headers, code", EVIL_HEADERS, ids=[e[0] for e in EVIL_HEADERS])
def test_post_rc_from_anyone_but_the_owners_page_is_refused_with_nothing_driven(stepped, label, headers,
                                                                                code):
    body = b'{"chars": "FG"}'
    head = {"Host": "127.0.0.1:PORT", "Content-Type": "application/json", "Content-Length": str(len(body))}
    head.update(headers)
    text = "POST /rc HTTP/1.1\r\n%s\r\n\r\n" % "\r\n".join("%s: %s" % kv for kv in head.items())
    status, answer = raw(stepped, text.encode(), body)
    assert status == code, answer
    assert TOKEN not in answer
    stepped.loop.run(5)  # periods pass: characters that got through would be parsed now
    nothing_driven(stepped)


def test_the_owners_page_drives_the_parser(stepped):
    code, answer = stepped.rc("FG", headers=dict(OWN, Origin=stepped.url.rstrip("/")))
    assert code == 200 and stepped.port.received == 2
    stepped.loop.run(2)
    assert (stepped.protocol.drive_fraction() == 1.0
            and stepped.protocol.steer_deg < stepped.protocol.centre_deg)
    code, answer = stepped.rc("S")  # the answer: the parser's state before the loop took the S
    assert code == 200 and answer["link_up"] is True and answer["drive"] == 1.0
    stepped.loop.run(2)
    assert stepped.protocol.drive_fraction() == 0


@pytest.mark.parametrize("chars, names", [
    ("X", "'X'"), ("x", "'x'"), ("FX", "chars[1] = 'X'"), ("Fx", "chars[1] = 'x'"),  # the arm gesture
    # text lines
    ("$k=1\n", "chars[0] = '$'"), ("F\n", "chars[1] = '\\n'"), ("set k_lean 840", "chars[0] = 's'"),
    ("", "expected a string"), (7, "expected a string"), (["F"], "expected a string"),
    ("F" * (MAX_CHARS + 1), "at most %d" % MAX_CHARS),
])
def test_arming_text_lines_and_other_characters_are_refused_with_400(stepped, chars, names):
    code, answer = stepped.rc(chars)
    assert code == 400 and names in answer["error"], answer
    stepped.loop.run(5)
    nothing_driven(stepped)
    assert stepped.loop.supervisor.state == "disarmed"


def test_a_body_without_chars_is_refused_with_400(stepped):
    for body in ({"char": "F"}, ["F"], None):
        code, answer = get_json(stepped.url + "rc", "POST", body, headers=OWN)
        assert code == 400 and "chars" in answer["error"], answer
    nothing_driven(stepped)


def test_over_960_characters_a_second_is_refused_with_429(stepped):
    per_char_s = 1.0 / RATE_BYTES_S
    accepted = 0
    while True:  # the burst, the clock standing still: BURST characters, then 429
        code, answer = stepped.rc("S" * MAX_CHARS)
        if code != 200:
            break
        accepted += MAX_CHARS
        stepped.loop.run(1)  # the loop takes what is queued: only the rate refuses
    assert code == 429 and "960 characters/s" in answer["error"], answer
    assert accepted == BURST and stepped.port.received == BURST
    # one character's time short of a request's worth: still refused
    stepped.clock.t_s += (MAX_CHARS - 1) * per_char_s
    assert stepped.rc("S" * MAX_CHARS)[0] == 429
    stepped.clock.t_s += 1.5 * per_char_s  # now over it: accepted
    assert stepped.rc("S" * MAX_CHARS)[0] == 200
    assert stepped.rc("S")[0] == 429  # nothing left until the clock moves on
    # a second of the link's rate, sent as it comes: every character taken
    stepped.loop.run(1)
    before = stepped.port.received
    for _ in range(int(RATE_BYTES_S) // MAX_CHARS):
        stepped.clock.t_s += MAX_CHARS * per_char_s
        assert stepped.rc("S" * MAX_CHARS)[0] == 200
        stepped.loop.run(1)
    assert stepped.port.received - before == int(RATE_BYTES_S) // MAX_CHARS * MAX_CHARS
    # twice the rate for the next second: about half of it refused
    refused = 0
    for _ in range(2 * int(RATE_BYTES_S) // MAX_CHARS):
        stepped.clock.t_s += MAX_CHARS * per_char_s / 2
        refused += stepped.rc("S" * MAX_CHARS)[0] == 429
        stepped.loop.run(1)
    assert refused == pytest.approx(int(RATE_BYTES_S) // MAX_CHARS, abs=2)


def test_a_replay_page_has_nothing_to_drive_409(tmp_path):
    replay = Live(tmp_path, with_tuner=False)  # what `sbmb replay --live` serves: no tuner, arming or RC
    try:
        code, answer = get_json(replay.url + "rc", "POST", {"chars": "F"}, headers=OWN)
        assert code == 409 and "no RC link" in answer["error"] and "replay" in answer["error"]
    finally:
        replay.close()


def resting(row):
    return row["drive_pwm"] in (0, None) and row["steer_deg"] == 0.0 and abs(row["true_speed_m_s"]) < 1e-3 \
        and abs(row["true_steer_deg"]) < 1e-3


def hold(s, chars, until, what):
    """Sends `chars` (the page's held keys) at the page's pace until until() holds; fails after WAIT_S."""
    deadline = time.monotonic() + WAIT_S
    while not until():
        assert time.monotonic() < deadline, "%s: not seen within %.0f s; last row %s" % (
            what, WAIT_S,
            json.dumps({k: s.loop.rows[-1].get(k) for k in ("t_s", "state", "drive_pwm", "steer_deg",
                                                            "true_speed_m_s")}))
        code, answer = s.rc(chars)
        assert code in (200, 429), answer
        time.sleep(0.05)


def test_drive_characters_while_disarmed_move_nothing_and_once_armed_they_do(realtime):
    s = realtime
    assert s.loop.supervisor.state == "disarmed"
    # full speed and a full left turn held, until the parser has them and 100 periods ran on them
    hold(s, "FG", lambda: s.protocol.drive_fraction() == 1.0
         and s.protocol.steer_deg <= s.protocol.centre_deg - 5,
         "the parser driving forward and steering left")
    held_from = len(s.loop.rows)
    hold(s, "FG", lambda: len(s.loop.rows) >= held_from + 100, "100 periods with the keys held")
    rows = s.loop.rows[held_from:]
    assert {r["state"] for r in rows} == {"disarmed"}
    assert all(resting(r) for r in rows), next(r for r in rows if not resting(r))
    assert s.protocol.drive_fraction() == 1.0  # still held: the parser drove, the loop did not
    # the same keys, armed through the supervisor: now the drive and the servo move (the check can fail)
    assert get_json(s.url + "arm", "POST", headers=OWN)[0] == 200
    hold(s, "F", lambda: any(r["state"] == "armed" and r["drive_pwm"] and r["true_speed_m_s"] > 0.05
                             for r in s.loop.rows[held_from:]), "armed: the drive moving the bike")
    hold(s, "G",
         lambda: any(r["state"] == "armed" and r["true_steer_deg"] < -1.0 for r in s.loop.rows[held_from:]),
         "armed: the servo steering left")
    hold(s, "S", lambda: s.protocol.drive_fraction() == 0, "stopped")
    assert get_json(s.url + "disarm", "POST", headers=OWN)[0] == 200
