"""One set of value checks for every settings reader (bike configuration, board files, estimator
settings, IMU driver settings, calibration and gains files, tunables, --set options): a value is of
the kind its default says and finite, within MAGNITUDE_MAX, or within the range the caller names.
Errors name `where` (file, section, key) and what was expected. MicroPython-safe."""

from sbmb.errors import ConfigError

MAGNITUDE_MAX = 1e12  # no setting of a bike is larger: beyond it the numbers overflow


def _range_text(lo, hi):
    if lo is None:
        return "at most %g" % hi
    if hi is None:
        return "at least %g" % lo
    return "%g ... %g" % (lo, hi)


def _in_range(value, where, lo, hi):
    """|value| <= MAGNITUDE_MAX and, when given, lo <= value and value <= hi."""
    if abs(value) > MAGNITUDE_MAX:
        raise ConfigError("%s = %r is out of range: expected a magnitude at most %g"
                          % (where, value, MAGNITUDE_MAX))
    if (lo is not None and value < lo) or (hi is not None and value > hi):
        raise ConfigError("%s = %r is out of range: expected %s" % (where, value, _range_text(lo, hi)))


def number(value, where, lo=None, hi=None):
    """value as a finite float (an int is a number too, a bool is not), |value| <= MAGNITUDE_MAX and,
    when given, lo <= value and value <= hi."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ConfigError("%s: expected a number, got %r" % (where, value))
    if value != value or value in (float("inf"), float("-inf")):
        raise ConfigError("%s: expected a finite number, got %r" % (where, value))
    _in_range(value, where, lo, hi)
    return float(value)


def integer(value, where, lo=None, hi=None):
    """value as an int (a bool is not one), |value| <= MAGNITUDE_MAX and, when given, within lo ... hi."""
    if isinstance(value, bool) or not isinstance(value, int):
        raise ConfigError("%s: expected an integer, got %r" % (where, value))
    _in_range(value, where, lo, hi)
    return value


def string(value, where):
    if not isinstance(value, str):
        raise ConfigError("%s: expected a string, got %r" % (where, value))
    return value


def parse_number(text, where, lo=None, hi=None):
    """number() of a value typed as text (an option, a --set pair, a line of the RC link)."""
    try:
        value = float(text)
    except (TypeError, ValueError):
        raise ConfigError("%s: expected a number, got %r" % (where, text)) from None
    return number(value, where, lo, hi)


def numbers(value, n, where):
    """value as a tuple of n numbers (each checked by number(), named where[k])."""
    if not isinstance(value, (list, tuple)) or len(value) != n:
        raise ConfigError("%s: expected a list of %d numbers, got %r" % (where, n, value))
    return tuple(number(value[k], "%s[%d]" % (where, k)) for k in range(n))


def matrix(value, rows, cols, where):
    """value as a tuple of `rows` tuples of `cols` numbers (each checked by number())."""
    if not isinstance(value, (list, tuple)) or len(value) != rows or \
            not all(isinstance(r, (list, tuple)) and len(r) == cols for r in value):
        raise ConfigError("%s: expected a %dx%d matrix (%d lists of %d numbers), got %r"
                          % (where, rows, cols, rows, cols, value))
    return tuple(numbers(value[k], cols, "%s[%d]" % (where, k)) for k in range(rows))


def typed_like(value, default, where):
    """value checked to be of its default's kind: true/false, an integer, a finite number (returned as
    a float), a string, or a list of those (as long as the default's); a None default (derived when
    absent) takes a number."""
    if isinstance(default, bool):
        if not isinstance(value, bool):
            raise ConfigError("%s = %r: expected true or false" % (where, value))
        return value
    if isinstance(default, int):
        return integer(value, where)
    if isinstance(default, float) or default is None:
        return number(value, where)
    if isinstance(default, str):
        return string(value, where)
    if isinstance(default, (list, tuple)):
        if not isinstance(value, (list, tuple)) or (default and len(value) != len(default)):
            raise ConfigError("%s: expected a list of %d, got %r" % (where, len(default), value))
        return [typed_like(v, default[0] if default else v, where) for v in value]
    return value
