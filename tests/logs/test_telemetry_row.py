"""The telemetry row: every field documented, the same keys every period, written exactly where replay
needs it, and the CSV sink flushed as it writes."""

import csv
import math

import pytest

from sbmb.commands import run as run_command
from sbmb.control.driver_model import driver_model
from sbmb.control.gain_design import gains_for
from sbmb.control.gains import SHIPPED_GAINS, load_gains
from sbmb.core.telemetry import EXACT_FIELDS, FIELDS, UNITS, CsvLog, column_order
from sbmb.logs.reader import read_log
from sbmb.params import load_params
from sbmb.sim.scenario import Scenario, simulate

SIM_CSV_COLUMNS = ["t_s", "state", "lean_deg", "lean_rate_deg_s", "target_deg", "wheel_speed_est_rad_s",
                   "pwm",
                   # as docs/simulation.md documents sim.csv
                   "voltage_v", "true_lean_deg", "true_wheel_speed_rad_s"]


def test_fields_are_unique_and_carry_a_unit_column():
    names = [f[0] for f in FIELDS]
    assert len(names) == len(set(names)) and all(len(f) == 3 and f[2] for f in FIELDS)
    assert set(EXACT_FIELDS) <= set(names)


@pytest.mark.parametrize("controller", ["lqr-fast", "pid", "lqr-encoder"])
def test_every_key_of_every_row_is_documented_and_the_same_in_every_row(controller):
    params = load_params()
    r = simulate(params, Scenario(controller=controller, duration_s=0.5, push_torque_n_m=0.0),
                 gains=gains_for(params))
    rows = r.recorder.rows
    keys = list(rows[0])
    assert [k for k in keys if k not in UNITS] == []
    assert all(list(row) == keys for row in rows)
    assert keys[:10] == SIM_CSV_COLUMNS
    armed = [row for row in rows if row["state"] == "armed"]
    terms = ("u_p_v", "u_i_v", "u_d_v") if controller == "pid" else ("u_lean_v", "u_rate_v", "u_wheel_v")
    assert armed and all(row[t] is not None for row in armed for t in terms)
    assert all(row[t] is None for row in rows if row["state"] == "calibrating" for t in terms)
    encoder = [row["wheel_speed_enc_rad_s"] for row in armed]
    assert (all(v is not None for v in encoder) if controller == "lqr-encoder"
            else all(v is None for v in encoder))


K_LEAN = load_gains(SHIPPED_GAINS)["lqr_fast_discrete"][0]


def test_controller_terms_add_up_to_the_voltage_the_command_asks_the_driver_for(sim_logs):
    """The terms' sum is the terminal voltage wanted; the PWM is what the believed L293D needs for it at
    the wheel speed the controller used (sbmb.control.driver_model)."""
    volts_per_pwm = 6.0 / 255
    driver = driver_model(load_params())
    for row in sim_logs.rows:
        if row["state"] != "armed":
            continue
        u = row["u_lean_v"] + row["u_rate_v"] + row["u_wheel_v"]
        assert row["pwm"] == round(driver.command_v(u, row["wheel_speed_est_rad_s"]) / volts_per_pwm)
        assert row["u_lean_v"] == pytest.approx(-K_LEAN * math.radians(row["lean_deg"]), rel=1e-5)


def test_rows_carry_raw_imu_estimates_and_timing(sim_logs):
    row = sim_logs.rows[150]
    assert row["acc_raw_z_m_s2"] == pytest.approx(-9.81, abs=0.5)
    assert row["gyr_x_rad_s"] is None  # no calibration file: the calibrated columns are not repeated
    q = (row["qw"], row["qx"], row["qy"], row["qz"])
    assert sum(v * v for v in q) == pytest.approx(1.0, abs=1e-9)
    roll = math.degrees(math.atan2(2 * (q[0] * q[1] + q[2] * q[3]), 1 - 2 * (q[1] ** 2 + q[2] ** 2)))
    assert roll == pytest.approx(row["lean_deg"], abs=1e-6)
    # bike.toml's turn-on bias, the start-up average plus the Kalman filter's bias state, once the
    # recovery from the lean and the push is over (during it the bias state moves by up to 0.2 deg/s)
    assert sim_logs.rows[-1]["gyro_bias_x_rad_s"] == pytest.approx(math.radians(1.0), abs=math.radians(0.1))
    assert [r["t_us"] for r in sim_logs.rows[:3]] == [0, 10000, 20000]
    assert row["lateness_us"] == 0 and row["overruns"] == 0
    assert (row["acc_lean_deg"]
            == pytest.approx(math.degrees(math.atan2(-row["acc_raw_y_m_s2"], -row["acc_raw_z_m_s2"]))))


def test_csv_holds_exact_fields_bit_for_bit_and_the_rest_to_six_digits(sim_logs):
    log = read_log(sim_logs.csv)
    assert log.columns == list(column_order(sim_logs.rows[0])) and len(log.rows) == len(sim_logs.rows)
    assert log.columns[:10] == SIM_CSV_COLUMNS
    for written, read in zip(sim_logs.rows, log.rows):
        for name in EXACT_FIELDS:
            assert read[name] == written[name], name
        assert read["lean_rate_deg_s"] == pytest.approx(written["lean_rate_deg_s"], rel=1e-5, abs=1e-9)


