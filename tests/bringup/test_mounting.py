"""The mounting from three held poses (sbmb.bringup.mounting): every 90-degree mounting under every board
file alignment, and the poses that cannot tell."""

import math

import pytest

from sbmb.bringup.mounting import describe, find_correction, true_alignment
from sbmb.hal.alignment import all_rotations, body_to_chip, chip_to_body, parse_alignment

G = 9.81


def pose(roll_deg, pitch_deg):
    """Specific force [m/s^2] in the body frame FRD at rest in a pose (roll, then pitch)."""
    r, p = math.radians(roll_deg), math.radians(pitch_deg)
    return (G * math.sin(p), -G * math.sin(r) * math.cos(p), -G * math.cos(r) * math.cos(p))


def delivered(body, mounting, configured):
    """What a board whose file says `configured` delivers for a chip mounted as `mounting`."""
    return chip_to_body(configured, body_to_chip(mounting, body))


MOUNTINGS = all_rotations()


@pytest.mark.parametrize("configured",
                         [parse_alignment(("+x", "+y", "+z")), parse_alignment(("-y", "-x", "-z")),
                          parse_alignment(("+z", "+x", "+y"))], ids=("identity", "thesis", "cyclic"))
def test_every_mounting_is_found_whatever_the_board_file_says(configured):
    assert len(set(MOUNTINGS)) == 24
    poses = (pose(2.0, -1.0), pose(40.0, 4.0), pose(-3.0, -35.0))  # a person's poses: a little off
    for mounting in MOUNTINGS:
        readings = [delivered(p, mounting, configured) for p in poses]
        correction, problem = find_correction(*readings)
        assert problem is None
        assert true_alignment(correction, configured) == mounting


def test_a_small_tilt_a_mirror_or_a_crooked_chip_is_refused():
    up, right, forward = pose(0, 0), pose(40, 0), pose(0, -40)
    assert find_correction(up, pose(10, 0),
                           forward)[1].startswith("tilted right, the reading moved only 10 deg")
    assert "mirror image" in find_correction(up, pose(-40, 0), forward)[1]  # tilted left instead
    assert "same axis twice" in find_correction(up, right, right)[1]
    crooked = (G * 0.6, 0.0, -G * 0.8)  # 37 deg off any axis upright
    assert "37 deg from the nearest axis" in find_correction(crooked, right, forward)[1]


def test_the_description_says_where_each_chip_axis_points():
    assert describe(parse_alignment(("-y", "-x", "-z"))) == ("chip x points left, chip y back, chip z up "
                                                             "(the chip face up)")
    assert describe(parse_alignment(("+z", "+x",
                                     "+y"))).startswith("chip x points right, chip y down, chip z forward")
