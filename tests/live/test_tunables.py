"""The tunables registry (values, ranges, states, the overlay file) and the Tuner that moves changes into
a real balancing loop at a period boundary."""

import math
import os
import tomllib

import threading

import numpy as np
import pytest

from control_oracle import dlqr_gains
from live_loop import PARAMS, SimLoop, shipped_k
from sbmb.control.controllers import CONTROLLERS
from sbmb.core.tunables import APPLIED, NAME_CHARS, PENDING, SAVED, Tunable, Tunables
from sbmb.errors import ConfigError, UserError
from sbmb.live.registry import controller_tunables
from sbmb.live.tuning import Tuner


def with_q_lean(q_lean):
    """python-control's gains for the configuration's lqr-fast weights with q_lean changed."""
    q = (q_lean,) + tuple(PARAMS.controller.fast_lqr_q[1:])
    return dlqr_gains(q, PARAMS.controller.lqr_r, 1.0 / PARAMS.loop.rate_hz)


def make_tuner(loop, path):
    tunables, redesign = controller_tunables(loop.controller_name, loop.controller, loop.balance.setpoint,
                                             PARAMS)
    return Tuner(tunables, loop.balance.post, str(path), redesign)


@pytest.fixture
def loop():
    return SimLoop()


@pytest.fixture
def tuner(loop, tmp_path):
    t = make_tuner(loop, tmp_path / "tunables.toml")
    yield t
    t.close()


def test_checks_type_finiteness_and_range():
    reg = Tunables("pid")
    reg.add(Tunable("controller.kp", 40.0, "PWM/deg", 0.0, 1000.0, lambda v: None))
    assert reg.check("controller.kp", 12) == 12.0 and reg.parse("controller.kp", "1.5e2") == 150.0
    for bad, reason in ((True, "expected a number"), ("12", "expected a number, got '12'"),
                        (None, "expected a number"),
                        ([1], "expected a number"), (float("nan"), "finite"), (float("inf"), "finite"),
                        (1000.5, r"out of range \[0, 1000\]"), (-1, "out of range")):
        with pytest.raises(UserError, match=reason):
            reg.check("controller.kp", bad)
    for text, reason in (("12a", "expected a number, got '12a'"), ("inf", "finite"), ("nan", "finite"),
                         ("1e4", "out of range")):
        with pytest.raises(UserError, match=reason):
            reg.parse("controller.kp", text)
    with pytest.raises(UserError, match=r"unknown parameter 'controller.kq' \(known: controller.kp\)"):
        reg.check("controller.kq", 1.0)


@pytest.mark.parametrize("name", CONTROLLERS)
def test_every_controller_has_tunables_a_phone_terminal_can_type(name):
    loop = SimLoop(controller=name)
    tunables, redesign = controller_tunables(name, loop.controller, loop.balance.setpoint, PARAMS)
    names = tunables.names()
    assert "balance.target_deg" in names
    assert (("controller.k_lean" in names) == (name not in ("pid", "riding-lqr"))
            and ("controller.kp" in names) == (name == "pid"))
    for t in tunables:
        assert all(c in NAME_CHARS for c in t.name) and "x" not in t.name
        assert t.lo <= t.default <= t.hi and t.state() == SAVED
    assert (redesign is None) == (name in ("pid", "riding-wheel", "riding-lqr"))


def test_a_change_reaches_the_loop_at_the_next_period(loop, tuner):
    loop.run(150)
    tuner.set("balance.target_deg", 1.5)
    assert tuner.tunables.get("balance.target_deg").state() == PENDING
    assert loop.rows[-1]["target_deg"] == 0.0  # nothing changed yet
    loop.run(1)
    assert loop.rows[-1]["target_deg"] == pytest.approx(1.5)
    assert tuner.tunables.get("balance.target_deg").state() == APPLIED
    tuner.set("controller.k_rate", -30.0)
    loop.run(1)
    assert loop.controller.k_rate == -30.0


def test_refused_values_change_nothing(loop, tuner):
    for name, value in (("controller.k_lean", 1e6), ("lqr.r", 0.0), ("controller.k_lean", "-300"),
                        ("nope", 1.0)):
        with pytest.raises(UserError):
            tuner.set(name, value)
    assert all(t.state() == SAVED for t in tuner.tunables) and loop.balance._posted == []


def test_a_weight_change_redesigns_the_gains_off_the_loop(loop, tuner):
    change = tuner.set("lqr.q_lean", 1000.0)
    assert change.wait(5.0) == ""
    assert [t.state() for t in tuner.tunables if t.name.startswith("controller.k_")] == [PENDING] * 3
    loop.run(1)
    expected = with_q_lean(1000.0)
    np.testing.assert_allclose([loop.controller.k_lean, loop.controller.k_rate, loop.controller.k_wheel],
                               expected, rtol=1e-8)
    assert all(t.state() == APPLIED for t in tuner.tunables
               if t.name.startswith(("controller.k_", "lqr.q_lean")))


def test_a_gain_typed_during_a_redesign_wins(loop, tuner):
    gate = threading.Event()
    tuner._submit(gate.wait)  # the worker is busy: the redesign waits behind this
    change = tuner.set("lqr.q_lean", 1000.0)
    tuner.set("controller.k_lean", -200.0)
    gate.set()
    assert change.wait(5.0) == ""
    loop.run(1)
    assert loop.controller.k_lean == -200.0  # typed after the weight: kept
    expected = with_q_lean(1000.0)
    assert loop.controller.k_rate == pytest.approx(expected[1], rel=1e-8)  # the rest redesigned


