"""The fuzz corpus (fuzz_corpus.py) against a real server on real sockets: every malformed request gets a
well-formed answer or none, never a 500, every malformed frame sequence a close with an RFC 6455 code or
a dropped connection; no server thread ends in a traceback, nothing is logged as an error, and the
server answers a good request afterwards."""

import json
import logging
import threading
from concurrent.futures import ThreadPoolExecutor

import pytest

from fuzz_corpus import frames, requests
from raw_client import close_code, exchange, handshake, server_frames, status
from sbmb.live import http_request
from test_server import TOKEN, Live

CLOSE_CODES = (None, 1000, 1002, 1005, 1007, 1009)  # 1005: a close without a code, echoing the client's


@pytest.fixture
def live(tmp_path, monkeypatch):
    monkeypatch.setattr(http_request, "REQUEST_TIMEOUT_S", 1.0)
    escaped = []
    monkeypatch.setattr(threading, "excepthook", lambda args: escaped.append(args.exc_value))
    s = Live(tmp_path)
    s.port = s.server.address[1]
    s.escaped = escaped
    yield s
    s.close()


def healthy(live):
    answer = exchange(live.port, b"GET /info?token=%s HTTP/1.1\r\nHost: 127.0.0.1\r\n\r\n" % TOKEN.encode())
    assert status(answer) == 200 and json.loads(answer.split(b"\r\n\r\n", 1)[1])["source"] == "live"


def test_malformed_requests_get_an_answer_never_a_traceback(live, caplog):
    corpus = requests(TOKEN)
    with caplog.at_level(logging.ERROR), ThreadPoolExecutor(8) as pool:
        answers = list(pool.map(lambda item: exchange(live.port, item[1]), corpus))
    codes = {}
    for (label, _), answer in zip(corpus, answers):
        code = status(answer)
        assert code is None or code < 500 or code in (501, 503, 505), (label, answer[:300])
        codes[code] = codes.get(code, 0) + 1
    assert live.escaped == [] and [r for r in caplog.records if r.levelno >= logging.ERROR] == []
    assert len(corpus) >= 300 and codes.get(400, 0) > 100  # the corpus does reach the parser's refusals
    healthy(live)


def test_malformed_frames_close_with_an_rfc_6455_code_never_a_traceback(live, caplog):
    corpus = frames()

    def send(item):
        return exchange(live.port, handshake(TOKEN) + item[1])

    with caplog.at_level(logging.ERROR), ThreadPoolExecutor(4) as pool:
        answers = list(pool.map(send, corpus))
    seen = set()
    for (label, _), answer in zip(corpus, answers):
        code = status(answer)
        assert code in (101, 503), (label, answer[:300])
        if code == 101:
            got = close_code(server_frames(answer.split(b"\r\n\r\n", 1)[1]))
            assert got in CLOSE_CODES, (label, got)
            seen.add(got)
    assert live.escaped == [] and [r for r in caplog.records if r.levelno >= logging.ERROR] == []
    assert {1002, 1009} <= seen  # the corpus does reach the framing's refusals
    healthy(live)
