"""Option types shared by the commands: argparse rejects a bad value with one line naming the option."""

import argparse
import math

from sbmb.errors import ConfigError, UserError


def _positive(number, quantity, unit, most):
    """A parser of finite values > 0 and <= most; the messages name the number and the quantity with its
    unit."""

    def parse(text):
        try:
            value = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError("expected %s, got %r" % (number, text)) from None
        if not (math.isfinite(value) and value > 0.0):
            raise argparse.ArgumentTypeError("expected %s > 0 %s, got %s" % (quantity, unit, text))
        if value > most:
            raise argparse.ArgumentTypeError("expected %s of at most %g %s, got %s"
                                             % (quantity, most, unit, text))
        return value

    return parse


positive_seconds = _positive("a number of seconds", "a duration", "s", 1e6)  # [s]; 1e6 s = 11.6 days
# [m/s]; the riding model holds to a few m/s
positive_speed = _positive("a speed in m/s", "a speed", "m/s", 50.0)


def _within(quantity, unit, lo, hi):
    """A parser of finite values lo ... hi [unit]."""

    def parse(text):
        try:
            value = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError("expected %s in %s, got %r" % (quantity, unit, text)) from None
        if not (math.isfinite(value) and lo <= value <= hi):
            raise argparse.ArgumentTypeError("expected %s of %g ... %g %s, got %s"
                                             % (quantity, lo, hi, unit, text))
        return value

    return parse


lean_degrees = _within("a lean", "deg", -45.0, 45.0)  # an initial lean the simulated bike starts from
push_torque = _within("a torque", "N m", -100.0, 100.0)
time_seconds = _within("a time", "s", 0.0, 1e6)


def job_count(text):
    """A number of worker processes, 1 or more."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError("expected a number of processes, got %r" % text) from None
    if value < 1:
        raise argparse.ArgumentTypeError("expected at least 1 process, got %s" % text)
    return value


def add_jobs(parser):
    """--jobs N: the processes a sweep's independent simulations run on (sbmb.sim.parallel)."""
    parser.add_argument("--jobs", type=job_count, default=None, metavar="N",
                        help="processes for the independent simulations (default: the machine's cores); the "
                             "results are the same as with 1; wall and CPU time on stderr")


def add_rate(parser, what, default="the configuration's [loop] rate_hz"):
    """--rate-hz HZ: the loop's rate instead of `default`'s; `what` ends the help."""
    parser.add_argument("--rate-hz", type=float, metavar="HZ",
                        help="the loop's rate (default: %s), %s" % (default, what))


def at_rate(params, rate_hz):
    """params with the loop at --rate-hz (None: unchanged); out of the configuration's range: one line."""
    if rate_hz is None or params is None:
        return params
    try:
        return params.replace(loop__rate_hz=rate_hz)
    except ConfigError as exc:
        raise UserError("--rate-hz %g: %s" % (rate_hz, exc)) from None
