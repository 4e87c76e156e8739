"""Every WebSocket client of the live view, served by one thread that is never in the loop's way.

The hub's thread waits on the feed (sbmb.live.feed.TelemetryFeed), so it wakes right after the loop's
step, while the loop sleeps, or every `WAKE_S` without rows. Each row the feed kept is encoded and
framed once, whatever the number of clients, and kept with the last `feed.keep` frames (a new client
first gets those). Sockets are non-blocking: a client gets what its socket takes now, and is handed
further frames only as its queue empties below `QUEUE_BYTES`; one that falls so far behind that the
frames it still needs are gone skips to the oldest kept (a new client catching up on the buffered
rows loses the oldest of them), and one that takes nothing for `STUCK_S` is dropped. What clients send is read
in the same pass (sbmb.live.websocket.FrameReader):
pings are answered, a close is answered and ends the connection, a protocol error closes it with its
code. The hub holds at most `max_clients` (the server answers the next upgrade 503).
"""

import collections
import json
import logging
import math
import selectors
import socket
import threading
import time

from sbmb.live.websocket import (OP_CLOSE, OP_PING, OP_PONG, OP_TEXT, FrameReader, ProtocolError,
                                 close_frame, frame)

log = logging.getLogger(__name__)

WAKE_S = 0.05
STUCK_S = 5.0
QUEUE_BYTES = 256 << 10  # a client's frames copied out at a time
CLOSE_GRACE_S = 1.0  # how long a closing client may take to read its close frame


class _Client:
    def __init__(self, sock, name, seq):
        self.sock = sock
        self.name = name
        self.seq = seq  # frames up to this sequence number are queued or sent
        self.out = bytearray()
        self.reader = FrameReader()
        self.progress_s = time.monotonic()  # the last time the socket took bytes (or had none to take)
        self.closing_since = None


