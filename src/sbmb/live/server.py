"""The live view's HTTP and WebSocket server, on the standard library only.

Endpoints (every one but the page and its static files needs the token: sbmb.live.access):
  GET  /                the page (index.html; its scripts and styles under /static/, shipped in the package)
  GET  /ws              WebSocket (RFC 6455): one JSON telemetry row per text message, the rows the
                        feed kept (every one still buffered at connection, then each new one)
  GET  /info            {"source", "rate_hz", "feed_rate_hz", "limits": {...}, "fields": [...], ...}: what
                        the page needs to draw limits (the caller's `info` dict) and the row's fields
  GET  /params          [{"name", "value", "unit", "min", "max", "state", ...}] every tunable
  POST /params          {"name", "value"}: 200 with the parameter; 400 {"error"} on an unknown name, a
                        wrong type, a value out of range, gains that cannot balance or a refused redesign
  POST /params/save     {"path": ...} the overlay written
  POST /params/revert   {"reverted": n} back to the saved values
  POST /arm, /disarm, /reset   {"state", "message"}: the supervisor's answer (409 when it refuses)
  POST /rc              {"chars": "F"}: RC-app drive characters into the board's RC parser
                        (sbmb.live.rc_input); 200 {"link_up", "drive", "steer_deg", "centre_deg"}; 400 for
                        another character, 429 over the link's rate
Without a tuner (a replay) the parameter, arming and RC endpoints answer 409 {"error"}. A POST's body is
JSON (`Content-Type: application/json`, else 415) nested at most MAX_JSON_DEPTH deep (else 400).

Never in the loop's way: the loop's only contact with the server is the feed. One accept thread hands
each connection to a thread of its own, at most MAX_CONNECTIONS at once (the next is answered 503 and
closed); requests are read by the rules and time limits of sbmb.live.http_request; a WebSocket
upgrade hands its socket to the hub (sbmb.live.hub), one thread for every client, at most
`max_clients` (the next upgrade gets 503).
"""

import json
import logging
import os
import secrets
import socket
import threading
import time

from sbmb.errors import UserError
from sbmb.live import access
from sbmb.live.arming import ACTIONS
from sbmb.live.http_request import Connection, HttpError
from sbmb.live.hub import Hub
from sbmb.live.token import TOKEN_BYTES
from sbmb.live.websocket import accept_key

log = logging.getLogger(__name__)

STATIC_DIR = os.path.join(os.path.dirname(os.path.abspath(__file__)), "static")
CONTENT_TYPES = {".html": "text/html; charset=utf-8", ".js": "text/javascript; charset=utf-8",
                 ".css": "text/css; charset=utf-8", ".svg": "image/svg+xml"}
DEFAULT_CLIENTS = 4
MAX_CONNECTIONS = 32  # HTTP connections (threads) at once; WebSocket clients are the hub's
LISTEN_BACKLOG = 64
MAX_JSON_DEPTH = 4
POSTS = ("/params", "/params/save", "/params/revert", "/rc") + tuple("/" + a for a in ACTIONS)
GETS = ("/", "/ws", "/info", "/params")
# Every answer: nothing cached, no type sniffing, never framed by another site, no Referer (the page's
# URL holds the token).
HEADERS = [("Referrer-Policy", "no-referrer"), ("X-Frame-Options", "DENY")]
PAGE_HEADERS = HEADERS + [("Content-Security-Policy", "default-src 'self'; img-src 'self' data:; "
                           "connect-src 'self'; frame-ancestors 'none'; base-uri 'none'; form-action 'none'")]


