"""`sbmb run` end to end on the sim board (virtual clock): the same loop, log and summary as on the Pi."""

import argparse
import os
import re

import pytest

from sbmb.commands import run as run_command
from sbmb.errors import ConfigError


def parse(*argv):
    parser = argparse.ArgumentParser()
    run_command.add_arguments(parser)
    return parser.parse_args(argv)


def test_run_on_the_sim_board_balances_and_logs_every_step(tmp_path, capsys):
    log = tmp_path / "logs" / "run.csv"
    assert run_command.run(parse("--board", "sim", "--duration", "3", "--log", str(log))) == 0
    rows = log.read_text().splitlines()
    assert rows[0].startswith("t_s,state,lean_deg")
    assert len(rows) == 1 + 401  # 1 s calibration + 3 s at 100 Hz, the last period at t = 3.0 s
    last = rows[-1].split(",")
    assert last[1] == "armed" and abs(float(last[2])) < 0.5  # balancing, upright, at the end
    out = capsys.readouterr().out
    assert "sbmb run: duration reached (3.0 s)" in out and "401 steps, 0 overruns" in out


def test_a_controller_needing_an_encoder_is_refused_on_a_board_without_one(tmp_path):
    with pytest.raises(ConfigError, match="needs a wheel encoder"):
        run_command.run(parse("--board", "sim", "--controller", "lqr-encoder", "--log",
                              str(tmp_path / "r.csv")))


def test_time_in_the_log_name_becomes_the_start_time(tmp_path):
    assert (run_command.run(parse("--board", "sim", "--duration", "0.5", "--log",
                                  str(tmp_path / "run-{time}.csv"))) == 0)
    names = sorted(os.listdir(tmp_path))
    assert len(names) == 2 and re.fullmatch(r"run-\d{8}-\d{6}\.csv", names[0])
    assert names[1] == names[0][:-4] + ".meta.json"  # the run's settings beside its log


def test_a_calibration_file_for_another_sensor_is_refused(tmp_path):
    thesis = os.path.join(os.path.dirname(run_command.__file__), "..", "data", "thesis_calibration.json")
    log = str(tmp_path / "r.csv")
    with pytest.raises(ConfigError,
                       match=r"this calibration is for sensor 'thesis:MPU-9250', not for 'sim:MPU-9250'"):
        run_command.run(parse("--board", "sim", "--duration", "0.5", "--calibration", thesis, "--log", log))
    # Naming the sensor accepts the file: the run happens and logs every step.
    run_command.run(parse("--board", "sim", "--duration", "0.5", "--calibration", thesis,
                          "--sensor-id", "thesis:MPU-9250", "--log", log))
    assert len(open(log).read().splitlines()) == 1 + 151
