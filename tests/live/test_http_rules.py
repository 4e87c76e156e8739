"""HTTP and WebSocket by the book, on a real server over real sockets with a raw client: what a request
or a frame that breaks the rules gets (RFC 9112 for the requests, RFC 6455 sections 4 and 5 for the
WebSocket), that nothing is applied, and the caps and time limits that keep a client from holding the
server."""

import json
import select
import socket
import threading
import time

import pytest

from raw_client import (WAIT_S, after_handshake, client_frame, close_code, exchange, handshake, read_all,
                        server_frames, status)
from sbmb.live import http_request, server as server_module
from test_server import TOKEN, Live

AUTH = b"Authorization: Bearer " + TOKEN.encode() + b"\r\n"
SIGN_FLIPPED = b'{"name": "controller.k_lean", "value": 840}'


@pytest.fixture
def live(tmp_path):
    s = Live(tmp_path)
    s.port = s.server.address[1]
    yield s
    s.close()


def post(path, body, extra=b"", ctype=b"application/json"):
    return (b"POST " + path + b" HTTP/1.1\r\nHost: 127.0.0.1\r\n" + AUTH + b"Content-Type: " + ctype + b"\r\n"
            + extra + b"\r\n" + body)


def nothing_applied(live):
    assert all(p["state"] == "saved" and p["value"] == p["saved_value"] for p in live.tuner.list())


@pytest.mark.parametrize("extra, code", [
    (b"", 400),                                               # no Content-Length
    (b"Content-Length: -1\r\n", 400), (b"Content-Length: -5\r\n", 400), (b"Content-Length: abc\r\n", 400),
    (b"Content-Length: +44\r\n", 400), (b"Content-Length: 4.4e1\r\n", 400),
    (b"Content-Length: 0x2c\r\n", 400), (b"Content-Length: 44\r\nContent-Length: 44\r\n", 400),
    (b"Content-Length: 100000000\r\n", 413), (b"Content-Length: 99999999999999999999999\r\n", 400),
    (b"Transfer-Encoding: chunked\r\n", 501), (b"Content-Length: 44\r\nTransfer-Encoding: chunked\r\n", 501),
])
def test_a_bad_content_length_is_refused_and_nothing_applied(live, extra, code):
    answer = exchange(live.port, post(b"/params", SIGN_FLIPPED, extra))
    assert status(answer) == code and b"Connection: close" in answer
    live.loop.run(2)
    nothing_applied(live)


def test_a_body_over_the_limit_is_refused_before_it_is_read(live):
    with socket.create_connection(("127.0.0.1", live.port), timeout=5) as sock:
        sock.sendall(post(b"/params", b"", b"Content-Length: %d\r\n" % (100 << 20)))
        assert status(sock.recv(65536)) == 413  # answered with none of the 100 MB sent


def wait_until(done, what):
    deadline = time.monotonic() + WAIT_S
    while not done():
        assert time.monotonic() < deadline, "%s: not within %.0f s" % (what, WAIT_S)
        time.sleep(0.01)


def test_a_short_body_times_out_with_408(live, monkeypatch):
    monkeypatch.setattr(http_request, "REQUEST_TIMEOUT_S", 1.0)  # the client waits far longer for the 408
    answer = exchange(live.port,
                      post(b"/params", SIGN_FLIPPED[:20], b"Content-Length: %d\r\n" % len(SIGN_FLIPPED)),
                      half_close=False)
    assert status(answer) == 408 and b"did not arrive within 1 s" in answer
    nothing_applied(live)


def test_a_client_dripping_its_head_cannot_hold_a_thread(live, monkeypatch):
    """A byte every 50 ms, never the head's end: the 408 comes while the client still drips (the time
    limit is on the whole request, not between bytes)."""
    monkeypatch.setattr(http_request, "REQUEST_TIMEOUT_S", 0.6)
    with socket.create_connection(("127.0.0.1", live.port), timeout=WAIT_S) as sock:
        answer = b""
        for byte in b"GET /info HTTP/1.1\r\nHost: 127.0.0.1\r\nX-Slow: " + b"a" * 600:  # 30 s of it
            try:
                sock.send(bytes([byte]))
            except OSError:
                break
            if select.select([sock], [], [], 0.05)[0]:
                break
        else:
            raise AssertionError("no answer while the client dripped its head for 30 s")
        answer = sock.recv(65536)
    assert status(answer) == 408


@pytest.mark.parametrize("depth, code", [(3000, 400), (5, 400), (1, 200)])
def test_json_nested_beyond_a_small_depth_is_400(live, depth, code):
    if depth == 1:
        body = b'{"name": "balance.target_deg", "value": 0.25}'
    else:
        body = b'{"name": "controller.k_lean", "value": ' + b"[" * depth + b"]" * depth + b"}"
    answer = exchange(live.port, post(b"/params", body, b"Content-Length: %d\r\n" % len(body)))
    assert status(answer) == code, answer
    if code == 400:
        assert b"nests deeper than 4" in answer
        nothing_applied(live)