class LiveServer:
    """Serves `feed` (sbmb.live.feed.TelemetryFeed); `tuner` (sbmb.live.tuning.Tuner) and `arming`
    (sbmb.live.arming.Arming) are None for a replay, so is `rc` (sbmb.live.rc_input.PagePort). `token`:
    what requests must carry (None: a fresh random one, known only to this process). `port` 0 picks a free
    port (see `.url`)."""

    def __init__(self, host, port, feed, info=None, tuner=None, arming=None, token=None,
                 max_clients=DEFAULT_CLIENTS, rc=None):
        self.feed = feed
        self.info = dict(info or {})
        self.info.setdefault("feed_rate_hz", feed.rate_hz)
        self.info.setdefault("fields", row_fields())
        self.tuner = tuner
        self.arming = arming
        self.rc = rc
        self.token = token or secrets.token_urlsafe(TOKEN_BYTES)
        self.names = access.own_names()
        self.stopping = threading.Event()
        self._cpu_s = 0.0
        self._lock = threading.Lock()
        self.connections = 0
        self.refused_connections = 0
        self._static = {name: os.path.join(STATIC_DIR, name) for name in os.listdir(STATIC_DIR)}
        self.hub = Hub(feed, max_clients, self.add_cpu)
        self.sock = _listen(host, port)
        self._threads = []

    @property
    def address(self):
        """(host, port) listened on."""
        return self.sock.getsockname()[:2]

    @property
    def url(self):
        """The page's address without the token (what a log may show)."""
        host, port = self.address
        return "http://%s:%d/" % ("[%s]" % host if ":" in host else host, port)

    @property
    def page_url(self):
        """The page's address with the token: what the owner opens (never logged)."""
        return "%s?token=%s" % (self.url, self.token)

    @property
    def clients(self):
        return self.hub.clients

    @property
    def bytes_sent(self):
        return self.hub.bytes_sent

    def start(self):
        self.hub.start()
        thread = threading.Thread(target=self._accept, name="sbmb-live", daemon=True)
        thread.start()
        self._threads.append(thread)
        return self

    def stop(self):
        self.stopping.set()
        for thread in self._threads:
            thread.join(5.0)
        self.sock.close()
        self.hub.stop()

    def cpu_s(self):
        """CPU time [s] the server's threads used so far (finished requests, the hub, the accept thread)."""
        return self._cpu_s

    def add_cpu(self, seconds):
        with self._lock:
            self._cpu_s += seconds

    # --- connections ---
    def _accept(self):
        mark = time.thread_time()
        self.sock.settimeout(0.2)
        while not self.stopping.is_set():
            try:
                conn, peer = self.sock.accept()
            except socket.timeout:
                continue
            except OSError:
                if self.stopping.is_set():
                    break
                time.sleep(0.05)  # out of file descriptors: wait, never spin
                continue
            with self._lock:
                full = self.connections >= MAX_CONNECTIONS
                if not full:
                    self.connections += 1
            if full:
                self.refused_connections += 1
                _refuse(conn)
                continue
            threading.Thread(target=self._connection, args=(conn, peer), name="sbmb-live-http",
                             daemon=True).start()
        self.add_cpu(time.thread_time() - mark)

    def _connection(self, sock, peer):
        mark = time.thread_time()
        name = "%s:%s" % peer[:2]
        connection = Connection(sock)
        upgraded = False
        try:
            while not self.stopping.is_set():
                try:
                    request = connection.read_request()
                    if request is None:
                        break
                    outcome = self._handle(connection, request, name)
                except HttpError as exc:
                    log.debug("live view: %s: %d %s", name, exc.code, exc)
                    self._error(connection, exc, close=True)
                    break
                except (UserError, ValueError, TypeError, KeyError, AttributeError, RuntimeError) as exc:
                    # a request this server did not foresee: answered, logged in one line, connection ended
                    log.error("live view: %s: internal error answering a request: %s: %s", name,
                              type(exc).__name__, exc)
                    self._error(connection, HttpError(500, "internal error: %s" % type(exc).__name__),
                                close=True)
                    break
                if outcome == "upgraded":
                    upgraded = True
                    break
                if outcome == "close" or not request.keep_alive():
                    break
        except OSError as exc:
            log.debug("live view: %s dropped: %s", name, exc)
        finally:
            if not upgraded:
                sock.close()
            with self._lock:
                self.connections -= 1
            self.add_cpu(time.thread_time() - mark)

    # --- requests ---
    def _handle(self, connection, request, name):
        """Answers one request; returns "keep", "close" or "upgraded"."""
        # the path: never the query's token
        log.debug("live view: %s %s %s", name, request.method, request.path)
        refused = access.refusal(request, self.token, self.names, self._open_path)
        if refused is not None:
            raise refused
        path = request.path
        if request.method == "GET":
            if self._open_path(path):
                return self._file(connection, "index.html" if path == "/" else path[len("/static/"):])
            if path == "/ws":
                return self._websocket(connection, request, name)
            if path == "/info":
                return self._json(connection, 200, self.info)
            if path == "/params":
                return self._json(connection, 200, [] if self.tuner is None else self.tuner.list())
        elif request.method == "POST" and path in POSTS:
            return self._post(connection, request)
        if path in GETS or path in POSTS or self._open_path(path):
            allowed = "POST" if path in POSTS else "GET"
            raise HttpError(405, "%s %s: use %s" % (request.method[:16], path, allowed), [("Allow", allowed)])
        raise HttpError(404, "no such page: %s" % path[:200])

    def _open_path(self, path):
        """The page and its static files: served without the token (they hold nothing of the bike's)."""
        return path == "/" or (path.startswith("/static/") and path[len("/static/"):] in self._static)

    def _post(self, connection, request):
        path = request.path
        body = parse_json_body(request)
        if path[1:] in ACTIONS:
            if self.arming is None:
                return self._json(connection, 409, {"error": "no running loop to %s (%s)"
                                                    % (path[1:], self.info.get("source", "?"))})
            ok, state, message = self.arming.request(path[1:])
            return self._json(connection, 200 if ok else 409, {"state": state, "message": message})
        if path == "/rc":
            return self._rc(connection, body)
        if self.tuner is None:
            return self._json(connection, 409, {"error": "no running loop: parameters are read-only here (%s)"
                                                % self.info.get("source", "?")})
        try:
            if path == "/params/save":
                return self._json(connection, 200, {"path": os.path.abspath(self.tuner.save())})
            if path == "/params/revert":
                return self._json(connection, 200, {"reverted": self.tuner.revert()})
            if not isinstance(body, dict) or "name" not in body or "value" not in body:
                raise UserError('expected a JSON object {"name": ..., "value": ...}, got %s'
                                % json.dumps(body)[:200])
            if not isinstance(body["name"], str):
                raise UserError("name: expected a string, got %s" % json.dumps(body["name"])[:100])
            change = self.tuner.set(body["name"], body["value"])
            error = change.wait(2.0)
            if error:
                raise UserError(error)
            return self._json(connection, 200, self.tuner.tunables.get(body["name"]).as_dict())
        except UserError as exc:
            return self._json(connection, 400, {"error": str(exc)})

    def _rc(self, connection, body):
        if self.rc is None:
            return self._json(connection, 409,
                              {"error": "no RC link to drive (%s)" % self.info.get("source", "?")})
        if not isinstance(body, dict) or "chars" not in body:
            return self._json(connection, 400, {"error": 'expected a JSON object {"chars": ...}, got %s'
                                                         % json.dumps(body)[:200]})
        code, refused = self.rc.write(body["chars"])
        if refused:
            return self._json(connection, code, {"error": refused})
        return self._json(connection, 200, self.rc.state())

    def _websocket(self, connection, request, name):
        accept = accept_key(request)
        if not self.hub.reserve():
            raise HttpError(503, "the live view has its %d WebSocket clients (--live-clients)"
                            % self.hub.max_clients)
        try:
            connection.send(101, headers=[("Upgrade", "websocket"), ("Connection", "Upgrade"),
                                          ("Sec-WebSocket-Accept", accept)])
        except OSError:
            self.hub.release()
            raise
        self.hub.add(connection.sock, name, connection.take_buffered())
        return "upgraded"

    # --- answers ---
    def _json(self, connection, code, value, close=False, headers=()):
        data = json.dumps(value, allow_nan=False).encode("utf-8")
        connection.send(code, data, "application/json", HEADERS + list(headers), close)
        return "close" if close else "keep"

    def _error(self, connection, exc, close):
        try:
            self._json(connection, exc.code, {"error": str(exc)}, close, exc.headers)
        except OSError:
            pass

    def _file(self, connection, name):
        path = self._static[name]
        with open(path, "rb") as f:
            data = f.read()
        connection.send(200, data, CONTENT_TYPES.get(os.path.splitext(path)[1], "application/octet-stream"),
                        PAGE_HEADERS)
        return "keep"


