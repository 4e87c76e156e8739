"""`sbmb ride`: the summary's JSON keys, the CSV's columns, the plot, clear errors."""

import csv
import json

import pytest

from sbmb.cli import main


JSON_KEYS = ("stayed_up", "max_abs_lean_deg", "max_abs_wheel_speed_rad_s", "wheel_speed_limit_rad_s",
             "rms_wheel_voltage_v", "distance_m", "stop_reason")
CSV_COLUMNS = ("t_s", "x_m", "y_m", "heading_deg", "speed_m_s", "true_speed_m_s", "lean_deg", "true_lean_deg",
               "steer_deg", "true_steer_deg", "wheel_speed_est_rad_s", "true_wheel_speed_rad_s", "voltage_v",
               "drive_voltage_v", "state")


def test_a_ride_prints_the_summary_as_json_and_writes_the_csv_and_the_plot(tmp_path, capsys):
    """The shipped bike (its L293D and battery believed by the drive too: it rides the commanded speed)."""
    code = main(["ride", "--scenario", "link-loss", "--speed", "0.5", "--json", "--out", str(tmp_path)])
    summary = json.loads(capsys.readouterr().out)
    assert code == 0 and summary["stayed_up"] is True
    for key in JSON_KEYS:
        assert key in summary
    assert summary["wheel_speed_limit_rad_s"] > summary["max_abs_wheel_speed_rad_s"] > 0.0
    assert summary["speed_m_s"] == 0.5 and summary["distance_m"] > 2.0
    assert summary["files"] == [str(tmp_path / "ride.csv"), str(tmp_path / "ride.png")]
    assert (tmp_path / "ride.png").stat().st_size > 10000
    with open(tmp_path / "ride.csv") as f:
        rows = list(csv.DictReader(f))
    for column in CSV_COLUMNS:
        assert column in rows[0]
    assert max(float(r["true_speed_m_s"]) for r in rows) == pytest.approx(0.5, abs=0.02)


def test_the_text_summary_names_the_scenario_and_the_figures(tmp_path, capsys):
    scenario = tmp_path / "straight.txt"
    scenario.write_text("0.2 q\n0.5..3.0 F\n")
    code = main(["ride", "--scenario", str(scenario), "--controller", "riding-wheel", "--out", str(tmp_path),
                 "--no-plot", "--speed-sensor", "8"])
    out = capsys.readouterr().out
    assert code == 0 and out.startswith("sbmb ride: %s (scenario file), riding-wheel controller" % scenario)
    assert ("stayed up        yes" in out and "peak wheel speed" in out
            and not (tmp_path / "ride.png").exists())


@pytest.mark.parametrize("args, words", [
    (["--scenario", "nosuch"], "--scenario 'nosuch': neither a built-in scenario (figure8, slalom"),
    (["--speed-sensor", "-2"], "--speed-sensor -2"),
])
def test_bad_options_are_one_line_errors(tmp_path, capsys, args, words):
    assert main(["ride", "--out", str(tmp_path), "--no-plot"] + args) == 2
    err = capsys.readouterr().err
    assert words in err and err.count("\n") == 1


def test_a_speed_must_be_positive(capsys):
    with pytest.raises(SystemExit) as exit_info:
        main(["ride", "--speed", "-1"])
    assert exit_info.value.code == 2 and "expected a speed > 0 m/s, got -1" in capsys.readouterr().err
