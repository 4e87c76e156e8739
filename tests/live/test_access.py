"""Only the owner can tune, arm or save: the audit's requests against a real server on a real socket,
fed by a real loop (running in real time, so that a request that got through would be applied), each
refused with nothing applied; the owner's requests (token, own origin) still tune and arm. The token
file (sbmb.live.token) and the Host / Origin rules (sbmb.live.access)."""

import json
import os
import socket
import stat

import pytest
from websockets.exceptions import InvalidStatus
from websockets.sync.client import connect

from live_loop import shipped_k
from sbmb.errors import UserError
from sbmb.live.access import own_names, refusal
from sbmb.live.http_request import Request
from sbmb.live.token import load_token, token_path
from test_server import TOKEN, Live, get_json

SIGN_FLIPPED = json.dumps({"name": "controller.k_lean", "value": -shipped_k()[0]}).encode()


@pytest.fixture
def running(tmp_path):
    """A Live server whose loop runs in real time, calibrated and disarmed (the test stand's arm undone)."""
    s = Live(tmp_path)
    s.loop.scripted_arm.cancel()  # no scripted arm: only a request can arm it
    s.loop.run(200)
    s.loop.start_realtime()
    yield s
    s.loop.stop()
    s.close()


def raw(live, head, body=b""):
    """Sends a raw request; returns (status, answer text)."""
    port = live.server.address[1]
    with socket.create_connection(("127.0.0.1", port), timeout=5) as sock:
        sock.sendall(head.replace(b"PORT", str(port).encode()) + body)
        data = b""
        while b"\r\n\r\n" not in data:
            chunk = sock.recv(65536)
            if not chunk:
                break
            data += chunk
    return int(data.split(b" ")[1]), data.decode("latin-1")


def nothing_applied(live):
    assert live.loop.supervisor.state == "disarmed"
    assert all(p["state"] == "saved" for p in live.tuner.list())
    assert live.loop.controller.k_lean == shipped_k()[0]
    assert not os.path.exists(live.tuner.overlay_path)


# The audit's requests: what a page on another site, a DNS-rebinding page or anyone on the network
# without the token sends. (label, method, path, headers, body, expected status)
EVIL = "http://evil.example"
AUDIT = [
    ("cross-origin simple POST /arm (text/plain)", "POST", "/arm",
     {"Origin": EVIL, "Content-Type": "text/plain"}, b"", 403),
    ("cross-origin form POST /params", "POST", "/params",
     {"Origin": EVIL, "Content-Type": "application/x-www-form-urlencoded"},
     b"name=controller.k_lean&value=840", 403),
    ("cross-origin POST /params with the token", "POST", "/params",
     {"Origin": EVIL, "Content-Type": "application/json", "Authorization": "Bearer " + TOKEN}, SIGN_FLIPPED,
     403),
    ("cross-origin POST /params/save with the token", "POST", "/params/save",
     {"Origin": EVIL, "Authorization": "Bearer " + TOKEN}, b"", 403),
    ("cross-origin POST /arm with the token", "POST", "/arm",
     {"Origin": EVIL, "Authorization": "Bearer " + TOKEN}, b"", 403),
    ("Origin null with the token", "POST", "/arm", {"Origin": "null", "Authorization": "Bearer " + TOKEN},
     b"", 403),
    ("rebinding POST /arm (Host evil.example)", "POST", "/arm",
     {"Host": "evil.example:PORT", "Origin": "http://evil.example:PORT", "Authorization": "Bearer " + TOKEN},
     b"", 403),
    ("rebinding POST /params (Host 127.0.0.1.nip.io)", "POST", "/params",
     {"Host": "127.0.0.1.nip.io:PORT", "Content-Type": "application/json",
      "Authorization": "Bearer " + TOKEN},
     SIGN_FLIPPED, 403),
    ("no token POST /arm", "POST", "/arm", {}, b"", 401),
    ("no token POST /params", "POST", "/params", {"Content-Type": "application/json"}, SIGN_FLIPPED, 401),
    ("no token POST /params/save", "POST", "/params/save", {}, b"", 401),
    ("wrong token POST /arm", "POST", "/arm", {"Authorization": "Bearer " + TOKEN[:-1] + "x"}, b"", 401),
    ("token in another scheme", "POST", "/arm", {"Authorization": "Basic " + TOKEN}, b"", 401),
    ("no token GET /params", "GET", "/params", {}, b"", 401),
    ("no token GET /info", "GET", "/info", {}, b"", 401),
    ("token twice in the query", "POST", "/arm?token=%s&token=%s" % (TOKEN, TOKEN), {}, b"", 401),
]