def test_text_with_commas_and_quotes_stays_one_cell(tmp_path):
    path = str(tmp_path / "t.csv")
    log = CsvLog(path)
    log.write({"t_s": 0.0, "state": "stopped", "fault": 'fell, "hard"\nat once', "pwm": None})
    log.close()
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    assert rows == [{"t_s": "0", "state": "stopped", "fault": 'fell, "hard" at once', "pwm": ""}]


def test_the_fast_csv_log_writes_the_bytes_of_the_plain_one(tmp_path):
    """FastCsvLog (sbmb.logs.sinks, what open_log returns) formats its rows a batch at a time, column by
    column: the same text as CsvLog for every kind of cell (text that needs quotes, values of other
    types, a column of mixed types in one batch), the last rows written at close."""
    from sbmb.logs.sinks import FastCsvLog

    class Other:
        def __str__(self):
            return "other, with a comma"

    rows = [
        {"t_s": -1.0, "state": "calibrating", "fault": "", "pwm": 0, "lean_deg": 0.1 + 0.2,
         "acc_lean_deg": 1 / 3.0, "event": None, "overruns": True},
        {"t_s": 0.01, "state": "armed", "fault": 'fell, "hard"\nat once', "pwm": -17, "lean_deg": None,
         "acc_lean_deg": 2, "event": Other(), "overruns": 3},
        {"t_s": 0.02, "state": "armed", "fault": "", "pwm": 255, "lean_deg": -1e-300,
         "acc_lean_deg": float("nan"), "event": "a,b", "overruns": 3, "gyr_raw_x_rad_s": float("inf")},
        {"t_s": 0.03, "state": "armed", "fault": "", "pwm": 255, "lean_deg": -1e-300,
         "acc_lean_deg": 12345678.9, "event": "plain", "overruns": 4},
    ]
    columns = tuple(rows[2])
    rows += [dict(rows[3], t_s=0.04 + 0.01 * k, pwm=k) for k in range(4)]  # columns of one type each
    texts = _written(tmp_path, rows, columns, ((CsvLog, 1), (FastCsvLog, 3), (FastCsvLog, 1)))
    assert texts[0] == texts[1] == texts[2] and len(texts[0].splitlines()) == 9
    assert '"fell, ""hard"" at once"' in texts[1] and '"other, with a comma"' in texts[1]
    texts = _written(tmp_path, rows, (), ((CsvLog, 1), (FastCsvLog, 3)))  # no columns: empty lines
    assert texts[0] == texts[1] == "\n" * 9


def _written(tmp_path, rows, columns, writers):
    """The text each (log class, flush_every) in `writers` writes for `rows` in `columns`."""
    texts = []
    for cls, every in writers:
        path = str(tmp_path / ("%s-%d-%d.csv" % (cls.__name__, every, len(columns))))
        log = cls(path, columns=columns, flush_every=every)
        for row in rows:
            log.write(row)
        log.close()
        with open(path) as f:
            texts.append(f.read())
    return texts


def test_the_fast_csv_log_writes_repeated_values_as_the_plain_one(tmp_path):
    """FastCsvLog keeps a column's formatted floats by value: repeated readings, zeros of both signs
    (equal, printed differently), NaN and inf, a column that stops repeating and one that starts, in
    exact and 6-digit columns, every column present (one lookup per row) and a log of one column."""
    import random

    from sbmb.logs.sinks import FastCsvLog

    rng = random.Random(5)
    levels = [0.0, -0.0, float("nan"), float("inf"), -float("inf"), 1e-300] + [
        rng.uniform(-3, 3) for _ in range(20)]
    rows = []
    for k in range(2000):
        rows.append({"t_s": k * 0.01, "gyr_raw_x_rad_s": rng.choice(levels), "qw": rng.choice(levels),
                     # repeating for the first 600 rows, then new values, then repeating again
                     "lean_deg": rng.choice(levels) if not 600 <= k < 1400 else rng.random(),
                     "acc_lean_deg": rng.random() if k < 1000 else rng.choice(levels),
                     "voltage_v": -0.0 if k % 3 else 0.0, "pwm": k % 7})
    for columns in (tuple(rows[0]), ("gyr_raw_x_rad_s",)):
        texts = _written(tmp_path, rows, columns, ((CsvLog, 1), (FastCsvLog, 50), (FastCsvLog, 7)))
        assert texts[0] == texts[1] == texts[2] and len(texts[0].splitlines()) == 2001
        assert "-0.0" in texts[0] and "nan" in texts[0] and "-inf" in texts[0]


def test_a_run_log_is_on_disk_row_by_row_while_the_loop_runs(tmp_path):
    """sbmb run flushes every row: a kill loses at most the row being written."""
    path = str(tmp_path / "run.csv")
    seen = []

    class Peek:
        path = "peek"

        def write(self, row):
            with open(path) as f:
                seen.append(len(f.read().splitlines()))

    params = load_params()
    from sbmb.sim.board import SimBoard

    board = SimBoard(params)
    log = CsvLog(path, flush_every=1)
    try:
        run_command.ride(board, params, run_command.make_bike_estimator("kalman2", params),
                         run_command.make_controller("lqr-fast", params, gains_for(params)), [log, Peek()],
                         0.2)
    finally:
        log.close()
    assert seen == list(range(2, 2 + len(seen)))  # header + every row written before the next sink ran