def row_fields():
    """Every field of the telemetry row (sbmb.core.telemetry.FIELDS), for the page's field picker:
    [{"name", "unit", "meaning", "kind"}], kind "text", "integer" or "number"."""
    from sbmb.core.telemetry import FIELDS, INTEGER_FIELDS, TEXT_FIELDS

    return [{"name": name, "unit": unit, "meaning": meaning,
             "kind": "text" if name in TEXT_FIELDS else "integer" if name in INTEGER_FIELDS else "number"}
            for name, unit, meaning in FIELDS]


def parse_json_body(request):
    """The POST body as JSON (None when empty); HttpError 415 for another content type, 400 for what
    is not JSON or nests deeper than MAX_JSON_DEPTH."""
    if not request.body:
        return None
    kind = request.header("content-type", "").split(";")[0].strip().lower()
    if kind != "application/json":
        raise HttpError(415, "a request body must be application/json, got %r" % kind[:60])
    try:
        value = json.loads(request.body.decode("utf-8"))
    except RecursionError:
        raise HttpError(400, "request body nests deeper than %d levels" % MAX_JSON_DEPTH) from None
    except (UnicodeDecodeError, ValueError) as exc:
        raise HttpError(400, "request body is not JSON: %s" % str(exc)[:200]) from None
    if _depth(value, MAX_JSON_DEPTH + 1) > MAX_JSON_DEPTH:
        raise HttpError(400, "request body nests deeper than %d levels" % MAX_JSON_DEPTH)
    return value


def _depth(value, limit):
    """Nesting depth of a JSON value (a scalar: 0), counted no further than limit."""
    if limit <= 0 or not isinstance(value, (dict, list)):
        return 0
    items = value.values() if isinstance(value, dict) else value
    return 1 + max((_depth(v, limit - 1) for v in items), default=0)


def _listen(host, port):
    try:
        family = socket.AF_INET6 if ":" in host else socket.AF_INET
        return socket.create_server((host, port), family=family, backlog=LISTEN_BACKLOG)
    except OSError as exc:
        raise UserError("live view: cannot listen on %s:%s: %s" % (host, port, exc.strerror or exc)) from None


def _refuse(sock):
    """503 to a connection over MAX_CONNECTIONS, written without waiting (a client that does not take
    it just loses it), then closed."""
    body = b'{"error": "too many connections to the live view"}'
    try:
        sock.setblocking(False)
        sock.send(b"HTTP/1.1 503 Service Unavailable\r\nContent-Type: application/json\r\nContent-Length: "
                  b"%d\r\nConnection: close\r\n\r\n%s" % (len(body), body))
    except OSError:
        pass
    sock.close()


def is_loopback(host):
    """True when an address to listen on is reachable from this machine only."""
    return host in ("localhost", "127.0.0.1", "::1") or host.startswith("127.")