@pytest.mark.parametrize("label, method, path, headers, body, code", AUDIT, ids=[a[0] for a in AUDIT])
def test_the_audits_requests_are_refused_with_nothing_applied(running, label, method, path, headers, body,
                                                              code):
    head = {"Host": "127.0.0.1:PORT", "Content-Length": str(len(body))}
    head.update(headers)
    text = "%s %s HTTP/1.1\r\n%s\r\n\r\n" % (method, path, "\r\n".join("%s: %s" % kv for kv in head.items()))
    status, answer = raw(running, text.encode(), body)
    assert status == code, answer
    assert TOKEN not in answer
    running.loop.wait_periods(2)  # a request that got through would be applied now
    nothing_applied(running)


@pytest.mark.parametrize("headers, code", [
    ({"Origin": EVIL}, 403),                                           # another site's page
    ({"Origin": "http://localhost:1"}, 403),                          # another port is another origin
    ({}, 401),                                                         # no token
])
def test_a_websocket_from_another_origin_or_without_the_token_gets_no_telemetry(running, headers, code):
    url = running.ws_url if headers else running.ws_url.split("?")[0]
    with pytest.raises(InvalidStatus) as refused:
        connect(url, proxy=None, additional_headers=headers, open_timeout=5)
    assert refused.value.response.status_code == code
    assert running.server.clients == 0


def test_the_owners_page_still_tunes_and_arms(running):
    own = {"Content-Type": "application/json", "Authorization": "Bearer " + TOKEN,
           "Origin": running.url.rstrip("/")}
    code, answer = get_json(running.url + "params", "POST", {"name": "balance.target_deg", "value": 0.5},
                            headers=own)
    assert code == 200 and answer["value"] == 0.5
    assert get_json(running.url + "arm", "POST", headers=own) == (200, {"state": "armed", "message": "armed"})
    running.loop.wait_periods(2)
    assert running.loop.supervisor.state == "armed" and running.loop.balance.setpoint.lean_rad != 0.0
    code, answer = get_json(running.url + "params/save?token=" + TOKEN, "POST",
                            headers={"Origin": own["Origin"]})
    assert code == 200 and os.path.exists(answer["path"])
    # max_queue=None: the rows queued behind the first do not hold up the close handshake (10 s)
    with connect(running.ws_url, proxy=None, additional_headers={"Origin": own["Origin"]},
                 max_queue=None) as ws:
        assert json.loads(ws.recv(timeout=5))["t_s"] is not None


def test_the_token_is_kept_in_a_file_only_its_owner_reads(tmp_path, monkeypatch):
    monkeypatch.setenv("XDG_CONFIG_HOME", str(tmp_path))
    path = token_path()
    token = load_token()
    assert path == str(tmp_path / "sbmb" / "live-token") and stat.S_IMODE(os.stat(path).st_mode) == 0o600
    assert len(token) >= 22 and token.replace("-", "").replace("_", "").isalnum()  # >= 128 bits, URL-safe
    assert load_token() == token  # a bookmark survives the restart
    fresh = load_token(new=True)
    assert fresh != token and load_token() == fresh
    os.chmod(path, 0o644)
    with pytest.raises(UserError, match="readable by others.*--live-token new"):
        load_token()
    assert load_token(new=True) != fresh and stat.S_IMODE(os.stat(path).st_mode) == 0o600
    with open(path, "w") as f:
        f.write("not a token!\n")
    with pytest.raises(UserError, match="not a live view token"):
        load_token()


def host_request(host, origin=None, path="/info"):
    headers = {"host": host} if host is not None else {}
    if origin is not None:
        headers["origin"] = origin
    return Request("GET", path + "?token=" + TOKEN, "HTTP/1.1", headers)


@pytest.mark.parametrize("host, origin, allowed", [
    ("127.0.0.1:8765", None, True), ("localhost:8765", None, True), ("[::1]:8765", None, True),
    ("192.168.1.20:8765", "http://192.168.1.20:8765", True), ("10.0.0.5", "http://10.0.0.5:80", True),
    ("LOCALHOST:8765", "http://localhost:8765", True),
    ("evil.example:8765", None, False), ("localhost.evil.example:8765", None, False),
    ("127.0.0.1.nip.io", None, False),
    ("foo.localhost:8765", None, False), ("127.0.0.1:8765", "http://127.0.0.1:8766", False),
    ("127.0.0.1:8765", "https://127.0.0.1:8765", False), ("127.0.0.1:8765", "http://localhost:8765", False),
    ("127.0.0.1:8765", "http://127.0.0.1:8765/path", False),
])
def test_host_and_origin_rules(host, origin, allowed):
    refused = refusal(host_request(host, origin), TOKEN, {"localhost", "bike", "bike.local"}, lambda p: False)
    assert (refused is None) == allowed, refused
    if not allowed:
        assert refused.code == 403


