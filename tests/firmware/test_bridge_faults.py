"""The fault campaign's fast subset through the bridge: the real firmware in simavr, the bridge board on
its pty, the bike coupled in lockstep; times to motor off read at the Nano's pins, in simulated time."""

import json

import pytest

from sbmb import cli
from sbmb.params import load_params
from sbmb.sim import bridge_campaign

SUBSET = ("bridge link lost", "imu off", "pi frames bad crc")


@pytest.fixture(scope="module")
def rows(firmware):
    return {r["fault"]: r for r in bridge_campaign.campaign(load_params(), SUBSET, seed=0, firmware=firmware)}


def test_each_row_cuts_the_motor_at_the_pins_in_time_latches_and_re_arms(rows):
    assert sorted(rows) == sorted(SUBSET)
    failed = {name: r for name, r in rows.items() if not r["passed"]}
    assert failed == {}
    for r in rows.values():  # what `passed` stands for, spelled out
        assert r["armed_before"] and r["latched"] and r["reset_refused_during"] and r["arm_refused_during"]
        assert r["motor_off_s"] <= r["deadline_s"] and r["rearm_after"] == "accepted" and r["balancing_again"]


def test_a_lost_pty_and_a_broken_crc_are_cut_by_the_nanos_own_200_ms_watchdog(rows):
    """The Pi cannot reach the Nano in either: only the firmware's watchdog can stop the motor, 200 ms
    after the last frame it took (the Pi sends one every 10 ms period)."""
    period_s = 1.0 / load_params().loop.rate_hz
    for name in ("bridge link lost", "pi frames bad crc"):
        assert 0.2 - period_s - 0.001 <= rows[name]["motor_off_s"] <= 0.2 + 0.0005, rows[name]
    assert rows["pi frames bad crc"]["reaction"] == "imu_nano"  # the Pi hears the Nano's LINK_TIMEOUT
    assert rows["bridge link lost"]["reaction"] == "imu_link"  # the Pi sees its port fail


def test_a_silent_chip_is_caught_on_the_pi_before_the_nano_gives_up(rows):
    """No IMU frame for the board's imu_timeout_s (50 ms) faults the Pi; the Nano disarms itself only
    after 10 failed reads (100 ms)."""
    r = rows["imu off"]
    assert r["reaction"] == "imu_link" and 0.05 <= r["motor_off_s"] < 0.1


def test_rows_the_bridge_cannot_do_are_listed_with_the_reason(capsys):
    assert cli.main(["faults", "--board", "bridge", "--json", "--fault", "battery 4.5 V",
                     "--fault", "wheel at 95 % no-load"]) == 0
    rows = json.loads(capsys.readouterr().out)
    assert [r["fault"] for r in rows] == ["wheel at 95 % no-load", "battery 4.5 V"]
    assert all(r["passed"] is None and "the" in r["not_run"] for r in rows)
    assert cli.main(["faults", "--board", "bridge", "--fault", "battery 4.5 V"]) == 0
    out = capsys.readouterr().out
    assert "battery 4.5 V" in out and "not run: the Nano measures no battery voltage" in out


def test_a_fault_of_another_board_is_one_line(capsys):
    assert cli.main(["faults", "--board", "sim", "--fault", "bridge link lost"]) == 2
    err = capsys.readouterr().err
    assert "not a row of the sim board" in err and len(err.strip().splitlines()) == 1


def test_frames_the_nano_drops_are_seen_on_the_pi_as_a_link_down(rows):
    """The Nano's stream still arrives while every Pi frame fails its CRC: only the STATUS the Pi asks for
    (board.link_ok) shows that the Nano takes nothing, and that refuses the reset while it lasts."""
    assert "link is down" in rows["pi frames bad crc"]["reset_refusal"]
