"""A bring-up step's outcome, and the sampling the steps share."""

import math

from sbmb.errors import SensorFault

STILL_RAD_S = 0.1       # |gyr| below this counts as held still (above any turn-on bias)
GRAVITY_TOLERANCE = 0.15  # a still reading's |acc| within this fraction of g


class Result:
    """passed; finding: what was seen (and what to do, when it failed); fix: {section: {key: value}}
    for the board file ({} when nothing to change); stop: later steps cannot run until this is fixed."""

    def __init__(self, passed, finding, fix=None, stop=False):
        self.passed = passed
        self.finding = finding
        self.fix = fix or {}
        self.stop = stop

    def as_dict(self, name):
        return {"name": name, "passed": self.passed, "finding": self.finding, "fix": self.fix}


class StepFailed(Exception):
    """Raised inside a step: it failed for the reason given (and later steps must wait)."""

    def __init__(self, finding, stop=True):
        Exception.__init__(self, finding)
        self.finding = finding
        self.stop = stop


IDLE_US = 20000


def wait_s(board, seconds):
    """Lets `seconds` pass on the board's clock, keeping a board with `idle()` alive meanwhile (the
    bridge's Nano stops its outputs after 0.2 s without a frame)."""
    clock = board.clock
    idle = getattr(board, "idle", None)
    end = clock.now_us() + int(round(seconds * 1e6))
    while clock.now_us() < end:
        clock.sleep_until_us(min(end, clock.now_us() + IDLE_US) if idle is not None else end)
        if idle is not None:
            idle()


def record(board, seconds, rate_hz, during=None):
    """[(t [s from the start], ImuSample)] read at rate_hz for `seconds`; during(t) runs before each read."""
    clock = board.clock
    period_us = int(round(1e6 / rate_hz))
    start = clock.now_us()
    out = []
    n = int(round(seconds * rate_hz))
    for k in range(1, n + 1):
        clock.sleep_until_us(start + k * period_us)
        t = (clock.now_us() - start) * 1e-6
        if during is not None:
            during(t)
        try:
            out.append((t, board.imu.read()))
        except SensorFault as exc:
            raise StepFailed("the IMU stopped answering: %s" % exc) from None
    return out


def still_mean(board, seconds, rate_hz, g_m_s2, pose):
    """The mean accelerometer reading [m/s^2] over a held pose; StepFailed when it was not still."""
    samples = record(board, seconds, rate_hz)
    worst = max(math.sqrt(sum(g * g for g in s.gyr)) for _, s in samples)
    acc = [sum(s.acc[i] for _, s in samples) / len(samples) for i in range(3)]
    norm = math.sqrt(sum(a * a for a in acc))
    if worst > STILL_RAD_S:
        raise StepFailed("%s: the bike turned at up to %.0f deg/s while it should be still: hold it still "
                         "and run the step again" % (pose, math.degrees(worst)), stop=True)
    if abs(norm - g_m_s2) > GRAVITY_TOLERANCE * g_m_s2:
        raise StepFailed("%s: the accelerometer reads |a| = %.2f m/s^2 at rest, expected about %.2f: check "
                         "the [imu] accel_range_g against the chip's" % (pose, norm, g_m_s2), stop=True)
    return acc


def fmt_vec(v, fmt="%+.2f"):
    return "(" + ", ".join(fmt % x for x in v) + ")"