@pytest.mark.parametrize("ctype",
                         [b"text/plain", b"application/x-www-form-urlencoded", b"multipart/form-data"])
def test_a_body_that_is_not_json_by_its_type_is_415(live, ctype):
    answer = exchange(live.port,
                      post(b"/params", SIGN_FLIPPED, b"Content-Length: %d\r\n" % len(SIGN_FLIPPED), ctype))
    assert status(answer) == 415
    nothing_applied(live)


@pytest.mark.parametrize("request_bytes, code", [
    (b"GET /info HTTP/1.1\r\n" + AUTH + b"\r\n", 400),                                    # no Host
    (b"GET /info HTTP/1.1\r\nHost: a\r\nHost: b\r\n" + AUTH + b"\r\n", 400),
    (b"GET /info HTTP/2.0\r\nHost: 127.0.0.1\r\n\r\n", 505),
    (b"GET /info FTP/1.1\r\nHost: 127.0.0.1\r\n\r\n", 400),
    (b"GET  /info HTTP/1.1\r\nHost: 127.0.0.1\r\n\r\n", 400),
    (b"GET http://evil.example/info HTTP/1.1\r\nHost: 127.0.0.1\r\n\r\n", 400),
    (b"GET /info HTTP/1.1\r\nHost: 127.0.0.1\r\n folded\r\n\r\n", 400),
    (b"GET /info HTTP/1.1\r\nHost : 127.0.0.1\r\n\r\n", 400),
    (b"GET /info HTTP/1.1\nHost: 127.0.0.1\n\n", 400),
    (b"GET /info HTTP/1.1\r\nHost: 127.0.0.1\r\nX: a\x00b\r\n\r\n", 400),
    (b"GET /" + b"a" * 5000 + b" HTTP/1.1\r\nHost: 127.0.0.1\r\n\r\n", 414),
    (b"GET /info HTTP/1.1\r\nHost: 127.0.0.1\r\n" + b"X: y\r\n" * 70 + b"\r\n", 431),
    (b"GET /info HTTP/1.1\r\nHost: 127.0.0.1\r\nX: " + b"y" * 17000 + b"\r\n\r\n", 431),
    (b"DELETE /params HTTP/1.1\r\nHost: 127.0.0.1\r\n" + AUTH + b"\r\n", 405),
    (b"POST /info HTTP/1.1\r\nHost: 127.0.0.1\r\nContent-Length: 0\r\n" + AUTH + b"\r\n", 405),
    (b"G\xffT /info HTTP/1.1\r\nHost: 127.0.0.1\r\n\r\n", 400),
    (b"GET /info HTTP/1.1\r\nHost: 127.0.0.1:99999\r\n\r\n", 400),
    (b"GET /info HTTP/1.1\r\nHost: [::1\r\n\r\n", 400),
])
def test_a_malformed_request_gets_its_code(live, request_bytes, code):
    assert status(exchange(live.port, request_bytes)) == code


@pytest.mark.parametrize("request_bytes, code", [
    (handshake(TOKEN, key=b""), 400), (handshake(TOKEN, key=b"\xc3\xa9t\xc3\xa9=="), 400),
    (handshake(TOKEN, key=b"c2hvcnQ="), 400), (handshake(TOKEN, key=b"not base64 at all!!!!!=="), 400),
    (handshake(TOKEN, version=b"8"), 426), (handshake(TOKEN, version=b""), 426),
    (handshake(TOKEN).replace(b"Upgrade: websocket", b"Upgrade: h2c"), 400),
    (handshake(TOKEN).replace(b"Connection: Upgrade", b"Connection: keep-alive"), 400),
    (handshake(TOKEN).replace(b"HTTP/1.1", b"HTTP/1.0"), 400),
    (handshake(TOKEN).replace(b"GET", b"POST"), 400),  # a POST without Content-Length
    (handshake(TOKEN).replace(b"GET", b"POST").replace(b"\r\n\r\n", b"\r\nContent-Length: 0\r\n\r\n"), 405),
])
def test_a_bad_handshake_is_400_and_another_version_426(live, request_bytes, code):
    answer = exchange(live.port, request_bytes)
    assert status(answer) == code
    if code == 426:
        assert b"Sec-WebSocket-Version: 13\r\n" in answer
    assert live.server.clients == 0


def frames_answer(live, *frames):
    """The server's frames after a valid handshake and the client's frames."""
    answer = exchange(live.port, handshake(TOKEN) + b"".join(frames), half_close=False)
    return server_frames(after_handshake(answer))


