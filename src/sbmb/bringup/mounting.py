"""The IMU's 90-degree mounting from three held poses (after ArduPilot's accelerometer orientation
check): upright, tilted right (right side down), tilted forward (front down).

At rest the accelerometer reads the specific force, (0, 0, -g) upright in the body frame FRD; a tilt
to the right adds -g sin(roll) along body y, a tilt forward -g sin(|pitch|) along body x. So in the
frame the board delivers, body z is the axis against the upright reading, body y the one the right
tilt's reading leaves along -y, body x the forward tilt's. Each is snapped to the nearest signed axis;
the three must form a rotation, and the board file's alignment composed with it is the true mounting.
"""

import math

from sbmb.hal.alignment import compose, format_alignment

MIN_TILT_DEG = 20.0   # a tilt smaller than this cannot tell one axis from another
MAX_OFF_AXIS_DEG = 30.0  # a reading further than this from any axis: not a 90-degree mounting, or not held so
BODY_NAMES = {(0, 1): "forward", (0, -1): "back", (1, 1): "right", (1, -1): "left", (2, 1): "down",
              (2, -1): "up"}
CHIP_AXES = "xyz"


def _norm(v):
    return math.sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2])


def _snap(v):
    """(axis index, sign, degrees off that axis) of the signed axis nearest v's direction."""
    i = max(range(3), key=lambda k: abs(v[k]))
    n = _norm(v)
    off = math.degrees(math.acos(min(1.0, abs(v[i]) / n))) if n > 0 else 90.0
    return i, 1 if v[i] > 0 else -1, off


def _angle_deg(a, b):
    cos = (a[0] * b[0] + a[1] * b[1] + a[2] * b[2]) / (_norm(a) * _norm(b))
    return math.degrees(math.acos(max(-1.0, min(1.0, cos))))


def _orthogonal(v, axis):
    """v without its component along the (index, sign) axis."""
    out = list(v)
    out[axis[0]] = 0.0
    return out


def find_correction(upright, right, forward):
    """(correction, problem): the alignment (sbmb.hal.alignment's parsed form) that takes the delivered
    frame to the body frame, from the mean accelerometer readings [m/s^2] of the three poses; or
    (None, what went wrong)."""
    for name, reading in (("tilted right", right), ("tilted forward", forward)):
        tilt = _angle_deg(upright, reading)
        if tilt < MIN_TILT_DEG:
            return None, ("%s, the reading moved only %.0f deg from upright: tilt further (about 45 deg)"
                          % (name, tilt))
    z = _snap([-a for a in upright])
    y = _snap([-a for a in _orthogonal(right, z)])
    x = _snap([-a for a in _orthogonal(forward, z)])
    for name, axis in (("upright", z), ("tilted right", y), ("tilted forward", x)):
        if axis[2] > MAX_OFF_AXIS_DEG:
            return None, ("%s, gravity is %.0f deg from the nearest axis: hold the poses as asked (a chip "
                          "mounted at an angle other than a multiple of 90 deg needs a mount that squares it)"
                          % (name, axis[2]))
    if len(set((x[0], y[0], z[0]))) < 3:
        return None, "the tilts moved gravity along the same axis twice: tilt right, then forward, as asked"
    correction = ((x[0], x[1]), (y[0], y[1]), (z[0], z[1]))
    cross = _cross(_unit(x), _unit(y))
    if cross != _unit(z):
        return None, ("the tilts fit no rigid mounting (a mirror image): was the first tilt to the right "
                      "(right side down) and the second forward (front down)?")
    return correction, None


def _unit(axis):
    v = [0, 0, 0]
    v[axis[0]] = axis[1]
    return v


def _cross(a, b):
    return [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]


def true_alignment(correction, configured):
    """The chip's mounting: the correction applied after the board file's alignment (both parsed)."""
    return compose(correction, configured)


def describe(alignment):
    """Where each chip axis points on the bike, e.g. "chip x points left, chip y back, chip z up"."""
    where = {}
    for body_index, (chip_index, sign) in enumerate(alignment):
        where[chip_index] = BODY_NAMES[(body_index, sign)]
    face = "face up" if where[2] == "up" else "face down" if where[2] == "down" else "on its edge"
    return "chip x points %s, chip y %s, chip z %s (the chip %s)" % (where[0], where[1], where[2], face)


def alignment_text(alignment):
    return "[%s]" % ", ".join('"%s"' % a for a in format_alignment(alignment))
