"""The fuzz corpus for the live server: malformed HTTP requests and WebSocket frames, kept with the
tests so every run sends the same ones.

`requests(token)`: [(label, bytes)], hand-picked cases beside seeded mutations (bytes flipped, cut,
repeated, inserted) of the page's own requests. `frames()`: [(label, bytes)] sent after a valid
handshake, hand-picked beside seeded random frames (any first byte, any length form, masked or not).
"""

import random
import struct

SEED = 6455
MUTATIONS = 300
RANDOM_FRAMES = 200


def templates(token):
    t = token.encode()
    body = b'{"name": "balance.target_deg", "value": 0.5}'
    return [
        b"GET /info?token=" + t
        + b" HTTP/1.1\r\nHost: 127.0.0.1:8765\r\nOrigin: http://127.0.0.1:8765\r\n\r\n",
        b"POST /params HTTP/1.1\r\nHost: 127.0.0.1\r\nAuthorization: Bearer " + t +
        b"\r\nContent-Type: application/json\r\nContent-Length: %d\r\n\r\n" % len(body) + body,
        b"GET /ws?token=" + t
        + b" HTTP/1.1\r\nHost: localhost\r\nUpgrade: websocket\r\nConnection: Upgrade\r\n"
        b"Sec-WebSocket-Key: dGhlIHNhbXBsZSBub25jZQ==\r\nSec-WebSocket-Version: 13\r\n\r\n",
        b"GET /params HTTP/1.1\r\nHost: [::1]:8765\r\nAuthorization: Bearer " + t
        + b"\r\nConnection: close\r\n\r\n",
    ]


HAND_PICKED_REQUESTS = [
    b"", b"\r\n", b"\r\n\r\n", b"GET\r\n\r\n", b"GET / HTTP/1.1", b"GET / HTTP/1.1\r\n", b"\x00" * 64,
    b"\xff\xfe\xfd" * 100, b"GET / HTTP/1.1\r\nHost: \xff\xfe\r\n\r\n",
    b"GET /\xff HTTP/1.1\r\nHost: a\r\n\r\n",
    b"GET /%00 HTTP/1.1\r\nHost: 127.0.0.1\r\n\r\n",
    b"GET /static/../../etc/passwd HTTP/1.1\r\nHost: 127.0.0.1\r\n\r\n",
    b"GET /static/%2e%2e/server.py HTTP/1.1\r\nHost: 127.0.0.1\r\n\r\n",
    b"GET /info?token=%ff%fe HTTP/1.1\r\nHost: 127.0.0.1\r\n\r\n",
    b"GET /info?token=" + b"a" * 3000 + b" HTTP/1.1\r\nHost: 127.0.0.1\r\n\r\n",
    b"GET /info HTTP/1.1\r\nHost: 127.0.0.1\r\nAuthorization: Bearer\r\n\r\n",
    b"GET /info HTTP/1.1\r\nHost: 127.0.0.1\r\nAuthorization: Bearer \xff\xfe\r\n\r\n",
    b"GET /info HTTP/1.1\r\nHost: 127.0.0.1\r\nAuthorization: " + b"B" * 10000 + b"\r\n\r\n",
    b"GET /info HTTP/1.1\r\nHost: 127.0.0.1\r\nOrigin: \xff\r\n\r\n",
    b"GET /info HTTP/1.1\r\nHost: 127.0.0.1\r\nOrigin: http://[::1\r\n\r\n",
    b"GET /info HTTP/1.1\r\nHost: 127.0.0.1\r\nOrigin: http://127.0.0.1:99999999\r\n\r\n",
    b"GET /info HTTP/1.1\r\nHost: :80\r\n\r\n", b"GET /info HTTP/1.1\r\nHost: [zz]:80\r\n\r\n",
    b"GET /info HTTP/1.1\r\nHost: 127.0.0.1:-1\r\n\r\n",
    b"GET /info HTTP/1.1\r\nHost: 127.0.0.1:\xd9\xa1\r\n\r\n",
    b"GET /info HTTP/1.1\r\nHost: 127.0.0.1\r\nContent-Length: \xd9\xa1\r\n\r\n",
    b"GET /info HTTP/1.1\r\nHost: 127.0.0.1\r\nContent-Length: 5\r\n\r\nabc",
    b"POST /params HTTP/1.1\r\nHost: 127.0.0.1\r\nContent-Length: 18446744073709551617\r\n\r\n",
    b"POST /params HTTP/1.1\r\nHost: 127.0.0.1\r\nContent-Length: 0000000000000000000000000004\r\n\r\n{}{}",
    b"POST /params HTTP/1.1\r\nHost: 127.0.0.1\r\nContent-Type: application/json; charset=\xff\r\n"
    b"Content-Length: 2\r\n\r\n{}",
    b"GET /ws HTTP/1.1\r\nHost: 127.0.0.1\r\nUpgrade: websocket\r\nConnection: Upgrade\r\n"
    b"Sec-WebSocket-Key: \xc3\xa9\xc3\xa9\xc3\xa9\xc3\xa9\xc3\xa9\xc3\xa9\xc3\xa9\xc3\xa9\xc3\xa9\xc3\xa9=="
    b"\r\nSec-WebSocket-Version: 13\r\n\r\n",
    b"GET /ws HTTP/1.1\r\nHost: 127.0.0.1\r\nUpgrade: websocket\r\nConnection: Upgrade\r\n"
    b"Sec-WebSocket-Key: dGhlIHNhbXBsZSBub25jZQ==\r\nSec-WebSocket-Version: 13\xff\r\n\r\n",
    b"PRI * HTTP/2.0\r\n\r\nSM\r\n\r\n", b"GET / HTTP/0.9\r\n\r\n", b"GET / HTTP/1.1\r\nHost: a\r\n" * 50,
    b"GET / HTTP/1.1\r\nHost: 127.0.0.1\r\n\r\n" * 20,
]