@pytest.mark.parametrize("frames, code", [
    ((client_frame(0x1, b"hi", rsv=1),), 1002), ((client_frame(0x1, b"hi", rsv=4),), 1002),
    ((client_frame(0x3, b"hi"),), 1002), ((client_frame(0xB, b""),), 1002),
    ((client_frame(0x1, b"hi", masked=False),), 1002),
    ((client_frame(0x1, b"\xc3\x28"),), 1007), ((client_frame(0x1, b"\xed\xa0\x80"),), 1007),  # a surrogate
    ((client_frame(0x1, b"\xe2\x82", fin=False), client_frame(0x0, b"\x28")), 1007),
    ((client_frame(0x9, b"p", fin=False),), 1002), ((client_frame(0x9, b"p" * 200),), 1002),
    ((client_frame(0x8, b"\x03\xe8" + b"r" * 200),), 1002),
    ((client_frame(0x0, b"orphan"),), 1002),
    ((client_frame(0x1, b"a", fin=False), client_frame(0x1, b"b")), 1002),
    ((client_frame(0x1, b"abc", long_form=True),), 1002),
    ((client_frame(0x1, b"a" * 130, length=130, long_form=True),), 1002),
    ((client_frame(0x1, b"x" * 70000),), 1009),
    ((client_frame(0x1, b"x" * 40000, fin=False), client_frame(0x0, b"y" * 40000)), 1009),
    ((client_frame(0x8, b"\x03"),), 1002), ((client_frame(0x8, b"\x03\xed"),), 1002),  # 1 byte; code 1005
    ((client_frame(0x8, b"\x03\xe8\xff"),), 1007),
    ((client_frame(0x8, b"\x03\xe8bye"),), 1000), ((client_frame(0x8, b"\x0f\xa0"),), 4000),
])
def test_frames_that_break_rfc_6455_close_with_their_code(live, frames, code):
    got = frames_answer(live, *frames)
    assert close_code(got) == code, got


def test_pings_are_answered_and_fragmented_text_taken(live):
    got = frames_answer(live, client_frame(0x9, b"ping-1"), client_frame(0x1, "caf".encode(), fin=False),
                        client_frame(0x9, b"in-between"), client_frame(0x0, "\u00e9!".encode()),
                        client_frame(0xA, b"unsolicited pong"), client_frame(0x8, b"\x03\xe8"))
    assert got == [(0xA, b"ping-1"), (0xA, b"in-between"), (0x8, b"\x03\xe8")]


def test_connections_over_the_cap_get_503_and_threads_stay_bounded(live, monkeypatch):
    monkeypatch.setattr(server_module, "MAX_CONNECTIONS", 8)
    before = threading.active_count()
    idle = [socket.create_connection(("127.0.0.1", live.port), timeout=5) for _ in range(8)]
    for sock in idle:
        sock.sendall(b"G")  # a request begun: its thread waits for the rest
    wait_until(lambda: live.server.connections == 8, "the 8 connections taken")
    assert (status(exchange(live.port, b"GET /info?token=%s HTTP/1.1\r\nHost: 127.0.0.1\r\n\r\n"
                            % TOKEN.encode())) == 503)
    crowd = [socket.create_connection(("127.0.0.1", live.port), timeout=WAIT_S) for _ in range(100)]
    for sock in crowd:  # each answered, so the server has dealt with all of them
        sock.shutdown(socket.SHUT_WR)
        assert status(read_all(sock)) == 503
    assert threading.active_count() <= before + 8 and live.server.connections == 8
    for sock in idle + crowd:
        sock.close()
    wait_until(lambda: live.server.connections == 0, "the closed connections' threads gone")
    answer = exchange(live.port, b"GET /info?token=%s HTTP/1.1\r\nHost: 127.0.0.1\r\n\r\n" % TOKEN.encode())
    assert status(answer) == 200 and json.loads(answer.split(b"\r\n\r\n", 1)[1])["source"] == "live"


def upgraded(port):
    """A socket whose WebSocket handshake the server answered 101."""
    sock = socket.create_connection(("127.0.0.1", port), timeout=WAIT_S)
    sock.sendall(handshake(TOKEN))
    answer = b""
    while b"\r\n\r\n" not in answer:
        chunk = sock.recv(4096)
        assert chunk, answer
        answer += chunk
    assert answer.startswith(b"HTTP/1.1 101 "), answer
    return sock


def test_websocket_clients_over_the_cap_get_503(tmp_path):
    from sbmb.live.feed import TelemetryFeed
    from sbmb.live.server import LiveServer

    server = LiveServer("127.0.0.1", 0, TelemetryFeed(), token=TOKEN, max_clients=2).start()
    port = server.address[1]
    try:
        held = [upgraded(port) for _ in range(2)]
        wait_until(lambda: server.clients == 2, "both clients in the hub")  # their 101 goes out first
        assert status(exchange(port, handshake(TOKEN))) == 503
        held.pop().close()
        wait_until(lambda: server.clients == 1, "the closed client dropped")
        held.append(upgraded(port))
        for sock in held:
            sock.close()
    finally:
        server.stop()
