"""HTTP/1.1 requests read by the book (RFC 9112) with limits, and responses written back.

`Connection(sock)` reads one request at a time: `read_request()` waits up to `IDLE_TIMEOUT_S` for its
first byte (None: the client closed or stayed quiet, end the connection), then the whole request, head
and body, must arrive within `REQUEST_TIMEOUT_S` of it (a client dripping a byte a second cannot hold a
thread). What is not a well-formed request is an `HttpError` whose code and one-line reason the server
answers before it closes the connection:

  400  request line, header syntax (obsolete line folding, a space before the colon, control bytes),
       a duplicated header that must be single (Host, Content-Length, ...), no Host, a POST without
       Content-Length, a Content-Length that is not digits
  408  the request not complete within REQUEST_TIMEOUT_S (a body shorter than its Content-Length)
  413  a body over MAX_BODY_BYTES        414  a request line over MAX_LINE_BYTES
  431  a head over MAX_HEAD_BYTES or more than MAX_HEADERS lines
  501  Transfer-Encoding (only Content-Length bodies are taken)      505  not HTTP/1.0 or 1.1
"""

import socket
import time
import urllib.parse

IDLE_TIMEOUT_S = 5.0
REQUEST_TIMEOUT_S = 5.0
SEND_TIMEOUT_S = 5.0
MAX_LINE_BYTES = 4096
MAX_HEAD_BYTES = 16384
MAX_HEADERS = 64
MAX_BODY_BYTES = 65536
SINGLE = ("host", "content-length", "content-type", "authorization", "origin", "upgrade", "connection",
          "sec-websocket-key", "sec-websocket-version", "transfer-encoding")
_TCHAR = frozenset(b"!#$%&'*+-.^_`|~0123456789ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz")
REASONS = {101: "Switching Protocols", 200: "OK", 400: "Bad Request", 401: "Unauthorized", 403: "Forbidden",
           404: "Not Found", 405: "Method Not Allowed", 408: "Request Timeout", 409: "Conflict",
           413: "Content Too Large", 414: "URI Too Long", 415: "Unsupported Media Type",
           426: "Upgrade Required",
           431: "Request Header Fields Too Large", 500: "Internal Server Error", 501: "Not Implemented",
           503: "Service Unavailable", 505: "HTTP Version Not Supported"}


class HttpError(Exception):
    """A request refused: `code`, the one-line reason, and extra response headers [(name, value)]."""

    def __init__(self, code, message, headers=()):
        Exception.__init__(self, message)
        self.code = code
        self.headers = list(headers)


class Request:
    """method, target (as sent), path, query {name: [values]}, version, headers {lower-case name: value}
    (a repeated list-valued header joined with ", "), body (bytes)."""

    def __init__(self, method, target, version, headers, body=b""):
        self.method = method
        self.target = target
        self.version = version
        self.headers = headers
        self.body = body
        split = urllib.parse.urlsplit(target)
        self.path = split.path
        self.query = urllib.parse.parse_qs(split.query, keep_blank_values=True)

    def header(self, name, default=None):
        return self.headers.get(name, default)

    def keep_alive(self):
        tokens = [t.strip().lower() for t in self.header("connection", "").split(",")]
        return self.version == "HTTP/1.1" and "close" not in tokens


class Connection:
    """One client's socket: requests read from it (see the module's rules), responses written to it."""

    def __init__(self, sock):
        self.sock = sock
        self._buffer = bytearray()

    def read_request(self):
        head_end = self._wait_head()
        if head_end is None:
            return None
        head = bytes(self._buffer[:head_end])
        del self._buffer[:head_end + 4]
        method, target, version, headers = parse_head(head)
        body = b""
        if "transfer-encoding" in headers:
            raise HttpError(501, "Transfer-Encoding is not supported: send the body with a Content-Length")
        length = headers.get("content-length")
        if length is None:
            if method == "POST":
                raise HttpError(400, "a POST needs a Content-Length (0 for no body)")
        else:
            n = content_length(length)
            body = self._read_body(n)
        return Request(method, target, version, headers, body)

    def _wait_head(self):
        """Index of the blank line ending the head, reading until it came; None when the client closed
        (or stayed silent for IDLE_TIMEOUT_S) before sending a byte of a new request."""
        deadline = None
        while True:
            end = self._buffer.find(b"\r\n\r\n")
            if end >= 0:
                if end > MAX_HEAD_BYTES:
                    raise HttpError(431, "request head over %d bytes" % MAX_HEAD_BYTES)
                return end
            _check_partial_head(self._buffer)
            if deadline is None and self._buffer:
                deadline = time.monotonic() + REQUEST_TIMEOUT_S
            data = self._recv(deadline if deadline is not None else time.monotonic() + IDLE_TIMEOUT_S,
                              deadline is not None)
            if data is None:
                if deadline is None:
                    return None
                raise HttpError(400, "the connection ended inside the request head")
            if deadline is None:
                deadline = time.monotonic() + REQUEST_TIMEOUT_S
            self._buffer += data

    def _read_body(self, n):
        deadline = time.monotonic() + REQUEST_TIMEOUT_S
        while len(self._buffer) < n:
            data = self._recv(deadline, True)
            if data is None:
                raise HttpError(400, "the connection ended after %d of the %d body bytes"
                                % (len(self._buffer), n))
            self._buffer += data
        body = bytes(self._buffer[:n])
        del self._buffer[:n]
        return body

    def _recv(self, deadline, started):
        """Bytes from the socket before the deadline; None when the peer closed (or, not started, went
        silent); HttpError 408 when a started request runs out of time."""
        remaining = deadline - time.monotonic()
        if remaining <= 0:
            if started:
                raise HttpError(408, "the request did not arrive within %.0f s" % REQUEST_TIMEOUT_S)
            return None
        self.sock.settimeout(remaining)
        try:
            data = self.sock.recv(65536)
        except socket.timeout:
            if started:
                raise HttpError(408, "the request did not arrive within %.0f s" % REQUEST_TIMEOUT_S) from None
            return None
        except OSError:
            return None
        return data or None

    def take_buffered(self):
        """What was read beyond the last request (a WebSocket client's first frames), handed over."""
        data, self._buffer = bytes(self._buffer), bytearray()
        return data

    def send(self, code, body=b"", content_type="application/json", headers=(), close=False):
        """Writes a whole response (a client that does not read it within SEND_TIMEOUT_S loses it)."""
        lines = ["HTTP/1.1 %d %s" % (code, REASONS.get(code, "Error"))]
        if code != 101:
            lines += ["Content-Type: " + content_type, "Content-Length: %d" % len(body),
                      "Cache-Control: no-store", "X-Content-Type-Options: nosniff"]
        lines += ["%s: %s" % kv for kv in headers]
        if close:
            lines.append("Connection: close")
        data = ("\r\n".join(lines) + "\r\n\r\n").encode("latin-1") + body
        self.sock.settimeout(SEND_TIMEOUT_S)
        self.sock.sendall(data)


