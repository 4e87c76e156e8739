"""Finite numbers and limits, for the loop and the controllers (MicroPython-safe)."""

import math


def is_finite(x):
    """True for a finite int or float (False for NaN, inf and anything that is not a number)."""
    try:
        return math.isfinite(x)
    except TypeError:
        return False


def all_finite(values):
    for v in values:
        if not is_finite(v):
            return False
    return True


def clamp(value, limit):
    """value limited to +-limit; NaN and +-inf stay what they are (a controller's limit must not turn
    them into full scale: max(-6, min(6, nan)) is 6 in Python), so that the supervisor sees them."""
    if not is_finite(value):
        return value
    return -limit if value < -limit else limit if value > limit else value


def safe_pwm(value, pwm_max):
    """A PWM command as an int within +-pwm_max; 0 for NaN, inf or a non-number (never full scale)."""
    if isinstance(value, bool) or not is_finite(value):
        return 0
    value = int(round(value))
    return -pwm_max if value < -pwm_max else pwm_max if value > pwm_max else value
