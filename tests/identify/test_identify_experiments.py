"""The experiments stop, motor off, on our limits and on the supervisor's faults."""

import math

import pytest

from sbmb.control.gain_design import gains_for
from sbmb.errors import SensorFault
from sbmb.identify.experiments import (ExperimentError, balance_experiment, drop_experiment,
                                       identify_experiments, run_experiment, wheel_experiment)
from sbmb.identify.session import run_experiments
from sbmb.sim.board import SimBoard


@pytest.fixture(scope="module")
def gains(believed):
    return gains_for(believed)


def test_the_wheel_stops_when_the_frame_is_let_go(believed, gains):
    board = SimBoard(believed, encoder=True, hold_until_s=believed.loop.calibration_s + 3.0, seed=1)
    record = run_experiment(board, believed, gains, wheel_experiment())
    assert record.stop_reason.startswith("the frame moved"), record.stop_reason
    assert 3.0 <= record.t_s[-1] < 4.0 and board.wheel_motor.pwm == 0
    assert record.pwm[record.t_s < 2.9].min() > 0  # it was spinning the wheel up until then


def test_balancing_stops_when_the_lean_leaves_the_safe_band(believed, gains):
    board = SimBoard(believed, hold_until_s=believed.loop.calibration_s, seed=2)
    board.schedule_push(believed.loop.calibration_s + 4.0, 0.6, 0.05)  # a shove: 1.2 rad/s
    record = run_experiment(board, believed, gains, balance_experiment())
    assert "safe band" in record.stop_reason or record.stop_reason.startswith("fell"), record.stop_reason
    assert 4.0 <= record.t_s[-1] < 4.5 and board.wheel_motor.pwm == 0


def test_a_sensor_fault_ends_the_experiment(believed, gains):
    board = SimBoard(believed, encoder=True, hold_until_s=1e9, seed=3)
    read, calls = board.imu.read, []

    def failing():
        calls.append(1)
        if len(calls) > 400:
            raise SensorFault("no answer from the IMU", "io")
        return read()

    board.imu.read = failing
    record = run_experiment(board, believed, gains, wheel_experiment())
    assert "sensor fault" in record.stop_reason and "no answer" in record.stop_reason, record.stop_reason
    assert board.wheel_motor.pwm == 0


def test_a_bike_held_far_from_upright_is_never_armed(believed, gains):
    board = SimBoard(believed, encoder=True, hold_until_s=1e9, lean_deg=6.0, seed=4)
    with pytest.raises(ExperimentError, match="never armed.*arm refused"):
        run_experiment(board, believed, gains, wheel_experiment())
    assert board.wheel_motor.pwm == 0


def test_a_board_without_an_encoder_skips_the_wheel(believed, gains):
    [(experiment, record, note)] = run_experiments("sim", [wheel_experiment()], believed, gains,
                                                   encoder=False)
    assert (experiment.kind == "wheel" and record is None
            and note.startswith("skipped: the board has no wheel encoder"))


def test_the_wheel_command_stays_within_our_limit():
    with pytest.raises(ValueError, match="outside"):
        wheel_experiment(fraction=0.9)
    assert math.isclose(max(abs(p.signal.value(0.0)) for p in wheel_experiment().phases), 0.5)


@pytest.mark.parametrize("locked", [False, True])
def test_a_drop_never_drives_the_motor_and_ends_once_the_bike_has_fallen(believed, gains, locked):
    board = SimBoard(believed, hold_until_s=believed.loop.calibration_s + 0.5, lean_deg=-2.0, seed=5,
                     wheel_locked=locked)
    pwm = []
    set_pwm = board.wheel_motor.set_pwm
    board.wheel_motor.set_pwm = lambda value: (pwm.append(value), set_pwm(value))
    record = run_experiment(board, believed, gains, drop_experiment(locked))
    assert record.stop_reason == "fell 10 deg: caught" and set(pwm) == {0} and (record.pwm == 0).all()
    assert record.onset is not None and 0.5 <= record.t_s[record.onset] < 0.6  # the hand let go at 0.5 s
    fall = record.mask("fit")
    assert not fall[:record.onset].any() and fall[record.onset:].all()
    fallen = math.degrees(record.lean_rad[0] - record.lean_rad[-1])  # to the side it was held off upright
    assert 10.0 < fallen < 11.5 and record.terminal_v is not None
    assert (board.plant.truth()["wheel_speed_rad_s"] == 0.0) == locked


def test_a_drop_that_is_never_let_go_ends_without_data(believed, gains):
    board = SimBoard(believed, hold_until_s=1e9, seed=6)
    record = run_experiment(board, believed, gains, drop_experiment(wait_s=2.0))
    assert (record.stop_reason == "no fall within 2 s" and record.onset is None
            and not record.mask("fit").any())


def test_sbmb_identifys_experiments_end_with_the_wheel_tied():
    kinds = [e.kind for e in identify_experiments(drops=2)]
    assert kinds == ["wheel", "balance", "drop", "drop", "locked-drop", "locked-drop"]
    assert [e.kind for e in identify_experiments(drops=0, sweep_s=0.0)] == ["wheel", "balance"]
    assert "sweep" not in [p.name for p in identify_experiments(sweep_s=0.0)[1].phases]
    tie = identify_experiments()[-1].prepare
    assert tie.startswith("Tie the reaction wheel to the frame") and "must not turn" in tie
