"""The fault-injection campaign's fast subset through the CLI: every row passes (reaction, deadline,
latched, a reset and an arm refused while the fault lasts, re-armed after), in simulated time."""

import json

import pytest

from sbmb import cli

EMULATED_SUBSET = ("imu off", "imu stuck", "imu garbage", "imu brown-out", "imu intermittent",
                   "loop stall 0.3 s")


def campaign(capsys, *argv):
    code = cli.main(["faults", "--json", *argv])
    rows = json.loads(capsys.readouterr().out)
    return code, rows


def test_every_fault_on_the_sim_board_gets_its_reaction_within_its_deadline_and_latches(capsys):
    code, rows = campaign(capsys)
    failed = [r for r in rows if not r["passed"]]
    assert failed == [] and code == 0
    names = [r["fault"] for r in rows]
    for kind in ("off", "stuck", "garbage", "wrong", "slow", "delayed", "intermittent"):
        assert "imu " + kind in names  # every kind PX4's failure injection knows
    by_name = {r["fault"]: r for r in rows}
    # the watchdog, mid-stall
    assert by_name["loop stall 0.3 s"]["motor_off_s"] == pytest.approx(0.2, abs=1e-3)
    assert by_name["imu saturated"]["reaction"] == "imu_saturated"  # not "fell"
    assert by_name["push beyond capture"]["detail"].startswith("fell:") and "capture region" in by_name[
        "push beyond capture"]["detail"]
    rc = by_name["rc link lost"]
    assert rc["reaction"] == "rc_link_lost" and not rc["latched"] and rc["drive_off_s"] <= rc["deadline_s"]


def test_the_real_driver_on_the_emulated_chip(capsys):
    argv = ["--board", "emulated"]
    for name in EMULATED_SUBSET:
        argv += ["--fault", name]
    code, rows = campaign(capsys, *argv)
    assert sorted(r["fault"] for r in rows) == sorted(EMULATED_SUBSET)
    assert [r for r in rows if not r["passed"]] == [] and code == 0


def test_an_unknown_fault_is_one_line(capsys):
    assert cli.main(["faults", "--fault", "gremlins"]) == 2
    err = capsys.readouterr().err
    assert "unknown" in err and len(err.strip().splitlines()) == 1



def test_the_table_is_printed_without_the_provoked_faults_log_lines():
    """The supervisor's warnings of the injected faults are what the table reports: only with -v (a
    process of its own: the command's logging as a user gets it)."""
    import subprocess
    import sys

    def faults(*flags):
        argv = [sys.executable, "-m", "sbmb", *flags, "faults", "--fault", "imu stuck", "--jobs", "1"]
        return subprocess.run(argv, capture_output=True, text=True, timeout=300)

    quiet, verbose = faults(), faults("-v")
    assert quiet.returncode == 0 and "imu stuck" in quiet.stdout
    assert "WARNING" not in quiet.stderr and "fault (imu_stuck)" in verbose.stderr
