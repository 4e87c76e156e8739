"""A raw client for the live server's tests: bytes as written, on a real socket, no library in between
(an HTTP or WebSocket library would refuse to send most of what these tests send)."""

import os
import socket
import struct

KEY = b"dGhlIHNhbXBsZSBub25jZQ=="
# How long a client waits for the server's next bytes: generous, as the machine may be loaded. Every
# exchange of the tests ends with the server closing; going quiet this long is a failure, never an answer.
WAIT_S = 30.0


def exchange(port, data, timeout_s=WAIT_S, half_close=True):
    """Sends data, then (half_close) ends the sending side; returns all the server wrote until it closed
    or went quiet for timeout_s."""
    with socket.create_connection(("127.0.0.1", port), timeout=timeout_s) as sock:
        try:
            sock.sendall(data)
            if half_close:
                sock.shutdown(socket.SHUT_WR)
        except OSError:
            pass  # the server may close before it read everything (a 413 does)
        return read_all(sock)


def read_all(sock):
    out = b""
    while True:
        try:
            chunk = sock.recv(65536)
        except (socket.timeout, ConnectionResetError):
            return out
        if not chunk:
            return out
        out += chunk


def status(answer):
    """The status code of an HTTP answer (None for no answer)."""
    if not answer:
        return None
    line = answer.split(b"\r\n", 1)[0].split(b" ")
    assert line[0] == b"HTTP/1.1" and len(line[1]) == 3 and line[1].isdigit(), answer[:200]
    return int(line[1])


def handshake(token, path=b"/ws", extra=b"", version=b"13", key=KEY):
    return (b"GET " + path + b"?token=" + token.encode()
            + b" HTTP/1.1\r\nHost: 127.0.0.1\r\nUpgrade: websocket\r\n"
            b"Connection: Upgrade\r\nSec-WebSocket-Key: " + key + b"\r\nSec-WebSocket-Version: " + version
            + b"\r\n" + extra + b"\r\n")


def client_frame(opcode, payload=b"", fin=True, rsv=0, masked=True, length=None, long_form=False):
    """A client frame; `length` overrides the length field, `long_form` uses the 64-bit length field."""
    n = len(payload) if length is None else length
    first = (0x80 if fin else 0) | (rsv << 4) | opcode
    mask_bit = 0x80 if masked else 0
    if long_form or n > 65535:
        header = struct.pack("!BBQ", first, mask_bit | 127, n)
    elif n > 125:
        header = struct.pack("!BBH", first, mask_bit | 126, n)
    else:
        header = struct.pack("!BB", first, mask_bit | n)
    if not masked:
        return header + payload
    mask = os.urandom(4)
    return header + mask + bytes(b ^ mask[i % 4] for i, b in enumerate(payload))


def server_frames(data):
    """[(opcode, payload)] of the server's frames in data (unmasked), the rest ignored."""
    frames = []
    while len(data) >= 2:
        opcode, n, start = data[0] & 0x0F, data[1] & 0x7F, 2
        if n == 126:
            n, start = struct.unpack("!H", data[2:4])[0], 4
        elif n == 127:
            n, start = struct.unpack("!Q", data[2:10])[0], 10
        if len(data) < start + n:
            break
        frames.append((opcode, data[start:start + n]))
        data = data[start + n:]
    return frames


def after_handshake(answer):
    """The bytes after the 101's head."""
    head, _, rest = answer.partition(b"\r\n\r\n")
    assert head.startswith(b"HTTP/1.1 101 "), answer[:300]
    return rest


def close_code(frames):
    """The code of the server's close frame, None when it sent none."""
    for opcode, payload in frames:
        if opcode == 0x8:
            return struct.unpack("!H", payload[:2])[0] if len(payload) >= 2 else 1005
    return None
