"""The RC-app protocol of the HC-05 Bluetooth link: one ASCII character per command.

F forward, B back, L left, R right, G forward-left, I forward-right, H back-left, J back-right,
S stop, 0-9 speed 0-90 %, q 100 %, W/w front lights on/off, U/u back lights on/off, V/v horn on/off,
X twice arms (the gesture below), x disarms (the app's "extra" switch; the supervisor decides), D stop
all. Thesis semantics (appendix VIII): F/B set the drive direction and it stays until another command;
L/R move the steering by `step_deg` per character inside the limits (apps resend while a button is
held). Any byte keeps the
link alive; after `link_timeout_s` of silence the drive stops and the bars go straight (centre_deg).
Unknown bytes are ignored and counted.

Text lines for a phone terminal app share the link (`get NAME`, `set NAME VALUE`, `save`, `list`;
sbmb.live.line_commands runs them). A line starts with `g`, `s` or `l` (no RC-app character is one of
these) and ends at CR or LF. Its alphabet is `LINE_CHARS`: lower-case letters but `x`, digits, `._-+`
and space. Any other byte aborts the line and is an RC-app character again at once, so every
upper-case command (S stop, D stop all, the drive and steering) and `x` act even in the middle of a
line; a line longer than `LINE_MAX` bytes is discarded to its end, one left unfinished for
`LINE_TIMEOUT_S` is dropped (`line_errors` counts both).

Arming is a gesture, never one byte: X, then X again `ARM_GAP_MIN_S` (0.1 s) to `ARM_GAP_MAX_S` (1 s)
later, with the link idle before the first X for at least `ARM_GAP_MIN_S` and between the two. Idle:
nothing, or only the bytes an idle app sends (`ARM_IDLE`: its resent S stop, and x, the off of a toggle
switch, so on-off-on of the app's extra switch is the gesture too). Any other byte, or an X closer than
`ARM_GAP_MIN_S` to the one before, starts over. A stray X, a burst of noise holding XX, or an X amid a
stream of other commands cannot arm: two presses of a hand, on an idle app, can.

`RcProtocol.feed(data, now_us)` and `check_link(now_us)` return events: ("drive", signed fraction of
full speed), ("steer_deg", angle), ("front_lights" | "back_lights" | "horn", bool), ("arm", True for
the arm gesture, False for x), ("stop_all", None), ("link", bool), ("line", text). `RcLink` reads a
serial port (pyserial with timeout=0, or MicroPython's UART) and is what a board offers as `commands`;
`reply(text)` answers a line; sbmb.control.ride turns the protocol's state into the drive and servo
outputs; the balancing loop turns the arm events into arm, disarm and reset requests (sbmb.core.arming)
and the link events into the supervisor's rc_link_lost failsafe. MicroPython-safe.
"""

from sbmb.errors import ConfigError

_DRIVE = {ord("F"): 1, ord("B"): -1, ord("S"): 0, ord("G"): 1, ord("I"): 1, ord("H"): -1, ord("J"): -1}
_STEER = {ord("L"): -1, ord("R"): 1, ord("G"): -1, ord("I"): 1, ord("H"): -1, ord("J"): 1}
_SWITCHES = {ord("W"): ("front_lights", True), ord("w"): ("front_lights", False),
             ord("U"): ("back_lights", True), ord("u"): ("back_lights", False),
             ord("V"): ("horn", True), ord("v"): ("horn", False)}
_ARM_PRESS = ord("X")
_DISARM = ord("x")
ARM_IDLE = b"Sx"
ARM_GAP_MIN_S = 0.1  # closer presses come from a burst of bytes, not a hand
ARM_GAP_MAX_S = 1.0
_DIGIT_0 = ord("0")
_DIGIT_9 = ord("9")
_FULL_SPEED = ord("q")
_STOP_ALL = ord("D")
_LINE_START = b"gsl"
LINE_CHARS = b"abcdefghijklmnopqrstuvwyz0123456789._-+ "
_CR, _LF = 13, 10
LINE_MAX = 64
LINE_TIMEOUT_S = 1.0


