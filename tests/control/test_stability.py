"""Gains that cannot balance are refused (sbmb.control.stability, sbmb.control.capture_limit): the scalar
eigenvalues against numpy's, the riding closed loop against the offline design's own report, the
shipped gains accepted, sign-flipped, negated and unstable ones refused with the line that says why;
the same under the real MicroPython binary."""

import contextlib
import copy
import io
import json
import math
import random

import numpy as np
import pytest

from micropython_runner import micropython_binary, run_micropython
from sbmb.control import stability
from sbmb.control.capture_limit import capture_refusal, lean_bound_rad, torque_n_m
from sbmb.control.gains import SHIPPED_GAINS, check_riding_table, gains_for_run
from sbmb.control.plant_constants import PlantConstants
from sbmb.errors import ConfigError
from sbmb.params import load_params

PARAMS = load_params()
SHIPPED = json.load(open(SHIPPED_GAINS))
TS = 1.0 / PARAMS.loop.rate_hz


def as_complex(pairs):
    return np.array(sorted((complex(*z) for z in pairs), key=lambda c: (round(c.real, 7), c.imag)))


def numpy_sorted(values):
    return np.array(sorted(values, key=lambda c: (round(c.real, 7), c.imag)))


@pytest.mark.parametrize("n", [2, 3, 4])
def test_eigenvalues_agree_with_numpys(n):
    rng = random.Random(n)
    for _ in range(30):
        M = [[rng.uniform(-2, 2) for _ in range(n)] for _ in range(n)]
        ours = as_complex(stability.eigenvalues(M, rng.choice([1.0, 0.01])))
        assert np.abs(ours - numpy_sorted(np.linalg.eigvals(np.array(M)))).max() < 1e-9


def test_the_riding_closed_loop_agrees_with_the_offline_designs_report():
    from sbmb.control.riding_design import closed_loop_eigenvalues

    riding = SHIPPED["riding"]
    model = stability.riding_model(PARAMS)
    for v, K in zip(riding["speeds_m_s"], riding["lqr_discrete"]):
        Ad, Bd = model.at(v)
        ours = as_complex(stability.eigenvalues(stability.closed_loop(Ad, Bd, model.state_gains(K)), TS))
        theirs = numpy_sorted(np.exp(closed_loop_eigenvalues(PARAMS, riding, [v])[0] * TS))
        assert np.abs(ours - theirs).max() < 1e-9
        assert np.abs(ours).max() < 1.0


def test_the_shipped_gains_balance_and_load():
    gains = gains_for_run(PARAMS)
    Ad, Bd = stability.standing_model(PARAMS)
    for key in ("lqr", "lqr_discrete", "lqr_fast_discrete"):
        assert stability.unstable_eigenvalue(Ad, Bd, gains[key], TS) is None


def refused(gains):
    """The refusal line of gains_for_run for these gains (written to a file first)."""
    import os
    import tempfile

    with tempfile.TemporaryDirectory() as folder:
        path = os.path.join(folder, "g.json")
        with open(path, "w") as f:
            json.dump(gains, f)
        with pytest.raises(ConfigError) as exc:
            gains_for_run(PARAMS, path)
    return str(exc.value)


@pytest.mark.parametrize("change, entry, z_above", [
    (lambda g: g["lqr_fast_discrete"].__setitem__(0, -g["lqr_fast_discrete"][0]), "lqr_fast_discrete", 1.1),
    (lambda g: g.__setitem__("lqr_fast_discrete", [-k for k in g["lqr_fast_discrete"]]), "lqr_fast_discrete",
     1.5),
    # too weak to hold it
    (lambda g: g.__setitem__("lqr_discrete", [-20.0, -1.0, -0.1]), "lqr_discrete", 1.0),
    (lambda g: g["lqr_discrete"].__setitem__(1, 0.0), "lqr_discrete", 1.0),             # no damping
    (lambda g: g["riding"]["wheel_lqr_discrete"].__setitem__(0, 840.0), "riding.wheel_lqr_discrete", 1.1),
    (lambda g: g["riding"]["lqr_discrete"][6].__setitem__(0, [-k for k in g["riding"]["lqr_discrete"][6][0]]),
     "riding.lqr_discrete at 1.5 m/s", 1.0),
])
def test_gains_that_cannot_balance_are_refused_with_the_eigenvalue(change, entry, z_above):
    gains = copy.deepcopy(SHIPPED)
    change(gains)
    message = refused(gains)
    assert "g.json: %s cannot balance the believed" % entry in message and "\n" not in message
    modulus = float(message.split("|z| = ")[1].split(")")[0])
    assert modulus > z_above


