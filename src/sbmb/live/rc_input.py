"""More ways in for the RC app's characters: the live page (POST /rc) and a pseudo-terminal (--rc-pty).

Every source feeds the board's one RC parser (sbmb.hal.bluetooth.RcProtocol), so the page's and a
terminal's characters are the Bluetooth module's: the same commands, the same link timeout (silence
stops the drive and straightens the bars: the supervisor's rc_link_lost), the same arm gesture rules.
`with_rc_inputs(board, sources)` gives the board `commands` that drain each source into that parser,
then its own link (a board without an RC link gets one, on the board's clock).

The page's port (`PagePort`) takes only the drive characters (`PAGE_CHARS`: F B L R G I H J S, the
speeds 0-9 and q, D stop all): arming stays the page's Arm button (sbmb.live.arming), the text lines
its parameter panel. It is rate limited like the link it stands in for: at most `RATE_BYTES_S`
characters a second (the HC-05's 9600 baud) with bursts of `BURST`, `MAX_CHARS` per request.
"""

import threading
import time

from sbmb.hal.bluetooth import RcLink, RcProtocol
from sbmb.sim.rides import RESEND_S, turn_servo_steps

PAGE_CHARS = "FBLRGIHJS0123456789qD"
MAX_CHARS = 16
RATE_BYTES_S = 960.0  # 9600 baud, 10 bits a byte
BURST = 64
READ_CHUNK = 64


def drive_info(params):
    """What the page's drive controls need (GET /info "drive"): the characters it may send, how often
    a held control is resent (as the RC app), and how many steering characters make a full turn (a
    0.2 g turn at the app's 100 %, at most 20 deg of steer, as `sbmb ride`'s turns)."""
    return {"chars": PAGE_CHARS, "resend_s": RESEND_S,
            "steer_steps": turn_servo_steps(params, params.ride.top_speed_m_s)}


class PagePort:
    """The page's characters, waiting for the loop's next poll (`read(n)` as a non-blocking pyserial
    port). `write(text)` -> (200, "") when queued, (400, why) for what is not the page's characters,
    (429, why) over the rate."""

    def __init__(self, rate_bytes_s=RATE_BYTES_S, burst=BURST, now_s=time.monotonic):
        self.protocol = None  # the parser it feeds (with_rc_inputs sets it): what `state()` reports
        self.rate_bytes_s = rate_bytes_s
        self.burst = burst
        self.now_s = now_s
        self.received = 0  # characters queued so far
        self.refused = 0  # requests refused (bad characters, over the rate)
        self._lock = threading.Lock()
        self._pending = bytearray()
        self._budget = float(burst)
        self._budget_at_s = now_s()

    def write(self, text):
        if not isinstance(text, str) or not text:
            return self._refuse("chars: expected a string of 1 ... %d RC-app characters, got %r"
                                % (MAX_CHARS, text))
        if len(text) > MAX_CHARS:
            return self._refuse("chars: %d characters in one request, at most %d" % (len(text), MAX_CHARS))
        for i, ch in enumerate(text):
            if ch not in PAGE_CHARS:
                return self._refuse("chars[%d] = %r is not one of the page's RC-app characters %s (arming is "
                                    "the Arm button, parameters the panel)" % (i, ch[:1], PAGE_CHARS))
        with self._lock:
            now = self.now_s()
            self._budget = min(float(self.burst),
                               self._budget + (now - self._budget_at_s) * self.rate_bytes_s)
            self._budget_at_s = now
            if len(text) > self._budget or len(self._pending) + len(text) > self.burst:
                self.refused += 1
                return 429, ("over the link's rate (%.0f characters/s, bursts of %d): dropped"
                             % (self.rate_bytes_s, self.burst))
            self._budget -= len(text)
            self._pending.extend(text.encode("ascii"))
            self.received += len(text)
        return 200, ""

    def state(self):
        """What the parser made of the characters so far: {"link_up", "drive", "steer_deg", "centre_deg"}."""
        rc = self.protocol
        if rc is None:
            return {}
        return {"link_up": rc.link_up, "drive": rc.drive_fraction(), "steer_deg": rc.steer_deg,
                "centre_deg": rc.centre_deg}

    def _refuse(self, why):
        with self._lock:
            self.refused += 1
        return 400, why

    def read(self, n):
        with self._lock:
            data = bytes(self._pending[:n])
            del self._pending[:n]
        return data


class NoPort:
    """A board without an RC link of its own: nothing to read, replies dropped."""

    def read(self, n):
        return b""

    def write(self, data):
        return len(data)


class RcInputs:
    """A board's `commands` with more sources: each poll drains `sources` (ports with `read(n)`) into
    the link's parser, then polls the link itself (its own bytes and the link timeout)."""

    def __init__(self, link, clock, sources):
        self.link = link
        self.protocol = link.protocol
        self.clock = clock
        self.sources = list(sources)

    def poll(self):
        events = []
        for source in self.sources:
            while True:
                data = source.read(READ_CHUNK)
                if not data:
                    break
                events.extend(self.protocol.feed(data, self.clock.now_us()))
                if len(data) < READ_CHUNK:
                    break
        events.extend(self.link.poll())
        return events

    def reply(self, text):
        reply = getattr(self.link, "reply", None)
        if reply is not None:
            reply(text)


def with_rc_inputs(board, params, sources, link_port=None):
    """Gives `board` commands reading `sources` into its RC parser; a board without an RC link gets
    one on `link_port` (default: none) with the parser of the board's servo range ([steer_servo] of
    the bike when the board has no servo). Returns the commands."""
    link = board.commands
    if link is None:
        servo = board.steer_servo
        if servo is not None:
            limits = (servo.min_deg, servo.max_deg, servo.centre_deg)
        else:
            s = params.steer_servo
            limits = (s.min_angle_deg, s.max_angle_deg, s.centre_angle_deg)
        link = RcLink(link_port if link_port is not None else NoPort(), board.clock, RcProtocol(*limits))
    elif link_port is not None:
        sources = list(sources) + [link_port]
    for source in sources:
        if isinstance(source, PagePort):
            source.protocol = link.protocol
    board.commands = RcInputs(link, board.clock, sources)
    return board.commands