def _mutate(rng, data):
    data = bytearray(data)
    for _ in range(rng.randint(1, 4)):
        kind = rng.randrange(6)
        i = rng.randrange(len(data) + 1)
        if kind == 0 and data:
            data[min(i, len(data) - 1)] = rng.randrange(256)
        elif kind == 1:
            del data[i:]
        elif kind == 2:
            data[i:i] = bytes(rng.randrange(256) for _ in range(rng.randint(1, 16)))
        elif kind == 3:
            j = rng.randrange(len(data) + 1)
            data[i:i] = data[min(i, j):max(i, j)] * rng.randint(2, 50)
        elif kind == 4:
            data[i:i] = rng.choice([b"\r\n", b"\n", b":", b" ", b"\x00", b"%", b"?token=", b"\r\n\r\n",
                                    b"\xc3"])
        else:
            j = rng.randrange(len(data) + 1)
            del data[min(i, j):max(i, j)]
    return bytes(data)


def requests(token):
    rng = random.Random(SEED)
    out = [("hand-picked %d" % i, r) for i, r in enumerate(HAND_PICKED_REQUESTS)]
    base = templates(token)
    for i in range(MUTATIONS):
        out.append(("mutation %d" % i, _mutate(rng, rng.choice(base))))
    return out


def _frame(first, second, length_bytes, mask, payload):
    return bytes([first, second]) + length_bytes + mask + payload


def frames():
    rng = random.Random(SEED + 1)
    mask = b"\x01\x02\x03\x04"
    hand = [
        b"\x81", b"\x81\x80", b"\x81\xfe\x00", b"\x81\xff" + b"\xff" * 8, b"\x81\xff" + b"\x7f" + b"\xff" * 7,
        b"\x89\x80" + mask, b"\x8a\x80" + mask, b"\x88\x80" + mask, b"\x88\x81" + mask + b"\x00",
        b"\x80\x80" + mask, b"\x00\x80" + mask, b"\x01\x80" + mask + b"\x81\x80" + mask,
        b"\x81\x85" + mask + b"\xff" * 5, b"\xf1\x80" + mask, b"\x8f\x80" + mask, b"\x81\x7f" + b"\x00" * 8,
        _frame(0x81, 0xFE, struct.pack("!H", 65535), mask, b""), b"\x82\x84" + mask + b"\x00\x00\x00\x00",
    ]
    out = [("hand-picked frame %d" % i, f) for i, f in enumerate(hand)]
    for i in range(RANDOM_FRAMES):
        parts = []
        for _ in range(rng.randint(1, 4)):
            n = rng.choice([0, 1, 2, 125, 126, 127, 200, rng.randrange(300)])
            form = rng.randrange(3)
            if form == 0:
                second, length = min(n, 127) if n <= 125 else rng.choice([126, 127]), b""
                if second == 126:
                    length = struct.pack("!H", n)
                elif second == 127:
                    length = struct.pack("!Q", n)
            elif form == 1:
                second, length = 126, struct.pack("!H", n)
            else:
                second, length = 127, struct.pack("!Q", n if rng.random() < 0.8 else rng.getrandbits(64))
            masked = rng.random() < 0.8
            payload = bytes(rng.randrange(256) for _ in range(min(n, 300)))
            parts.append(_frame(rng.randrange(256), second | (0x80 if masked else 0), length,
                                bytes(rng.randrange(256) for _ in range(4)) if masked else b"", payload))
        out.append(("random frames %d" % i, b"".join(parts)))
    return out
