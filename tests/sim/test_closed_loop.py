import json
import math

import pytest

from sbmb.assembly import assemble
from sbmb.control.gain_design import design_gains
from sbmb.control.gains import load_gains, save_gains
from sbmb.core.arming import ARM, SIM_TEST_STAND, Request
from sbmb.core.loop import FixedRateLoop
from sbmb.errors import ConfigError, SensorFault
from sbmb.fusion.kalman2 import Kalman2
from sbmb.control.controllers import make_controller
from sbmb.params import load_params
from sbmb.sim.board import SimBoard
from sbmb.sim.hardware import ideal_hardware, thesis_model
from sbmb.sim.scenario import Scenario, simulate


@pytest.fixture(scope="module")
def params():
    return load_params()


@pytest.fixture(scope="module")
def gains(params):
    return design_gains(params)


@pytest.mark.parametrize("controller,hardware",
                         [("lqr-fast", "shipped"), ("lqr-encoder", "shipped"), ("lqr", "thesis")])
def test_state_feedback_controllers_recover_and_hold(params, gains, controller, hardware):
    """On the shipped bike (L293D, battery, time passing) and, for the thesis's gentle LQR, on the thesis's
    idealized hardware: on the L293D its small commands fall in the bridge's low-duty dead zone and it
    circles upright by about 2 deg instead (sbmb bench robust)."""
    truth = params if hardware == "shipped" else thesis_model(params)
    r = simulate(params, Scenario(controller=controller, lean_deg=3.0, duration_s=20.0, push_torque_n_m=0.05),
                 gains=gains, plant_params=truth)
    m = r.metrics
    assert m["recovered"], m["stop_reason"]
    assert m["settling_time_s"] is not None and m["push_settling_time_s"] is not None
    assert abs(m["steady_lean_deg"]) < 0.3
    assert m["overruns"] == 0


def test_thesis_pid_balances_a_while_then_falls(params, gains):
    """No wheel-speed feedback: the lean oscillates slowly while the wheel spins up, then it falls (on the
    thesis's idealized hardware; behind the L293D its PWM steps, tuned for 6 V at the motor, let it fall
    within a second)."""
    r = simulate(params, Scenario(controller="pid", lean_deg=3.0, duration_s=60.0, push_torque_n_m=0.0),
                 gains=gains, plant_params=thesis_model(params))
    t = r.recorder.column("t_s")
    lean = r.recorder.column("true_lean_deg")
    assert r.metrics["stop_reason"].startswith("fell")
    crossings = sum(1 for i in range(1, len(lean)) if t[i] > 0 and lean[i - 1] * lean[i] < 0)
    assert crossings >= 4  # it did balance (oscillating) before falling
    assert 5.0 < t[-1] < 60.0
    # The reason's time is the log's time (from the release), not the time since calibration began.
    assert r.metrics["stop_reason"].endswith("at t = %.2f s" % t[-1])


def test_best_imu_only_controller_holds_on_the_four_state_plant(params, gains):
    p4 = ideal_hardware(params).replace(sim__plant="4state")
    m = simulate(p4, Scenario(controller="lqr-fast", lean_deg=3.0, duration_s=10.0), gains=gains).metrics
    assert m["recovered"], m["stop_reason"]


def test_same_seed_same_log_other_seed_other_log(params, gains, tmp_path):
    paths = [tmp_path / ("%d.csv" % i) for i in range(3)]
    for path, seed in zip(paths, (5, 5, 6)):
        simulate(params, Scenario(duration_s=4.0, seed=seed), csv_path=str(path), gains=gains)
    a, b, c = (p.read_bytes() for p in paths)
    assert a == b and a != c
    assert a.decode().splitlines()[0].startswith("t_s,state,lean_deg")


def test_gains_round_trip_and_bad_files(gains, tmp_path):
    path = str(tmp_path / "gains.json")
    save_gains(path, gains)
    assert load_gains(path) == gains
    (tmp_path / "bad.json").write_text('{"version": 2, "model": {}, "lqr": [1, 2]}')
    with pytest.raises(ConfigError, match=r"bad.json: lqr: expected a list of 3 numbers, got \[1, 2\]"):
        load_gains(str(tmp_path / "bad.json"))
    (tmp_path / "nan.json").write_text(json.dumps(dict(gains, lqr_fast_discrete=[float("nan"), 1.0, 1.0])))
    with pytest.raises(ConfigError,
                       match=r"nan.json: lqr_fast_discrete\[0\]: expected a finite number, got nan"):
        load_gains(str(tmp_path / "nan.json"))
    (tmp_path / "old.json").write_text('{"version": 1, "lqr": [1, 2, 3]}')
    with pytest.raises(ConfigError, match="gains version 1, expected 2"):
        load_gains(str(tmp_path / "old.json"))
    (tmp_path / "broken.json").write_text("{")
    with pytest.raises(ConfigError, match="not a valid gains file"):
        load_gains(str(tmp_path / "broken.json"))


class FailingImu:
    def __init__(self, after):
        self.n = after

    def read(self):
        self.n -= 1
        if self.n < 0:
            raise SensorFault("MPU-9250 at 0x68: 5 I2C errors in a row (errno 121)")
        return self.inner.read()


def _balance(params, gains, board):
    runner = assemble(params.replace(loop__calibration_s=0.5), board,
                      make_controller("lqr-fast", params, gains), Kalman2(), gains, arming=SIM_TEST_STAND)
    runner.request(Request(ARM, "test stand", at_s=0.0))
    return runner.balance, runner.supervisor


def test_sensor_fault_cuts_the_motor_and_says_why(params, gains):
    board = SimBoard(params, lean_deg=2.0, hold_until_s=0.5)
    imu = FailingImu(after=150)
    imu.inner = board.imu
    board.imu = imu
    balance, sup = _balance(params, gains, board)
    FixedRateLoop(board.clock, 10000).run(balance.step, 1000)
    assert sup.reason.startswith("sensor fault: MPU-9250 at 0x68")
    assert board.wheel_motor.pwm == 0 and sup.state == "fault" and sup.fault_code == "imu_off"


def test_calibration_refuses_a_moving_bike(params, gains):
    board = SimBoard(params, lean_deg=2.0, hold_until_s=0.0)  # nobody holds it: it starts falling
    balance, sup = _balance(params, gains, board)
    FixedRateLoop(board.clock, 10000).run(balance.step, 100)
    assert sup.reason.startswith("moved during gyro calibration: rate spread")
    assert board.wheel_motor.pwm == 0


def test_posted_requests_run_in_order_at_the_next_period_and_reach_the_telemetry(params, gains):
    board = SimBoard(params, hold_until_s=0.5)
    balance, _ = _balance(params, gains, board)
    rows = []

    class Sink:
        def write(self, row):
            rows.append(row)

    balance.sinks.append(Sink())
    loop = FixedRateLoop(board.clock, 10000)
    loop.run(balance.step, 10)
    balance.post(lambda: setattr(balance.setpoint, "lean_rad", math.radians(1.0)))
    balance.post(lambda: setattr(balance.setpoint, "lean_rad", math.radians(2.0)))
    assert rows[-1]["target_deg"] == 0.0  # nothing runs before the loop's next period
    loop.run(balance.step, 11)
    assert len(rows) == 11 and rows[-1]["target_deg"] == pytest.approx(2.0)