def test_this_machines_own_name_is_a_host():
    name = socket.gethostname().lower().split(".")[0]
    names = own_names()
    for host in (name, name + ".local", "localhost"):
        assert refusal(host_request(host + ":8765"), TOKEN, names, lambda p: False) is None


def test_sbmb_run_live_prints_the_url_with_the_token_and_a_warning_off_loopback(tmp_path):
    import subprocess
    import sys

    sbmb = os.path.join(os.path.dirname(sys.executable), "sbmb")
    out = subprocess.run([sbmb, "run", "--board", "sim", "--live", "0.0.0.0:0", "--duration", "0.5",
                          "--live-token", "new", "--tunables", str(tmp_path / "t.toml"), "--log",
                          str(tmp_path / "r.csv")],
                         capture_output=True, text=True, timeout=60)
    assert out.returncode == 0, out.stderr
    token = open(token_path()).read().strip()
    assert ("live view: http://0.0.0.0:%s/?token=%s"
            % (out.stdout.split("0.0.0.0:")[1].split("/")[0], token) in out.stdout)
    warning = [line for line in out.stdout.splitlines() if "WARNING" in line]
    assert len(warning) == 1 and "anyone on this machine's networks" in warning[0] and token not in warning[0]
    for path in (tmp_path / "r.csv", tmp_path / "r.meta.json"):
        assert token not in open(path).read()
    assert token not in out.stderr


def audit_table(tmp):
    """Every audit request, the WebSocket ones and the owner's, against a real server and loop:
    [(label, status, what was applied)] (`python tests/live/test_access.py` prints it)."""
    from pathlib import Path

    live = Live(Path(tmp))
    live.loop.scripted_arm.cancel()
    live.loop.run(200)
    live.loop.start_realtime()
    rows = []

    def applied():
        changed = [p["name"] for p in live.tuner.list() if p["state"] != "saved"]
        state = [live.loop.supervisor.state] if live.loop.supervisor.state != "disarmed" else []
        saved = ["saved"] if os.path.exists(live.tuner.overlay_path) else []
        return ", ".join(state + changed + saved) or "nothing"
    try:
        for label, method, path, headers, body, _ in AUDIT:
            head = {"Host": "127.0.0.1:PORT", "Content-Length": str(len(body))}
            head.update(headers)
            fields = "\r\n".join("%s: %s" % kv for kv in head.items())
            status, _ = raw(live, ("%s %s HTTP/1.1\r\n%s\r\n\r\n" % (method, path, fields)).encode(), body)
            live.loop.wait_periods(2)
            rows.append((label, status, applied()))
        for label, headers, url in (("WebSocket from another origin", {"Origin": EVIL}, live.ws_url),
                                    ("WebSocket without the token", {}, live.ws_url.split("?")[0])):
            try:
                connect(url, proxy=None, additional_headers=headers, open_timeout=5).close()
                rows.append((label, 101, "telemetry sent"))
            except InvalidStatus as refused:
                rows.append((label, refused.response.status_code, "no telemetry"))
        own = {"Content-Type": "application/json", "Authorization": "Bearer " + TOKEN,
               "Origin": live.url.rstrip("/")}
        change = {"name": "balance.target_deg", "value": 0.5}
        code, _ = get_json(live.url + "params", "POST", change, headers=own)
        rows.append(("the owner's page: POST /params (token, own origin)", code, applied()))
        code, _ = get_json(live.url + "arm", "POST", headers=own)
        live.loop.wait_periods(2)
        rows.append(("the owner's page: POST /arm", code, applied()))
    finally:
        live.loop.stop()
        live.close()
    return rows


if __name__ == "__main__":
    import sys
    import tempfile

    with tempfile.TemporaryDirectory() as tmp:
        os.environ["XDG_CONFIG_HOME"] = tmp
        table = audit_table(tmp)
    if "--json" in sys.argv:
        print(json.dumps([{"request": label, "status": status, "applied": what}
                          for label, status, what in table]))
    else:
        for label, status, what in table:
            print("%-52s %d  applied: %s" % (label, status, what))
