import math

import pytest

from sbmb.fusion import quaternion as quat


def close(a, b, tol=1e-12):
    return all(abs(x - y) <= tol for x, y in zip(a, b))


@pytest.mark.parametrize("roll,pitch,yaw",
                         [(0.3, -0.2, 1.0), (-2.5, 1.2, -3.0), (3.1, -1.5, 0.1), (0.0, 0.0, 0.0)])
def test_euler_round_trip(roll, pitch, yaw):
    assert close(quat.to_euler(quat.from_euler(roll, pitch, yaw)), (roll, pitch, yaw), 1e-9)


@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_gimbal_lock_puts_roll_into_yaw(sign):
    # at pitch +-90 deg only yaw -+ roll is defined: roll is reported 0, the rotation goes to yaw
    q = quat.from_euler(0.4, sign * math.pi / 2, 0.9)
    roll, pitch, yaw = quat.to_euler(q)
    assert roll == 0.0 and pitch == sign * math.pi / 2
    assert close(quat.to_matrix(quat.from_euler(roll, pitch, yaw)), quat.to_matrix(q), 1e-9)


def test_euler_matches_rotation_matrix_convention():
    # ZYX: R = Rz(yaw) Ry(pitch) Rx(roll); roll > 0 turns body y (right) downwards (+z in NED)
    q = quat.from_euler(0.5, 0.0, 0.0)
    right = quat.rotate(q, (0.0, 1.0, 0.0))
    assert close(right, (0.0, math.cos(0.5), math.sin(0.5)))


def test_gyro_integration_is_exact_for_a_constant_rate():
    rate = (0.7, -1.3, 2.1)  # rad/s
    q = (1.0, 0.0, 0.0, 0.0)
    for _ in range(1000):
        q = quat.integrate_gyro(q, rate[0], rate[1], rate[2], 0.001)
    exact = quat.from_rotation_vector(rate[0], rate[1], rate[2])  # 1 s at the constant rate
    assert close(q, exact, 1e-12)


def test_rotation_vector_round_trip_and_rotate_inverse():
    r = (0.4, -2.0, 1.1)
    assert close(quat.to_rotation_vector(quat.from_rotation_vector(*r)), r, 1e-12)
    q = quat.from_rotation_vector(*r)
    assert close(quat.rotate_inverse(q, quat.rotate(q, (1.0, 2.0, 3.0))), (1.0, 2.0, 3.0), 1e-12)


def test_tilt_compensated_heading_recovers_yaw():
    field = (20.0, 0.0, 44.0)  # uT NED, no declination
    for roll, pitch, yaw in [(0.3, -0.2, 1.0), (-0.6, 0.4, -2.5)]:
        q = quat.from_euler(roll, pitch, yaw)
        mag = quat.rotate_inverse(q, field)
        assert abs(quat.heading_from_mag(roll, pitch, *mag) - yaw) < 1e-12
