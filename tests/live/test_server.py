"""The live view's server: HTTP endpoints and the WebSocket, with an independent client (`websockets`),
fed by a real balancing loop on the simulated board; the feed's decimation."""

import json
import os
import re
import socket
import time
import tomllib
import urllib.error
import urllib.request

import pytest
from websockets.sync.client import connect

from live_loop import PARAMS, SimLoop, shipped_k
from sbmb.live.arming import Arming
from sbmb.live.feed import TelemetryFeed, play
from sbmb.live.registry import controller_tunables
from sbmb.live.server import STATIC_DIR, LiveServer
from sbmb.live.tuning import Tuner

TOKEN = "t0k3n-for-the-tests_0123456789abcdef"
# What every /ws row carries.
ISSUE_FIELDS = ("t_s", "state", "lean_deg", "lean_rate_deg_s", "target_deg", "pwm", "voltage_v",
                "wheel_speed_rad_s", "steer_deg", "speed_m_s", "lateness_us", "fault", "qw", "qx", "qy", "qz")


class Live:
    """A SimLoop with a feed among its sinks and a server on a free port."""

    def __init__(self, tmp_path, with_tuner=True):
        self.loop = SimLoop()
        self.feed = TelemetryFeed(rate_hz=25.0)
        self.loop.balance.sinks.append(self.feed)
        tunables, redesign = controller_tunables("lqr-fast", self.loop.controller, self.loop.balance.setpoint,
                                                 PARAMS)
        self.tuner = (Tuner(tunables, self.loop.balance.post, str(tmp_path / "tunables.toml"),
                            redesign) if with_tuner else None)
        arming = Arming(self.loop.balance.request, self.loop.supervisor) if with_tuner else None
        self.server = LiveServer("127.0.0.1", 0, self.feed, {"source": "live" if with_tuner else "replay"},
                                 self.tuner, arming, TOKEN).start()
        self.url = self.server.url
        self.ws_url = self.url.replace("http", "ws") + "ws?token=" + TOKEN

    def close(self):
        self.server.stop()
        if self.tuner is not None:
            self.tuner.close()


@pytest.fixture
def live(tmp_path):
    s = Live(tmp_path)
    yield s
    s.close()


OPENER = urllib.request.build_opener(urllib.request.ProxyHandler({}))


def request(url, method="GET", body=None, raw=None, headers=None):
    """(status, content type, body) of a request with the token (`headers` replace the default ones)."""
    data = raw if raw is not None else (json.dumps(body).encode() if body is not None else None)
    if data is None and method == "POST":
        data = b""
    if headers is None:
        headers = {"Content-Type": "application/json", "Authorization": "Bearer " + TOKEN}
    req = urllib.request.Request(url, data=data, method=method, headers=headers)
    try:
        with OPENER.open(req, timeout=5) as r:
            return r.status, r.headers.get("Content-Type"), r.read()
    except urllib.error.HTTPError as e:
        return e.code, e.headers.get("Content-Type"), e.read()


def get_json(url, method="GET", body=None, raw=None, headers=None):
    code, ctype, data = request(url, method, body, raw, headers)
    assert ctype == "application/json"
    return code, json.loads(data)


def test_the_page_and_its_files_are_served(live):
    code, ctype, page = request(live.url)
    assert code == 200 and ctype.startswith("text/html") and b"/static/app.js" in page
    for name, kind in (("app.js", "text/javascript"), ("charts.js", "text/javascript"),
                       ("style.css", "text/css")):
        code, ctype, data = request(live.url + "static/" + name)
        assert code == 200 and ctype.startswith(kind) and len(data) > 500
    for name in os.listdir(STATIC_DIR):  # the bike has no internet: nothing is fetched from elsewhere
        assert (not re.search(rb"(https?:)?//[a-z0-9.-]+\.[a-z]{2,}/",
                              request(live.url + "static/" + name)[2])), name
    assert request(live.url + "static/../server.py")[0] == 404
    assert get_json(live.url + "nothing")[0] == 404


