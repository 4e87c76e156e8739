"""`sbmb pico faults`: fault rows on the emulated Pico, outcomes only (the times to motor off are the
command's figures), the loop at the pico board file's rate (what the chip holds; the supervisor refuses
to arm a loop that overruns)."""

import json

import pytest

from sbmb.cli import main
from sbmb.sim.pico_faults import FAULTS, NOT_ON_PICO


def _rows(capsys, *names, rate=()):
    code = main(["pico", "faults", "--json", "--only"] + list(names) + list(rate))
    rows = json.loads(capsys.readouterr().out)
    assert [r["fault"] for r in rows] == list(names)
    return code, {r["fault"]: r for r in rows}


def test_a_stall_on_the_armed_pico_ends_in_a_watchdog_reset_and_bad_gains_never_move_a_motor(capsys):
    code, rows = _rows(capsys, "loop stall 0.3 s", "nan gains")
    stall = rows["loop stall 0.3 s"]
    assert stall["armed_before"] and stall["stalled"]
    assert stall["reaction"] == "watchdog reset"
    assert stall["motor_off_s"] is not None  # off at the pins, and stayed off
    gains = rows["nan gains"]
    assert not gains["armed_before"] and gains["motors_never_on"]
    assert gains["error_lines"] == 1 and gains["detail"].startswith("ConfigError: gains.json: ")
    assert "lqr_fast_discrete[0]" in gains["desk_refusal"]  # sbmb pico bundle refuses the file first
    assert code == (0 if all(r["passed"] for r in rows.values()) else 1)


def test_an_imu_that_stops_answering_is_the_drivers_sensor_fault_within_the_rows_deadline(capsys):
    # Each NACKed register read fails at once with EIO (tests/pico/test_pico_harness.py), so the driver's
    # retries fit the period and its stale-read limit, not the watchdog, turns the motor off.
    code, rows = _rows(capsys, "imu off")
    row = rows["imu off"]
    assert row["armed_before"] and row["reaction"] == "imu_io"
    assert row["motor_off_s"] is not None and row["passed"]  # off at the pins within 6 periods
    assert code == 0


def test_at_the_pis_100_hz_the_picos_loop_overruns_and_the_supervisor_refuses_to_arm(capsys):
    code, rows = _rows(capsys, "imu off", rate=("--rate-hz", "100"))
    row = rows["imu off"]
    assert row["period_ms"] == 10.0 and code == 1
    assert row["arm_answer"].startswith("arm refused: IMU or loop timing had a problem")
    assert not row["armed_before"] and not row["passed"]


def test_the_list_names_every_row_and_why_the_others_are_not_run(capsys):
    assert main(["pico", "faults", "--list"]) == 0
    out = capsys.readouterr().out
    for name in [f.name for f in FAULTS] + list(NOT_ON_PICO):
        assert name in out


@pytest.mark.parametrize("argv, word", [(["--only", "imu sideways"], "imu sideways"),
                                        (["--rate-hz", "0"], "--rate-hz")])
def test_bad_arguments_are_one_line(capsys, argv, word):
    assert main(["pico", "faults"] + argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and word in err[0]
