"""`sbmb calibrate`: live on the simulated board, from a recorded log, --json, --plot, and its errors."""

import json

import numpy as np
import pytest

from sbmb.calibration.apply import load_calibration
from sbmb.sim.calibration_motion import DEMO_DISTORTION, scripted_imu
from sbmb.cli import main
from sbmb.imu_csv import ImuCsvWriter
from sbmb.params import load_params

COLUMNS = ["t", "gyr_x", "gyr_y", "gyr_z", "acc_x", "acc_y", "acc_z", "mag_x", "mag_y", "mag_z"]


def sbmb_json(capsys, *argv):
    report, _ = sbmb_json_and_progress(capsys, *argv)
    return report


def sbmb_json_and_progress(capsys, *argv):
    assert main(list(argv) + ["--json"]) == 0
    captured = capsys.readouterr()
    return json.loads(captured.out), captured.err


def record_log(path, sensor, moved=False):
    """Writes what the simulated IMU reports along a motion script as a CSV log (mag cells empty when
    None)."""
    params = load_params().replace(**DEMO_DISTORTION)
    imu, clock, rate_hz, duration_s = scripted_imu(params, sensor, seed=3)
    with ImuCsvWriter(path, flush_every=100) as out:
        for k in range(int(duration_s * rate_hz)):
            s = imu.read()
            gyr = list(s.gyr)
            if moved and 200 <= k < 220:
                gyr[1] += 1.0          # a 0.2 s turn at 57 deg/s about Y
            out.write(s.t, gyr, s.acc, s.mag, 0.0)
            clock.advance_us(int(1e6 / rate_hz))


def test_live_sim_calibration_of_all_three_sensors_into_one_file(tmp_path, capsys):
    out = str(tmp_path / "cal.json")
    png = tmp_path / "gyro.png"
    gyro, progress = sbmb_json_and_progress(capsys, "calibrate", "gyro", "--board", "sim",
                                            "--demo-distortion", "--out", out, "--plot", str(png))
    assert "] 100%  hold still" in progress and png.read_bytes()[:4] == b"\x89PNG"
    accel, progress = sbmb_json_and_progress(capsys, "calibrate", "accel", "--demo-distortion", "--out", out)
    assert "turn to a new orientation and hold still" in progress and "] 100%" in progress
    mag, progress = sbmb_json_and_progress(capsys, "calibrate", "mag", "--demo-distortion", "--out", out,
                                           "--kind", "full")
    assert "rotate about X (+Z along the field)" in progress and "] 100%" in progress
    assert np.degrees(gyro["bias"]) == pytest.approx([1.0, -0.5, 0.3], abs=0.02)
    assert accel["B"] == pytest.approx(DEMO_DISTORTION["sensor_model__accel_bias_m_s2"], abs=0.01)
    assert np.array(accel["M"]).shape == (3, 3) and accel["kind"] == "full"
    assert mag["b"] == pytest.approx(DEMO_DISTORTION["sensor_model__mag_hard_iron_ut"], abs=0.1)
    assert mag["kind"] == "full" and np.linalg.det(mag["A"]) == pytest.approx(1.0)
    assert mag["field_strength_ut"] == pytest.approx(49.39, abs=0.05)
    assert mag["quality"]["norm_spread_after_pct"] < 1.0 < mag["quality"]["norm_spread_before_pct"]
    cal = load_calibration(out, sensor="sim:MPU-9250")
    assert (cal.gyro_bias == tuple(gyro["bias"]) and cal.acc_bias == tuple(accel["B"])
            and cal.mag_bias == tuple(mag["b"]))


def test_from_log_with_plot(tmp_path, capsys):
    log = str(tmp_path / "mag.csv")
    record_log(log, "mag")
    png = tmp_path / "mag.png"
    report = sbmb_json(capsys, "calibrate", "mag", "--from", log, "--out", str(tmp_path / "c.json"), "--plot",
                       str(png))
    assert report["b"] == pytest.approx(DEMO_DISTORTION["sensor_model__mag_hard_iron_ut"], abs=0.1)
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_accel_from_log_finds_the_static_poses(tmp_path, capsys):
    log = str(tmp_path / "acc.csv")
    record_log(log, "accel")
    report = sbmb_json(capsys, "calibrate", "accel", "--from", log, "--out", str(tmp_path / "c.json"))
    assert report["quality"]["points"] == 26
    assert report["quality"]["norm_spread_after_pct"] < 0.5


def test_moved_during_gyro_log_is_refused(tmp_path, capsys):
    log = str(tmp_path / "gyro.csv")
    record_log(log, "gyro", moved=True)
    assert main(["calibrate", "gyro", "--from", log, "--out", str(tmp_path / "c.json")]) == 2
    err = capsys.readouterr().err
    assert "moved while the gyro bias was measured: it turned 11." in err
    assert not (tmp_path / "c.json").exists()


@pytest.mark.parametrize("text, message", [
    ("t,gyr_x,gyr_y,gyr_z,acc_x,acc_y\n", "missing column(s) acc_z, mag_x, mag_y, mag_z"),
    ("", "empty file"),
    (",".join(COLUMNS) + "\n", "the log has a header but no samples"),
    (",".join(COLUMNS) + "\n0,0,0,0,0,0,-9.8,1,2,3\n0.01,0,0,0,0,zero,-9.8,1,2,3\n",
     "row 3, column acc_y: expected a number, got 'zero'"),
    (",".join(COLUMNS) + "\n0,0,0,0,0,0,-9.8,1,2\n", "row 2 has 9 cells, the header 10"),
])
def test_bad_logs_name_the_line_and_column(tmp_path, capsys, text, message):
    log = tmp_path / "bad.csv"
    log.write_text(text)
    assert main(["calibrate", "mag", "--from", str(log), "--out", str(tmp_path / "c.json")]) == 2
    assert message in capsys.readouterr().err


def test_option_errors(tmp_path, capsys):
    assert main(["calibrate", "mag", "--from", "x.csv", "--demo-distortion"]) == 2
    assert "--demo-distortion only applies to the live simulated board" in capsys.readouterr().err
    assert main(["calibrate", "gyro", "--kind", "full"]) == 2
    assert "--kind applies to accel and mag" in capsys.readouterr().err
