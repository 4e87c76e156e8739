"""`sbmb bringup` on the simulated bike: wiring faults found, fixed, and a second bring-up passing; a
correctly wired bike passing at once (sbmb.bringup with the simulated hand)."""

import tomllib

import pytest

from bringup_rig import bring_up, sim_board
from sbmb.bringup.sequence import STEP_NAMES

BENCH_STEPS = STEP_NAMES[:STEP_NAMES.index("rc_link") + 1]  # the wiring checks, before calibration


def by_name(report):
    return dict((s["name"], s) for s in report["steps"])


def test_a_correctly_wired_bike_passes_at_once_and_nothing_changes(tmp_path):
    report, hand, _ = bring_up("sim", end="rc_link")
    assert report["passed"] and report["fixes"] == {}
    assert [s["name"] for s in report["steps"]] == list(BENCH_STEPS)
    assert all(s["passed"] and s["fix"] == {} for s in report["steps"])
    assert ("do", "tilt_right") in hand.log and ("ask", "drive_turned", "f") in hand.log


def test_every_fault_at_once_is_found_fixed_and_the_fixed_file_passes(tmp_path, wired):
    board = wired(imu_alignment=["+z", "-x", "-y"], imu_address=0x69, wheel_motor_reversed=True,
                  drive_motor_reversed=True, servo_reversed=True, servo_centre_deg=97.6)
    out = str(tmp_path / "fixed.toml")
    report, _, lines = bring_up(board, out=out, end="rc_link")
    steps = by_name(report)
    assert not report["passed"]
    assert steps["bus"]["fix"] == {"imu": {"address": 0x69}}
    assert steps["mounting"]["fix"] == {"imu": {"alignment": ["+z", "-x", "-y"]}}
    assert steps["gyro_sign"]["passed"]  # on the fixed mounting
    assert steps["wheel_motor"]["fix"] == {"wheel_motor": {"reverse": True}}
    assert steps["drive_motor"]["fix"] == {"drive_motor": {"reverse": True}}
    assert steps["servo_direction"]["fix"] == {"steer_servo": {"reverse": True}}
    assert abs(steps["servo_centre"]["fix"]["steer_servo"]["centre_deg"] - 97.6) <= 0.5
    servo_fix = steps["servo_travel"]["fix"]["steer_servo"]
    assert servo_fix == {"max_deg": pytest.approx(140.0 - 50.0 + 97.6, abs=5.0)} or "min_deg" in servo_fix
    fixed = tomllib.loads(open(out).read())
    assert fixed["imu"] == {"alignment": ["+z", "-x", "-y"], "address": 0x69}
    # the bike is still wired so: the file now says it
    assert fixed["sim"]["wiring"]["wheel_motor_reversed"] is True
    assert any(line.startswith("[FIX ] mounting:") for line in lines)
    again, _, _ = bring_up(out, end="rc_link")
    assert again["passed"] and again["fixes"] == {}, [s for s in again["steps"] if not s["passed"]]


@pytest.mark.parametrize("wiring,step,fix", [
    ({"imu_alignment": ["-y", "-x", "-z"]}, "mounting", {"imu": {"alignment": ["-y", "-x", "-z"]}}),
    ({"wheel_motor_reversed": True}, "wheel_motor", {"wheel_motor": {"reverse": True}}),
    ({"servo_centre_deg": 84.0}, "servo_centre", {"steer_servo": {"centre_deg": 84.0}}),
])
def test_one_fault_is_caught_by_its_step_alone(wired, tmp_path, wiring, step, fix):
    out = str(tmp_path / "fixed.toml")
    report, _, _ = bring_up(wired(**wiring), out=out, end="servo_centre")
    wrong = [s for s in report["steps"] if not s["passed"]]
    assert [s["name"] for s in wrong] == [step] and wrong[0]["fix"] == fix
    again, _, _ = bring_up(out, start=step, end=step)
    assert again["passed"] and again["skipped"] == list(STEP_NAMES[:STEP_NAMES.index(step)])


def test_a_fault_it_cannot_fix_stops_the_run_and_a_later_run_resumes(tmp_path):
    board = sim_board(tmp_path, sim__wiring={"servo_centre_deg": 130.0})  # 40 deg off: beyond a trim
    report, _, lines = bring_up(board, end="servo_travel")
    assert (report["stopped_at"] == "servo_centre"
            and report["not_run"] == ["servo_travel"] + list(STEP_NAMES[8:]))
    assert "put it back on the splines nearest straight" in by_name(report)["servo_centre"]["finding"]
    moved = sim_board(tmp_path, "moved.toml", sim__wiring={"servo_centre_deg": 92.0})  # the horn re-seated
    again, _, _ = bring_up(moved, start="servo_centre", end="servo_travel")
    assert again["skipped"] == list(STEP_NAMES[:6]) and by_name(again)["servo_centre"]["fix"]


def test_without_consent_nothing_moves(tmp_path):
    """The simulated person says no (no --yes, nobody at a terminal): the wheel step stops the run, the
    wheel never turned."""
    report, hand, _ = bring_up("sim", yes=False, end="rc_link")
    assert report["stopped_at"] == "wheel_motor"
    assert "needs your go-ahead" in by_name(report)["wheel_motor"]["finding"]
    assert [e for e in hand.log if e[0] == "consent"] and hand.board is not None


def test_the_later_steps_calibrate_arm_and_identify_through_their_commands(tmp_path):
    out = str(tmp_path / "fixed.toml")
    report, _, _ = bring_up(sim_board(tmp_path, sim__wiring={"wheel_motor_reversed": True},
                                      wheel_motor={"reverse": True}),
                            out=out, start="calibration", tmp_path=tmp_path,
                            identify_args=["--balance-s", "6"])
    steps = by_name(report)
    assert report["passed"], report["steps"]
    assert "gyro bias (+1.0" in steps["calibration"]["finding"]  # the sensor model's turn-on bias
    assert (tmp_path / "calibration.json").exists() and (tmp_path / "identified.toml").exists()
    arm = steps["first_arm"]["finding"]
    assert "lean within" in arm and "of the +-128 allowed" in arm
    assert 0 < int(arm.split("PWM up to ")[1].split()[0]) <= 128  # the reduced limit held inside the loop
    assert steps["identify"]["finding"].startswith("a = M g l / J = ")


def test_a_reversed_wheel_the_wheel_step_did_not_see_fails_the_first_arm(tmp_path):
    board = sim_board(tmp_path, sim__wiring={"wheel_motor_reversed": True})
    report, _, _ = bring_up(board, start="first_arm", end="first_arm", tmp_path=tmp_path)
    assert report["stopped_at"] == "first_arm" and "fell" in report["steps"][0]["finding"]
