"""Settings, bad samples (sbmb.fusion.samples rules), filterpy parity, MicroPython."""

import math

import numpy as np
import pytest

from micropython_runner import run_micropython
from sbmb.errors import ConfigError
from sbmb.fusion.registry import ESTIMATORS, make_estimator

NAN = float("nan")
GOOD = ((0.01, -0.02, 0.03), (0.3, -0.5, -9.7), (18.0, 1.0, 45.0))


def settled(name):
    est = make_estimator(name)
    for _ in range(100):
        est.update(GOOD[0], GOOD[1], GOOD[2], 0.01)
    return est


def state(est):
    return (tuple(est.quaternion), est.roll, est.pitch, est.yaw, tuple(est.gyro_bias))


def finite(est):
    return all(math.isfinite(v) for v in est.quaternion + tuple(est.gyro_bias)
               + (est.roll, est.pitch, est.yaw))


@pytest.mark.parametrize("name", sorted(ESTIMATORS))
def test_unknown_setting_raises(name):
    with pytest.raises(ConfigError, match="no_such_setting"):
        make_estimator(name, no_such_setting=1.0)


@pytest.mark.parametrize("name", sorted(ESTIMATORS))
def test_one_input_shape_with_speed(name):
    """Every estimator takes update(gyr, acc, mag, dt, speed); speed None is the same as leaving it out,
    and only the estimators that use the speed move when it is given."""
    omitted, none, given, keyword = (make_estimator(name) for _ in range(4))
    for k in range(200):
        gyr = (0.01, -0.02, 0.3 * math.sin(0.05 * k))
        omitted.update(gyr, GOOD[1], GOOD[2], 0.01)
        none.update(gyr, GOOD[1], GOOD[2], 0.01, None)
        given.update(gyr, GOOD[1], GOOD[2], 0.01, 3.0 + math.sin(0.1 * k))
        keyword.update(gyr, GOOD[1], GOOD[2], 0.01, speed=3.0 + math.sin(0.1 * k))
    assert state(none) == state(omitted)
    assert state(keyword) == state(given)
    uses_speed = name == "bike"
    assert (state(given) != state(none)) == uses_speed


@pytest.mark.parametrize("name", sorted(ESTIMATORS))
@pytest.mark.parametrize("dt", [0.0, -0.01, NAN, float("inf")])
def test_bad_dt_skips_the_sample(name, dt):
    est = settled(name)
    before = state(est)
    est.update(GOOD[0], GOOD[1], GOOD[2], dt)
    assert state(est) == before


@pytest.mark.parametrize("name", sorted(ESTIMATORS))
def test_bad_samples_never_make_the_state_nan(name):
    est = settled(name)
    bad = [
        ((NAN, 0.0, 0.0), GOOD[1], GOOD[2]),  # gyro NaN
        (GOOD[0], (NAN, 0.0, -9.8), GOOD[2]),  # acc NaN
        (GOOD[0], (0.0, 0.0, 0.0), GOOD[2]),  # acc zero
        (GOOD[0], (0.0, 200.0, -9.8), GOOD[2]),  # acc saturated (> 16 g)
        (GOOD[0], GOOD[1], (5000.0, 0.0, 0.0)),  # magnetometer overflow
        (GOOD[0], GOOD[1], (0.0, 0.0, 0.0)),
        (GOOD[0], GOOD[1], None),
        (GOOD[0], GOOD[1], (NAN, 1.0, 1.0)),
    ]
    for gyr, acc, mag in bad:
        est.update(gyr, acc, mag, 0.01)
        assert finite(est), (gyr, acc, mag)
    est.update(GOOD[0], GOOD[1], GOOD[2], 1e6)  # a huge step: a gap
    assert finite(est)


@pytest.mark.parametrize("name",
                         ["gyro", "qcomplementary", "ahrs6", "ahrs9", "bike", "inertial6", "inertial9"])
