"""The supervisor's saturation check uses the full scale the IMU driver runs at (the board file's),
and one warning line names both when the bike configuration says otherwise."""

import logging
import math

import pytest

from sbmb.assembly import assemble
from sbmb.control.controllers import make_controller
from sbmb.control.gains import gains_for_run
from sbmb.fusion.registry import make_bike_estimator
from sbmb.params import load_params
from sbmb.sim.board import SimBoard

PARAMS = load_params()


def runner(board):
    gains = gains_for_run(PARAMS)
    return assemble(PARAMS, board, make_controller("lqr-fast", PARAMS, gains),
                    make_bike_estimator("kalman2", PARAMS), gains)


def test_an_imu_at_1000_deg_s_is_not_called_saturated_at_490(caplog):
    board = SimBoard(PARAMS.replace(imu__gyro_full_scale_dps=1000))  # the chip as its board file sets it
    with caplog.at_level(logging.WARNING, logger="sbmb.assembly"):
        sup = runner(board).supervisor
    assert sup.imu.gyro_sat == pytest.approx(0.98 * math.radians(1000.0), rel=1e-12)
    warnings = [r.getMessage() for r in caplog.records if r.name == "sbmb.assembly"]
    assert len(warnings) == 1 and "+-1000 deg/s" in warnings[0] and "+-500 deg/s" in warnings[0]


def test_agreeing_full_scales_say_nothing(caplog):
    with caplog.at_level(logging.WARNING, logger="sbmb.assembly"):
        sup = runner(SimBoard(PARAMS)).supervisor
    assert sup.imu.gyro_sat == pytest.approx(0.98 * math.radians(PARAMS.imu.gyro_full_scale_dps), rel=1e-12)
    assert [r for r in caplog.records if r.name == "sbmb.assembly"] == []