def test_parameters_round_trip_through_the_loop(live):
    code, params = get_json(live.url + "params")
    assert (code == 200
            and {p["name"] for p in params} >= {"balance.target_deg", "controller.k_lean", "lqr.q_lean"})
    assert all(set(p) >= {"name", "value", "unit", "min", "max", "state"}
               and p["state"] == "saved" for p in params)
    code, answer = get_json(live.url + "params", "POST", {"name": "balance.target_deg", "value": 0.75})
    assert code == 200 and answer["state"] == "pending" and answer["value"] == 0.75
    live.loop.run(1)
    assert live.loop.rows[-1]["target_deg"] == pytest.approx(0.75)
    target = {p["name"]: p for p in get_json(live.url + "params")[1]}["balance.target_deg"]
    assert target["state"] == "applied" and target["applied_value"] == 0.75
    code, answer = get_json(live.url + "params/save", "POST")
    assert code == 200 and tomllib.loads(open(answer["path"]).read())["balance"]["target_deg"] == 0.75
    assert {p["name"]: p for p in get_json(live.url + "params")[1]}["balance.target_deg"]["state"] == "saved"
    get_json(live.url + "params", "POST", {"name": "controller.k_rate", "value": -30})
    live.loop.run(1)
    code, answer = get_json(live.url + "params/revert", "POST")
    assert code == 200 and answer == {"reverted": 1}
    live.loop.run(1)
    assert live.loop.controller.k_rate == shipped_k()[1]


@pytest.mark.parametrize("body, raw, reason", [
    ({"name": "controller.k_lean", "value": 1e7}, None,
     "controller.k_lean: 1e+07 V/rad is out of range [-50000, 50000]"),
    ({"name": "controller.k_lean", "value": "-300"}, None,
     "controller.k_lean: expected a number, got '-300'"),
    ({"name": "controller.k_lean", "value": True}, None, "expected a number, got True"),
    ({"name": "controller.k_lean", "value": None}, None, "expected a number, got None"),
    ({"name": "controller.k_yaw", "value": 1}, None, "unknown parameter 'controller.k_yaw'"),
    ({"name": 5, "value": 1}, None, "name: expected a string"),
    ({"value": 1}, None, 'expected a JSON object {"name": ..., "value": ...}'),
    (None, b"name=controller.k_lean", "request body is not JSON"),
    (None, b'{"name": "controller.k_lean", "value": NaN}', "expected a finite number"),
])
def test_bad_parameter_requests_are_400_with_the_reason(live, body, raw, reason):
    code, answer = get_json(live.url + "params", "POST", body, raw)
    assert code == 400 and reason in answer["error"]
    assert all(p["state"] == "saved" for p in get_json(live.url + "params")[1])


def test_arming_goes_through_the_supervisor(live):
    live.loop.run(200)  # calibrated and upright, disarmed
    live.loop.start_realtime()  # someone has to answer the posted requests
    try:
        answers = [get_json(live.url + action, "POST") for action in ("arm", "disarm", "disarm", "reset")]
    finally:
        live.loop.stop()
    assert answers[0] == (200, {"state": "armed", "message": "armed"})
    assert answers[1] == (200, {"state": "disarmed", "message": "disarmed"})
    assert answers[2] == (409, {"state": "disarmed", "message": "not armed (disarmed)"})
    assert answers[3] == (409, {"state": "disarmed", "message": "no fault to reset (disarmed)"})
    assert get_json(live.url + "rearm", "POST")[0] == 404


def test_a_replay_serves_rows_but_no_parameters(tmp_path):
    s = Live(tmp_path, with_tuner=False)
    try:
        play(s.feed, [{"t_s": i * 0.04, "state": "armed", "lean_deg": 0.1 * i} for i in range(50)],
             speed=None)
        assert get_json(s.url + "params") == (200, [])
        for path in ("params", "params/save", "params/revert", "arm", "reset"):
            code, answer = get_json(s.url + path, "POST", {"name": "controller.k_lean", "value": 1})
            assert code == 409 and "replay" in answer["error"]
        with connect(s.ws_url, proxy=None) as ws:
            rows = [json.loads(ws.recv(timeout=5)) for _ in range(50)]
        assert [r["lean_deg"] for r in rows] == pytest.approx([0.1 * i for i in range(50)])
    finally:
        s.close()


def test_websocket_streams_the_loops_rows_at_25_hz_with_the_issue_fields(live):
    live.loop.run(300)  # 3 s of loop time buffered before the client connects
    with connect(live.ws_url, proxy=None) as ws:
        rows = [json.loads(ws.recv(timeout=5)) for _ in range(len(live.feed.since(0)))]
        live.loop.run(100)  # 1 s more while connected
        rows += [json.loads(ws.recv(timeout=5)) for _ in range(25)]
        ws.ping().wait(5)
    t = [r["t_s"] for r in rows]
    assert t == sorted(t) and t[0] == pytest.approx(-PARAMS.loop.calibration_s)
    assert max(b - a for a, b in zip(t, t[1:])) <= 0.1 + 1e-9  # at least 10 Hz in the loop's own time
    assert [b - a for a, b in zip(t, t[1:])] == pytest.approx([0.04] * (len(t) - 1), abs=1e-6)
    assert t[-1] == pytest.approx(live.loop.rows[-1]["t_s"], abs=0.04)
    missing = [f for f in ISSUE_FIELDS if f not in rows[-1]]
    assert not missing, "rows lack %s" % missing
    kept = {round(r["t_s"], 6): r for r in live.loop.rows}  # t_s goes out to the microsecond
    assert all(r["lean_deg"] == pytest.approx(kept[r["t_s"]]["lean_deg"], rel=1e-6, abs=1e-9) for r in rows)