def test_nan_gyro_skips_and_unusable_acc_means_gyro_only(name):
    est = settled(name)
    before = state(est)
    est.update((NAN, 0.0, 0.0), GOOD[1], GOOD[2], 0.01)
    assert state(est) == before
    reference = settled(name)
    reference.update((0.5, 0.0, 0.0), (0.0, 0.0, 0.0), None, 0.01)  # zero acc: no gravity update
    est.update((0.5, 0.0, 0.0), (0.0, 300.0, -9.8), None, 0.01)  # saturated acc: the same
    assert state(est) == state(reference)


@pytest.mark.parametrize("name", ["gyro", "qcomplementary", "ahrs9", "inertial9"])
def test_huge_dt_restarts_from_the_accelerometer(name):
    est = settled(name)
    est.update((0.0, 0.0, 0.0), (0.0, -9.81 * math.sin(0.4), -9.81 * math.cos(0.4)), None, 5.0)
    assert abs(est.roll - 0.4) < 1e-9 and abs(est.pitch) < 1e-9


def test_kalman2_matches_filterpy_to_1e9():
    from benchmarks.fusion_peers import make_filterpy_kalman2
    ours = make_estimator("kalman2")
    dt = 0.01
    theirs = [make_filterpy_kalman2(ours.settings, dt) for _ in range(2)]
    rng = np.random.default_rng(3)
    for k in range(2000):
        t = k * dt
        gyr = (0.4 * math.cos(t) + 0.02 + rng.normal(0, 0.01), -0.2 * math.sin(0.7 * t) + rng.normal(0, 0.01),
               0.0)
        acc = (9.81 * math.sin(0.3 * math.sin(0.7 * t)) + rng.normal(0, 0.2),
               -9.81 * math.sin(0.4 * math.sin(t)) + rng.normal(0, 0.2), -9.6 + rng.normal(0, 0.2))
        ours.update(gyr, acc, None, dt)
        angles = (math.atan2(-acc[1], -acc[2]), math.atan2(acc[0], math.hypot(acc[1], acc[2])))
        for axis, kf in enumerate(theirs):
            if k == 0:
                kf.x[0, 0] = angles[axis]
            else:
                kf.predict(u=gyr[axis])
                kf.update(angles[axis])
        assert abs(ours.roll - theirs[0].x[0, 0]) < 1e-9 and abs(ours.pitch - theirs[1].x[0, 0]) < 1e-9
        assert (abs(ours.gyro_bias[0] - theirs[0].x[1, 0]) < 1e-9
                and abs(ours.gyro_bias[1] - theirs[1].x[1, 0]) < 1e-9)


MICROPYTHON_SCRIPT = """
import math
from sbmb.fusion.registry import ESTIMATORS, make_estimator
for name in sorted(ESTIMATORS):
    est = make_estimator(name)
    for k in range(300):
        t = k * 0.01
        gyr = (0.3 * math.cos(t), 0.1, -0.2 * math.sin(2 * t))
        acc = (0.5, -1.0 - 0.2 * math.sin(t), -9.7)
        mag = (18.0, 2.0 + math.sin(t), 45.0) if k % 10 == 0 else None
        est.update(gyr, acc, mag, 0.01, 2.0 + t)
    print(name, " ".join(repr(v) for v in est.quaternion + tuple(est.gyro_bias)))
"""


def test_estimators_run_under_micropython_and_match_cpython():
    out = run_micropython(MICROPYTHON_SCRIPT)
    namespace = {}
    import contextlib
    import io
    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        exec(MICROPYTHON_SCRIPT, namespace)
    mp_lines, cp_lines = out.strip().splitlines(), buf.getvalue().strip().splitlines()
    assert len(mp_lines) == len(ESTIMATORS) == len(cp_lines)
    for mp, cp in zip(mp_lines, cp_lines):
        mp_name, *mp_values = mp.split()
        cp_name, *cp_values = cp.split()
        assert mp_name == cp_name
        assert all(abs(float(a) - float(b)) < 1e-9 for a, b in zip(mp_values, cp_values)), (mp, cp)