class RcProtocol:
    def __init__(self, min_deg=40.0, max_deg=140.0, centre_deg=90.0, step_deg=1.0, speed=1.0,
                 link_timeout_s=0.5):
        if not min_deg <= centre_deg <= max_deg:
            raise ConfigError("bluetooth: need min_deg <= centre_deg <= max_deg, got %r, %r, %r"
                              % (min_deg, centre_deg, max_deg))
        if not 0.0 <= speed <= 1.0:
            raise ConfigError("bluetooth: speed = %r must be a fraction 0 ... 1" % speed)
        self.min_deg = min_deg
        self.max_deg = max_deg
        self.step_deg = step_deg
        self.centre_deg = centre_deg
        self.link_timeout_us = int(link_timeout_s * 1e6)
        self.speed = speed  # commanded speed [fraction of full]
        self.direction = 0  # +1 forward, -1 back, 0 stopped
        self.steer_deg = centre_deg
        self.switches = {"front_lights": False, "back_lights": False, "horn": False}
        self.link_up = False
        self.last_byte_us = None
        self.bytes_seen = 0
        self.unknown_bytes = 0
        self.link_losses = 0
        self.line_errors = 0
        self._line = None  # the text line being received (bytearray), or None
        self._line_start_us = 0
        self._line_overflow = False
        self._after_line_cr = False
        self.arm_presses = 0  # X bytes seen
        self.arm_gestures = 0  # of them, the second X of a gesture (an arm event)
        self._arm_first_us = None  # the first X of a gesture under way, or None
        self._busy_us = None  # the last byte that breaks a gesture (not idle), or None

    def drive_fraction(self):
        """Signed drive command as a fraction of full speed (never more than `speed`)."""
        return self.direction * self.speed

    def feed(self, data, now_us):
        events = []
        if not data:
            return events
        if not self.link_up:
            self.link_up = True
            events.append(("link", True))
        self.last_byte_us = now_us
        for byte in data:
            self.bytes_seen += 1
            if not self._line_byte(byte, now_us, events):
                self._command(byte, now_us, events)
            else:  # a text line's byte (never S or x: they end a line)
                self._busy(now_us)
        return events

    def _busy(self, now_us):
        self._arm_first_us = None
        self._busy_us = now_us

    def _arm_press(self, now_us, events):
        """An X: the second of a gesture arms; the first waits for it; one too close starts over."""
        self.arm_presses += 1
        first, busy = self._arm_first_us, self._busy_us
        min_us, max_us = int(ARM_GAP_MIN_S * 1e6), int(ARM_GAP_MAX_S * 1e6)
        if first is not None and min_us <= now_us - first <= max_us:
            self._arm_first_us = None
            self.arm_gestures += 1
            events.append(("arm", True))
        elif (first is not None and now_us - first < min_us) or (busy is not None and now_us - busy < min_us):
            self._busy(now_us)
        else:
            self._arm_first_us = now_us

    def _line_byte(self, byte, now_us, events):
        """Takes the byte into a text line if it belongs to one; False: an RC-app character."""
        after_cr, self._after_line_cr = self._after_line_cr, False
        line = self._line
        if line is None:
            if byte in _LINE_START:
                self._line = bytearray((byte,))
                self._line_start_us = now_us
                self._line_overflow = False
                return True
            return after_cr and byte == _LF  # the LF of a CR LF line end
        if byte == _CR or byte == _LF:
            self._line = None
            self._after_line_cr = byte == _CR
            if self._line_overflow:
                self.line_errors += 1
            else:
                events.append(("line", bytes(line).decode()))
            return True
        if byte in LINE_CHARS and now_us - self._line_start_us <= int(LINE_TIMEOUT_S * 1e6):
            if len(line) < LINE_MAX:
                line.append(byte)
            else:
                self._line_overflow = True
            return True
        self._line = None
        self.line_errors += 1
        return False

    def check_link(self, now_us):
        events = []
        if self.link_up and now_us - self.last_byte_us > self.link_timeout_us:
            self.link_up = False
            self.link_losses += 1
            self._set_direction(0, events)
            self._steer_to(self.centre_deg, events)
            events.append(("link", False))
        return events

    def _command(self, byte, now_us, events):
        if byte == _ARM_PRESS:
            self._arm_press(now_us, events)
            return
        if byte not in ARM_IDLE:
            self._busy(now_us)
        known = False
        if byte in _DRIVE:
            self._set_direction(_DRIVE[byte], events)
            known = True
        if byte in _STEER:
            self._steer(_STEER[byte], events)
            known = True
        if known:
            return
        if _DIGIT_0 <= byte <= _DIGIT_9 or byte == _FULL_SPEED:
            self._set_speed(1.0 if byte == _FULL_SPEED else (byte - _DIGIT_0) / 10.0, events)
        elif byte in _SWITCHES:
            name, on = _SWITCHES[byte]
            self._switch(name, on, events)
        elif byte == _DISARM:
            events.append(("arm", False))
        elif byte == _STOP_ALL:
            self._set_direction(0, events)
            for name in ("front_lights", "back_lights", "horn"):
                self._switch(name, False, events)
            events.append(("stop_all", None))
        else:
            self.unknown_bytes += 1

    def _set_direction(self, direction, events):
        if direction != self.direction:
            self.direction = direction
            events.append(("drive", self.drive_fraction()))

    def _set_speed(self, speed, events):
        if speed != self.speed:
            self.speed = speed
            if self.direction:
                events.append(("drive", self.drive_fraction()))

    def _steer(self, sign, events):
        self._steer_to(self.steer_deg + sign * self.step_deg, events)

    def _steer_to(self, angle, events):
        angle = max(self.min_deg, min(self.max_deg, angle))
        if angle != self.steer_deg:
            self.steer_deg = angle
            events.append(("steer_deg", angle))

    def _switch(self, name, on, events):
        if self.switches[name] != on:
            self.switches[name] = on
            events.append((name, on))


class RcLink:
    """The board's `commands`: drains the serial port and returns the protocol's events. A MicroPython
    UART is asked `any()` first and read only for what it holds: its `read` on an empty port costs
    ~1 ms of a Pico's period (measured on the emulated RP2040), `any()` ~20 us. Answers to text lines
    (`reply`, from any thread) are written by `poll`, so the port has one writer and a line from the
    tuner's worker never lands inside a line from the loop."""

    def __init__(self, port, clock, protocol, chunk=64):
        self.port = port
        self.clock = clock
        self.protocol = protocol
        self.chunk = chunk
        self._waiting = getattr(port, "any", None)
        self._answers = []

    def poll(self):
        answers = self._answers
        while answers:
            self.port.write(answers.pop(0))
        events = []
        waiting, chunk = self._waiting, self.chunk
        while True:
            if waiting is not None:
                n = waiting()
                if not n:
                    break
                data = self.port.read(min(n, chunk))
            else:
                data = self.port.read(chunk)
            if not data:
                break
            events.extend(self.protocol.feed(data, self.clock.now_us()))
            if len(data) < self.chunk:
                break
        events.extend(self.protocol.check_link(self.clock.now_us()))
        return events

    def reply(self, text):
        """Queues an answer to a text line (CR LF ended, for phone terminal apps) for the next poll."""
        self._answers.append((text + "\r\n").encode())
