import math

import pytest

from sbmb.hal.imu_frames import ak8963_to_chip, chip_to_ak8963
from sbmb.params import load_params
from sbmb.sim.board import SimBoard
from sbmb.sim.imu_model import ImuErrorModel
from sbmb.sim.kinematics import field_in_body, lean_frame_motion, lean_quaternion

G = 9.81


def test_ideal_sensor_reads_gravity_at_a_lean_within_one_count():
    model = ImuErrorModel(load_params(), 100.0, ideal=True)
    lean = math.radians(5.0)
    gyr, acc = lean_frame_motion(lean, 0.2, 0.0, 0.07, G)
    mag = field_in_body(lean_quaternion(lean), (20.0, 1.0, 45.0))
    s = model.sample(0.0, gyr, acc, mag)
    count_acc = 9.80665 / 8192
    assert (s.acc == pytest.approx((0.0, -G * math.sin(lean) + 0.07 * 0.0, 0.07 * 0.04 - G * math.cos(lean)),
                                   abs=count_acc))
    assert s.gyr == pytest.approx((0.2, 0.0, 0.0), abs=math.radians(1 / 65.5))
    assert s.mag == pytest.approx(mag, abs=0.15)


def test_accelerometer_sees_the_lever_arm():
    h = 0.07
    _, acc = lean_frame_motion(0.0, 2.0, 30.0, h, G)
    assert acc == pytest.approx((0.0, h * 30.0, h * 4.0 - G))


def test_quantization_and_saturation_at_full_scale():
    model = ImuErrorModel(load_params(), 100.0, ideal=True)  # +-4 g, +-500 dps
    gyr, acc, mag, overflow = model.counts((math.radians(600.0), 0.0, math.radians(1.0)), (50.0, -50.0, 1.0),
                                           (5000.0, 0, 0))
    assert gyr == (32767, 0, 66) and acc == (32767, -32768, round(8192 / 9.80665))
    assert overflow


def test_ak8963_axes_are_swapped_and_inverted():
    assert chip_to_ak8963((1.0, 2.0, 3.0)) == (2.0, 1.0, -3.0)
    assert ak8963_to_chip(chip_to_ak8963((1.0, 2.0, 3.0))) == (1.0, 2.0, 3.0)
    model = ImuErrorModel(load_params(), 100.0, ideal=True)
    _, _, mag_ak = model.chip_values((0, 0, 0), (0, 0, -G), (20.0, 1.0, 45.0))
    assert mag_ak == pytest.approx((1.0, 20.0, -45.0))


def test_noise_matches_the_density():
    p = load_params()
    model = ImuErrorModel(p, 100.0, seed=3)
    xs, ys = [], []
    for _ in range(4000):
        g, a, _ = model.chip_values((0, 0, 0), (0, 0, -G), (20, 0, 45))
        xs.append(a[0])
        ys.append(g[2])
    sd = lambda v: math.sqrt(sum((x - sum(v) / len(v)) ** 2 for x in v) / len(v))
    assert sd(xs) == pytest.approx(300e-6 * 9.80665 * math.sqrt(50), rel=0.05)
    assert sd(ys) == pytest.approx(math.radians(0.01) * math.sqrt(50), rel=0.1)  # plus the bias walk


def test_bias_and_misalignment_from_config():
    p = load_params().replace(sensor_model__misalignment_deg=[0.0, 0.0, 10.0],
                              sensor_model__gyro_bias_dps=[1.0, 0.0, 0.0],
                              sensor_model__accel_noise_ug_per_rt_hz=0.0,
                              sensor_model__gyro_noise_dps_per_rt_hz=0.0,
                              sensor_model__gyro_bias_walk_dps_per_rt_s=0.0)
    model = ImuErrorModel(p, 100.0)
    g, a, _ = model.chip_values((0.0, 0.0, 0.0), (1.0, 0.0, 0.0), (0, 0, 0))
    assert g[0] == pytest.approx(math.radians(1.0))
    assert a[:2] == pytest.approx((math.cos(math.radians(10)), -math.sin(math.radians(10))))


def test_the_noise_draws_are_the_stream_of_random_gauss():
    """The model's 12 draws per read are what random.Random(seed).gauss(0, 1) gives, read after read."""
    import random

    model = ImuErrorModel(load_params(), 100.0, seed=11)
    reference = random.Random(11)
    for _ in range(5):
        assert model._normals() == [reference.gauss(0.0, 1.0) for _ in range(12)]
    model._rng.gauss(0.0, 1.0)  # half a pair left over
    reference.gauss(0.0, 1.0)
    assert model._normals() == [reference.gauss(0.0, 1.0) for _ in range(12)]


def test_same_seed_same_samples_other_seed_other_samples():
    p = load_params()
    a, b, c = (SimBoard(p, seed=s, lean_deg=2.0) for s in (7, 7, 8))
    ra = [a.imu.read().acc for _ in range(5)]
    rb = [b.imu.read().acc for _ in range(5)]
    rc = [c.imu.read().acc for _ in range(5)]
    assert ra == rb and ra != rc


def test_the_field_leans_with_the_frame():
    """Roll > 0 (right side down): the body sees the NED field rotated back about x."""
    lean = math.radians(20.0)
    s, c = math.sin(lean), math.cos(lean)
    mn, me, md = 20.0, 1.0, 45.0
    assert (field_in_body(lean_quaternion(lean),
                          (mn, me, md)) == pytest.approx((mn, c * me + s * md, -s * me + c * md)))