def test_websocket_frames_of_every_length_and_the_close_handshake(live):
    for i, size in enumerate((10, 200, 70000)):
        live.feed.write({"t_s": float(i), "state": "armed", "fault": "x" * size})
    with connect(live.ws_url, proxy=None) as ws:
        assert [len(json.loads(ws.recv(timeout=5))["fault"]) for _ in range(3)] == [10, 200, 70000]
    assert live.server.bytes_sent > 70000


def test_a_client_that_does_not_read_is_not_waited_for(live):
    """The hub never blocks on a socket: a stuck client is dropped (it falls behind the kept rows, or
    takes nothing for STUCK_S) while another gets every row, the newest included."""
    stuck = socket.create_connection(("127.0.0.1", live.server.address[1]))
    stuck.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4096)
    stuck.sendall(b"GET /ws?token=%s HTTP/1.1\r\nHost: 127.0.0.1\r\nUpgrade: websocket\r\nConnection: "
                  b"Upgrade\r\nSec-WebSocket-Key: dGhlIHNhbXBsZSBub25jZQ==\r\nSec-WebSocket-Version: "
                  b"13\r\n\r\n" % TOKEN.encode())
    wait_until(lambda: live.server.clients == 1, "the stuck client in the hub")
    for i in range(600):  # 12 MB: more than the stuck socket's buffers take, more than the feed keeps
        live.feed.write({"t_s": i * 0.04, "state": "armed", "fault": "y" * 20000})
    with connect(live.ws_url, proxy=None, max_queue=None) as ws:
        got = [json.loads(ws.recv(timeout=10))["t_s"]]
        while got[-1] < 599 * 0.04 - 1e-9:
            got.append(json.loads(ws.recv(timeout=10))["t_s"])
        assert got == sorted(set(got)) and len(got) >= live.feed.keep  # in order, the newest, no repeats
        wait_until(lambda: live.server.clients == 1, "the stuck client dropped")  # within STUCK_S
        assert live.server.clients == 1  # the stuck one is gone, this one streams on
    stuck.close()


def wait_until(done, what, timeout_s=60.0):
    deadline = time.monotonic() + timeout_s
    while not done():
        assert time.monotonic() < deadline, "%s: not within %.0f s" % (what, timeout_s)
        time.sleep(0.01)


def test_the_feed_keeps_one_row_per_period_of_the_rows_own_time_and_every_state_change():
    feed = TelemetryFeed(rate_hz=25.0, keep=1000)
    for i in range(300):  # 100 Hz: calibrating, armed at t = 0, stopped at t = 1.05 s
        feed.write({"t_s": round(i * 0.01 - 1.0, 9),
                    "state": "calibrating" if i < 100 else "armed" if i < 205 else "stopped",
                    "fault": "" if i < 205 else "fell", "wheel_speed_est_rad_s": 2.0})
    kept = [r for _, r in feed.since(0)]
    grid = [round(-1.0 + 0.04 * k, 9) for k in range(75)]
    assert [r["t_s"] for r in kept] == pytest.approx(sorted(grid + [1.05]), abs=1e-9)
    assert [r["state"] for r in kept if r["t_s"] >= 1.05][:1] == ["stopped"]
    assert all(r["wheel_speed_rad_s"] == 2.0 for r in kept)  # the issue's name for the wheel speed
    last = feed.last_seq
    feed.write({"t_s": -1.0, "state": "calibrating"})  # a new run: time went back
    assert [r["t_s"] for _, r in feed.since(last)] == [-1.0]


def test_the_feed_buffer_is_bounded():
    feed = TelemetryFeed(rate_hz=100.0, keep=50)
    for i in range(500):
        feed.write({"t_s": i * 0.01})
    items = feed.since(0)
    assert len(items) == 50 and items[-1][0] == 500 and items[0][0] == 451


def test_play_paces_rows_by_their_time():
    now = [100.0]
    waits = []

    def sleep(s):
        waits.append(round(s, 9))
        now[0] += s

    feed = TelemetryFeed(rate_hz=1000.0)
    play(feed, [{"t_s": t} for t in (0.0, 0.5, 0.5, 2.0)], speed=2.0, sleep=sleep, now=lambda: now[0])
    assert waits == [0.25, 0.75] and [r["t_s"] for _, r in feed.since(0)] == [0.0, 0.5, 2.0]
