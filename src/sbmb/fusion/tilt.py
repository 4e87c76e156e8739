"""Roll and pitch [rad] of the body from a specific-force vector in FRD (at rest: (0, 0, -g))."""

import math


def roll_from_acc(acc):
    """Roll [rad] (right side down > 0) from specific force acc (x, y, z) [m/s^2], body FRD."""
    return math.atan2(-acc[1], -acc[2])


def pitch_from_acc(acc):
    """Pitch [rad] (nose up > 0) from specific force acc (x, y, z) [m/s^2], body FRD."""
    ax, ay, az = acc
    return math.atan2(ax, math.sqrt(ay * ay + az * az))