def _check_partial_head(buffer):
    """Refuses what can already be seen to be wrong in a head still arriving (the limits, bare LFs)."""
    line_end = buffer.find(b"\r\n")
    if (line_end < 0 and len(buffer) > MAX_LINE_BYTES) or line_end > MAX_LINE_BYTES:
        raise HttpError(414, "request line over %d bytes" % MAX_LINE_BYTES)
    if len(buffer) > MAX_HEAD_BYTES + 4:
        raise HttpError(431, "request head over %d bytes" % MAX_HEAD_BYTES)
    if b"\n\n" in buffer or (buffer.find(b"\n") >= 0 and buffer.find(b"\n") != buffer.find(b"\r\n") + 1):
        raise HttpError(400, "request lines must end with CR LF")


def parse_head(head):
    """(method, target, version, headers) of a request head (bytes without the blank line)."""
    lines = head.split(b"\r\n")
    if len(lines[0]) > MAX_LINE_BYTES:
        raise HttpError(414, "request line over %d bytes" % MAX_LINE_BYTES)
    if b"\n" in head.replace(b"\r\n", b"") or b"\r" in head.replace(b"\r\n", b""):
        raise HttpError(400, "request lines must end with CR LF")
    parts = lines[0].split(b" ")
    if len(parts) != 3 or not parts[0] or not all(c in _TCHAR for c in parts[0]):
        raise HttpError(400, "not an HTTP request line: expected METHOD TARGET HTTP/1.1")
    method, target, version = (p.decode("latin-1") for p in parts)
    if version not in ("HTTP/1.1", "HTTP/1.0"):
        if version.startswith("HTTP/"):
            raise HttpError(505, "%s is not supported (HTTP/1.1 is)" % version[:16])
        raise HttpError(400, "not an HTTP request line: expected METHOD TARGET HTTP/1.1")
    if not target.startswith("/") or not all(0x21 <= c <= 0x7E for c in parts[1]):
        raise HttpError(400, "request target must be a path starting with / in visible ASCII")
    if len(lines) - 1 > MAX_HEADERS:
        raise HttpError(431, "more than %d header lines" % MAX_HEADERS)
    headers = {}
    for raw in lines[1:]:
        if raw[:1] in (b" ", b"\t"):
            raise HttpError(400, "obsolete header line folding")
        name, colon, value = raw.partition(b":")
        if not colon or not name or not all(c in _TCHAR for c in name):
            raise HttpError(400, "malformed header line (expected NAME: VALUE, no space before the colon)")
        value = value.strip(b" \t")
        if any(c < 0x20 and c != 0x09 or c == 0x7F for c in value):
            raise HttpError(400, "control byte in the %s header" % name.decode("latin-1"))
        key, text = name.decode("latin-1").lower(), value.decode("latin-1")
        if key in headers:
            if key in SINGLE:
                raise HttpError(400, "more than one %s header" % key)
            text = headers[key] + ", " + text
        headers[key] = text
    if version == "HTTP/1.1" and "host" not in headers:
        raise HttpError(400, "no Host header")
    return method, target, version, headers


def content_length(text):
    """The body length a Content-Length header names: digits only, at most MAX_BODY_BYTES."""
    if not text.isdigit() or not text.isascii() or len(text) > 18:
        raise HttpError(400, "Content-Length %r is not a byte count" % text[:40])
    n = int(text)
    if n > MAX_BODY_BYTES:
        raise HttpError(413, "request body of %d bytes is over the %d-byte limit" % (n, MAX_BODY_BYTES))
    return n
