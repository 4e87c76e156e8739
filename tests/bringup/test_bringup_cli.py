"""`sbmb bringup` on the command line: the JSON report, --out with the comments kept, resuming, bad input
in one line."""

import json
import tomllib

import pytest

from bringup_rig import sim_board
from sbmb.boards import board_path
from sbmb.cli import main


def test_json_report_and_the_fixed_file(tmp_path, capsys):
    board = sim_board(tmp_path,
                      sim__wiring={"drive_motor_reversed": True, "imu_alignment": ["-x", "-y", "+z"]})
    out = str(tmp_path / "fixed.toml")
    assert main(["bringup", "--board", board, "--yes", "--json", "--to", "rc_link", "--out", out]) == 1
    captured = capsys.readouterr()
    report = json.loads(captured.out)
    assert set(report) >= {"passed", "steps"} and report["passed"] is False
    for step in report["steps"]:
        assert set(step) == {"name", "passed", "finding", "fix"}
        assert isinstance(step["passed"], bool) and isinstance(step["finding"], str)
        assert all(isinstance(v, dict) for v in step["fix"].values())
    fixes = dict((s["name"], s["fix"]) for s in report["steps"] if s["fix"])
    assert fixes == {"mounting": {"imu": {"alignment": ["-x", "-y", "+z"]}},
                     "drive_motor": {"drive_motor": {"reverse": True}}}
    assert "fixed: mounting, drive_motor (written to %s)" % out in captured.err
    original, fixed = open(board).read().splitlines(), open(out).read().splitlines()
    changed = [(a, b) for a, b in zip(original, fixed) if a != b]
    assert len(original) == len(fixed) and len(changed) == 2  # the two values, every comment kept
    assert tomllib.loads(open(out).read())["drive_motor"]["reverse"] is True
    assert (main(["bringup", "--board", out, "--yes", "--json", "--from", "mounting", "--to",
                  "drive_motor"]) == 0)
    again = json.loads(capsys.readouterr().out)
    assert again["passed"] and again["skipped"] == ["bus"] and [s["name"] for s in again["steps"]] == [
        "mounting", "gyro_sign", "wheel_motor", "drive_motor"]


def test_a_pi_without_an_i2c_bus_fails_at_the_first_step_in_one_line(capsys):
    assert main(["bringup", "--board", "pi", "--to", "mounting"]) == 1
    err = capsys.readouterr().out
    assert "[FAIL] bus: " in err and "enable I2C" in err and "Traceback" not in err
    assert "stopped at bus: fix what it says, then resume with sbmb bringup --board pi --from bus" in err


@pytest.mark.parametrize("args,files,message", [
    (["--board", "sim", "--from", "identify", "--to", "bus"], {}, "--to bus comes before --from identify"),
    (["--board", "sim", "--out", "{dir}/no/such/fixed.toml"], {}, "fixed.toml: cannot write there"),
    (["--board", "{dir}/b.toml"], {"b.toml": 'name = "sim"\nfactory = "sbmb.sim.board:open_sim_board"\n'
                                             '[sim.wiring]\nservo_reversed = "yes"\n'},
     "[sim.wiring] servo_reversed"),
    (["--board", "{dir}/b.toml"], {"b.toml": open(board_path("sim")).read().replace("[steer_servo]\n",
                                                                                    "[steer_servo]\ntrim = "
                                                                                    "3\n")},
     "[steer_servo] unknown key 'trim'"),
])
def test_bad_input_is_one_line(tmp_path, capsys, args, files, message):
    for name, text in files.items():
        (tmp_path / name).write_text(text)
    assert main(["bringup"] + [a.replace("{dir}", str(tmp_path)) for a in args]) == 2
    err = capsys.readouterr().err
    assert message in err and "Traceback" not in err and len(err.strip().splitlines()) == 1


def test_an_unknown_step_is_refused_by_the_parser(capsys):
    with pytest.raises(SystemExit) as exit_info:
        main(["bringup", "--board", "sim", "--from", "wheels"])
    assert exit_info.value.code == 2 and "invalid choice: 'wheels'" in capsys.readouterr().err