def test_a_redesign_out_of_the_gain_ranges_is_refused(loop, tuner, monkeypatch):
    tuner._redesign = lambda w: {"controller.k_lean": -1e9, "controller.k_rate": -1.0,
                                 "controller.k_wheel": -1.0}
    error = tuner.set("lqr.q_lean", 1000.0).wait(5.0)
    assert "redesign refused" in error and "controller.k_lean" in error
    q = tuner.tunables.get("lqr.q_lean")
    assert q.state() == SAVED and q.value == PARAMS.controller.fast_lqr_q[0] and "redesign refused" in q.error
    loop.run(1)
    assert loop.controller.k_lean == shipped_k()[0]


def test_save_writes_the_overlay_atomically_and_marks_saved(loop, tuner, tmp_path):
    tuner.set("balance.target_deg", -0.5)
    assert tuner.set("lqr.r", 2.0).wait(5.0) == ""
    loop.run(1)
    path = tuner.save()
    with open(path, "rb") as f:
        data = tomllib.load(f)
    assert data["controller_name"] == "lqr-fast" and data["balance"] == {"target_deg": -0.5}
    assert data["lqr"] == {"r": 2.0} and set(data["controller"]) == {"k_lean", "k_rate", "k_wheel"}
    assert all(t.state() == SAVED for t in tuner.tunables)
    assert os.listdir(tmp_path) == ["tunables.toml"]  # no temporary file left


def test_revert_goes_back_to_the_saved_values(loop, tuner):
    tuner.set("balance.target_deg", 2.0)
    tuner.set("controller.k_wheel", -2.0)
    loop.run(1)
    assert tuner.revert() == 2
    loop.run(1)
    assert loop.rows[-1]["target_deg"] == 0.0 and loop.controller.k_wheel == shipped_k()[2]
    assert all(t.state() == SAVED for t in tuner.tunables)


def test_the_overlay_is_applied_at_the_next_start(loop, tuner, tmp_path):
    tuner.set("balance.target_deg", 1.0)
    assert tuner.set("lqr.q_lean", 2000.0).wait(5.0) == ""
    loop.run(1)
    tuner.save()
    fresh = SimLoop()
    again = make_tuner(fresh, tmp_path / "tunables.toml")
    assert again.load_overlay(str(tmp_path / "tunables.toml")) == 5  # target, q_lean and the three gains
    assert all(t.state() == SAVED for t in again.tunables)
    assert (fresh.controller.k_lean == loop.controller.k_lean
            and fresh.balance.setpoint.lean_rad == math.radians(1.0))


def test_an_overlay_whose_weights_cannot_be_designed_is_a_config_error(tmp_path):
    path = tmp_path / "hand.toml"
    path.write_text('controller_name = "lqr-fast"\n[lqr]\nq_lean = 500.0\n')
    loop = SimLoop()
    tuner = make_tuner(loop, path)
    tuner._redesign = lqr_refusing
    with pytest.raises(ConfigError,
                       match="hand.toml: its LQR weights give gains the loop refuses: dlqr: the Riccati"):
        tuner.load_overlay(str(path))
    assert loop.controller.k_lean == shipped_k()[0]


def lqr_refusing(weights):
    raise ValueError("dlqr: the Riccati iteration did not converge (is the plant stabilizable?)")


def test_an_overlay_with_weights_only_gets_its_gains_designed(tmp_path):
    path = tmp_path / "hand.toml"
    path.write_text('controller_name = "lqr-fast"\n[lqr]\nq_lean = 500.0\n')
    loop = SimLoop()
    make_tuner(loop, path).load_overlay(str(path))
    np.testing.assert_allclose([loop.controller.k_lean, loop.controller.k_rate, loop.controller.k_wheel],
                               with_q_lean(500.0), rtol=1e-8)


@pytest.mark.parametrize("text, message", [
    ('controller_name = "pid"\n',
     r"controller_name = 'pid': the overlay was saved for that controller, this run uses 'lqr-fast'"),
    ('controller_name = "lqr-fast"\n[controller]\nk_lean = 1e7\n',
     r"hand.toml: controller.k_lean: 1e\+07 V/rad is out of range"),
    ('controller_name = "lqr-fast"\n[controller]\nk_yaw = 1.0\n',
     r"unknown parameter controller.k_yaw \(known: balance.target_deg"),
    ('controller_name = "lqr-fast"\ncontroller = 3\n', "controller must be a table"),
    ('controller_name = "lqr-fast"\n[lqr]\nr = "big"\n', "lqr.r: expected a number, got 'big'"),
    ('controller_name = "lqr-fast"\n[gain\n', "not valid TOML"),
])
def test_bad_overlays_are_one_line_errors(tmp_path, text, message):
    path = tmp_path / "hand.toml"
    path.write_text(text)
    loop = SimLoop()
    with pytest.raises(ConfigError, match=message):
        make_tuner(loop, path).load_overlay(str(path))
    assert loop.controller.k_lean == shipped_k()[0]  # nothing applied