class Hub:
    """`feed`: the rows; `max_clients`; `account(seconds)`: told the thread's CPU time as it goes."""

    def __init__(self, feed, max_clients, account=None):
        self.feed = feed
        self.max_clients = max_clients
        self.account = account or (lambda seconds: None)
        self.bytes_sent = 0
        self.rows_encoded = 0
        self.rows_skipped = 0  # rows a client fell so far behind on that they were no longer kept
        self._frames = collections.deque((), feed.keep)  # (seq, frame bytes)
        self._seq = 0  # the last feed sequence number framed
        self._clients = []
        self._new = []
        self._reserved = 0
        self._lock = threading.Lock()
        self._selector = selectors.DefaultSelector()
        self._stopping = threading.Event()
        self._thread = None

    @property
    def clients(self):
        with self._lock:
            return len(self._clients) + len(self._new)

    def reserve(self):
        """A place for one more client (before its 101 goes out); False when the hub is full."""
        with self._lock:
            if len(self._clients) + len(self._new) + self._reserved >= self.max_clients:
                return False
            self._reserved += 1
        return True

    def add(self, sock, name, received=b""):
        """Takes over an upgraded socket (the 101 sent) into its reserved place; `received`: what the
        client sent after its handshake that was already read."""
        with self._lock:
            self._reserved -= 1
            self._new.append((sock, name, received))

    def release(self):
        """Gives a reserved place back (the handshake did not complete)."""
        with self._lock:
            self._reserved -= 1

    def start(self):
        self._thread = threading.Thread(target=self._run, name="sbmb-live-ws", daemon=True)
        self._thread.start()
        return self

    def stop(self):
        self._stopping.set()
        if self._thread is not None:
            self._thread.join(5.0)
        for c in list(self._clients):
            self._drop(c, "server stopped")
        with self._lock:
            for sock, _, _ in self._new:
                sock.close()
            self._new = []
        self._selector.close()

    def _run(self):
        mark = time.thread_time()
        while not self._stopping.is_set():
            self._frame(self.feed.wait(self._seq, WAKE_S))
            self._take_new_clients()
            self._read_all()
            self._write_all()
            now = time.thread_time()
            self.account(now - mark)
            mark = now

    def _frame(self, items):
        for seq, row in items:
            self._frames.append((seq, frame(OP_TEXT, encode_row(row).encode("utf-8"))))
            self._seq = seq
            self.rows_encoded += 1

    def _take_new_clients(self):
        with self._lock:
            new, self._new = self._new, []
        for sock, name, received in new:
            sock.setblocking(False)
            first = self._frames[0][0] - 1 if self._frames else self._seq
            client = _Client(sock, name, first)
            self._clients.append(client)
            self._selector.register(sock, selectors.EVENT_READ, client)
            if received:
                self._take(client, received)

    def _read_all(self):
        if not self._clients:
            return
        for key, _ in self._selector.select(0):
            client = key.data
            try:
                data = client.sock.recv(65536)
            except (BlockingIOError, InterruptedError):
                continue
            except OSError as exc:
                self._drop(client, str(exc))
                continue
            if not data:
                self._send(client)  # its last answer (a close frame), if its socket takes it now
                self._drop(client, "closed by the client")
                continue
            self._take(client, data)

    def _take(self, client, data):
        """What a client sent: its frames answered, or the connection closed for a protocol error."""
        if client.closing_since is not None:
            return  # waiting for our close frame to go out: what it still sends is moot
        try:
            for opcode, payload in client.reader.feed(data):
                if opcode == OP_PING:
                    client.out += frame(OP_PONG, payload)
                elif opcode == OP_CLOSE:
                    self._close(client, payload[:2])
                    break
        except ProtocolError as exc:
            log.debug("live view: WebSocket client %s: %s (close %d)", client.name, exc, exc.code)
            self._close_with(client, exc.code, str(exc))

    def _close(self, client, code_bytes):
        """Answers a client's close with the code it gave (§5.5.1), then ends."""
        client.out += frame(OP_CLOSE, code_bytes)
        client.closing_since = time.monotonic()

    def _close_with(self, client, code, reason):
        client.out += close_frame(code, reason)
        client.closing_since = time.monotonic()

    def _write_all(self):
        now = time.monotonic()
        for client in list(self._clients):
            if client.closing_since is None and client.seq < self._seq and len(client.out) < QUEUE_BYTES:
                if client.seq < self._frames[0][0] - 1:
                    self.rows_skipped += self._frames[0][0] - 1 - client.seq
                    client.seq = self._frames[0][0] - 1
                for seq, data in self._frames_after(client.seq):
                    client.out += data
                    client.seq = seq
                    if len(client.out) >= QUEUE_BYTES:
                        break
            if client.out and not self._send(client):
                continue
            if not client.out:
                client.progress_s = now
                if client.closing_since is not None:
                    self._drop(client, "closed")
                    continue
            if now - client.progress_s > STUCK_S or (client.closing_since is not None
                                                      and now - client.closing_since > CLOSE_GRACE_S):
                self._drop(client, "took nothing for %.0f s" % (now - client.progress_s))

    def _send(self, client):
        """What the client's socket takes now of its queue; False when it failed (dropped)."""
        try:
            n = client.sock.send(client.out)
        except (BlockingIOError, InterruptedError):
            return True
        except OSError as exc:
            self._drop(client, str(exc))
            return False
        if n:
            del client.out[:n]
            client.progress_s = time.monotonic()
            self.bytes_sent += n
        return True

    def _frames_after(self, seq):
        """[(seq, frame)] kept after sequence number seq, oldest first (looked for from the newest)."""
        newer = []
        for item in reversed(self._frames):
            if item[0] <= seq:
                break
            newer.append(item)
        newer.reverse()
        return newer

    def _drop(self, client, why):
        log.debug("live view: WebSocket client %s dropped: %s", client.name, why)
        if client in self._clients:
            self._clients.remove(client)
        try:
            self._selector.unregister(client.sock)
        except (KeyError, ValueError):
            pass
        try:
            client.sock.shutdown(socket.SHUT_RDWR)
        except OSError:
            pass
        client.sock.close()


def encode_row(row):
    """The row as compact JSON: floats to 7 significant digits (t_s to the microsecond), non-finite
    values as null."""
    parts = []
    for key, value in row.items():
        if isinstance(value, float):
            if not math.isfinite(value):
                text = "null"
            elif key == "t_s":
                text = "%.6f" % value
            else:
                text = "%.7g" % value
        elif isinstance(value, bool) or value is None:
            text = json.dumps(value)
        elif isinstance(value, int):
            text = str(value)
        else:
            text = json.dumps(str(value))
        parts.append('"%s":%s' % (key, text))
    return "{" + ",".join(parts) + "}"