@pytest.mark.parametrize("riding, what", [
    ({"speeds_m_s": [0.0, 0.5, 0.25]}, "must increase strictly"),
    ({"speeds_m_s": [0.0, float("nan"), 1.0]}, "speeds_m_s[1]: expected a finite number"),
    ({"speeds_m_s": ["0", "0.25"]}, "expected a number, got '0'"),
    ({"speeds_m_s": []}, "expected a list of speeds"),
    ({"lqr_discrete": "many"}, "one gain matrix per speed"),
    ({"wheel_lqr_discrete": [1, 2]}, "wheel_lqr_discrete: expected a list of 3 numbers"),
])
def test_the_riding_table_is_validated(riding, what):
    table = copy.deepcopy(SHIPPED["riding"])
    n = len(table["speeds_m_s"])
    table.update(riding)
    if "speeds_m_s" in riding and len(riding["speeds_m_s"]) != n and riding["speeds_m_s"]:
        table["lqr_discrete"] = table["lqr_discrete"][:len(riding["speeds_m_s"])]
    with pytest.raises(ConfigError, match=r"riding\.?.*" + what.replace("[", r"\[").replace("(", r"\(")):
        check_riding_table(table, "riding")


@pytest.mark.parametrize("damage, what", [
    (lambda K: K[0].pop(), r"lqr_discrete\[3\] \(at 0.75 m/s\): expected a 2x5 matrix"),
    (lambda K: K[1].__setitem__(2, float("nan")),
     r"lqr_discrete\[3\] \(at 0.75 m/s\)\[1\]\[2\]: expected a finite"),
    (lambda K: K[1].__setitem__(2, "0.1"), r"expected a number, got '0.1'"),
])
def test_a_riding_row_of_the_wrong_length_or_not_numbers_is_refused(damage, what):
    table = copy.deepcopy(SHIPPED["riding"])
    damage(table["lqr_discrete"][3])
    with pytest.raises(ConfigError, match=what):
        check_riding_table(table, "riding")


def test_a_capture_table_beyond_the_physical_limit_is_refused():
    c = PlantConstants(PARAMS)
    capture = SHIPPED["capture"]
    assert capture_refusal(capture, c, "capture") == ""
    everywhere = dict(capture, lean_max_rad=[[1.5707] * len(r) for r in capture["lean_max_rad"]])
    message = capture_refusal(everywhere, c, "capture")
    assert (message.startswith("capture.lean_max_rad[0][0] = 1.571 rad (90.0 deg)")
            and "beyond what the motor" in message)
    assert "g.json: capture.lean_max_rad" in refused(dict(copy.deepcopy(SHIPPED), capture=everywhere))
    # at rest with the wheel still the bound is the static limit: gravity's torque = the stall torque
    rest = lean_bound_rad(c, 0.0, 0.0, torque_n_m(c, capture["wheel_speed_rad_s"][0]))
    assert (math.sin(rest)
            * c.gravity_torque_n_m == pytest.approx(c.k_t_n_m_a * c.voltage_max_v / c.resistance_ohm))
    i, j = capture["lean_rate_rad_s"].index(0.0), capture["wheel_speed_rad_s"].index(0.0)
    # the table is at its bound
    assert capture["lean_max_rad"][i][j] == pytest.approx(rest, abs=math.radians(0.5))


SCRIPT = """
from sbmb.control import stability
from sbmb.control.dlqr import zoh
A = [[0.0, 1.0, 0.0], [49.84, 0.0, 0.0323], [-49.84, 0.0, -0.0799]]
B = [[0.0], [-0.8436], [2.086]]
Ad, Bd = zoh(A, B, 0.01)
for K in ([-840.875, -41.434, -0.8293], [840.875, -41.434, -0.8293], [840.875, 41.434, 0.8293],
          [-20.0, -1.0, -0.1]):
    z = sorted(stability.eigenvalues(stability.closed_loop(Ad, Bd, K), 0.01))
    print(" ".join("%.9f%+.9fj" % e for e in z))
    print(repr(stability.standing_refusal(Ad, Bd, K, 0.01, "controller.k_lean = %.6g" % K[0])))
"""


@pytest.mark.skipif(micropython_binary() is None, reason="micropython binary not installed")
def test_the_check_runs_under_micropython_like_cpython():
    cpython = io.StringIO()
    with contextlib.redirect_stdout(cpython):
        exec(SCRIPT, {})
    assert run_micropython(SCRIPT) == cpython.getvalue()
    lines = cpython.getvalue().splitlines()
    assert lines[1] == "''" and "cannot balance" in lines[3] and "cannot balance" in lines[5]
