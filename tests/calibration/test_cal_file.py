"""The calibration file: round trip, atomic write, every file error, and the thesis's own numbers."""

import json
import os

import numpy as np
import pytest

from calibration_synthetic import distort, unit_directions
from sbmb.calibration import calfile
from sbmb.calibration.apply import load_calibration
from sbmb.calibration.ellipsoid import fit_accelerometer, fit_magnetometer
from sbmb.calibration.gyro_bias import estimate_gyro_bias
from sbmb.core.messages import ImuSample
from sbmb.errors import ConfigError

THESIS_FILE = os.path.join(os.path.dirname(calfile.__file__), "..", "data", "thesis_calibration.json")
# Appendix II (and III): accelerometer B and M, as printed in the thesis.
THESIS_B = (-0.060484, 0.100788, 0.925356)
THESIS_M = ((1.010725, -0.001955, 0.000323), (-0.001955, 0.998625, 0.001641), (0.000323, 0.001641, 1.055832))
# Appendix III: magnetometer A and b.
THESIS_A = ((1.0004, 0.0157, 0.0156), (0.0157, 1.0492, 0.0909), (0.0156, 0.0909, 0.9610))
THESIS_MAG_B = (1.2579, -10.3320, -5.5533)


def saved_file(tmp_path):
    path = str(tmp_path / "cal.json")
    rng = np.random.default_rng(0)
    t = np.arange(300) / 100.0
    gyro = estimate_gyro_bias(t, 0.01 + rng.normal(scale=1e-3, size=(300, 3)),
                              np.tile([0, 0, -9.81], (300, 1)))
    accel = fit_accelerometer(distort(9.81 * unit_directions(30), np.diag([1.02, 0.98, 1.01]),
                                      [0.2, -0.1, 0.3], 0.003))
    mag = fit_magnetometer(distort(48 * unit_directions(500), np.diag([1.1, 0.9, 1.0]), [10, -20, 5], 0.2))
    date = calfile.utc_now()
    calfile.save_section(path, "sim:MPU-9250", "gyro", calfile.gyro_section(gyro, date))
    calfile.save_section(path, "sim:MPU-9250", "accel", calfile.accel_section(accel, date))
    calfile.save_section(path, "sim:MPU-9250", "mag", calfile.mag_section(mag, date))
    return path, gyro, accel, mag


def test_round_trip_keeps_every_section_and_applies_them(tmp_path):
    path, gyro, accel, mag = saved_file(tmp_path)
    data = calfile.read_calibration_file(path, sensor="sim:MPU-9250")
    assert data["version"] == 1 and data["sensor"] == "sim:MPU-9250"
    assert data["mag"]["kind"] == mag.kind and data["mag"]["quality"] == mag.quality
    assert data["accel"]["quality"]["points"] == 30
    cal = load_calibration(path, sensor="sim:MPU-9250")
    raw = ImuSample(1.5, (0.1, 0.2, 0.3), (1.0, -2.0, 9.0), (30.0, -5.0, 40.0))
    out = cal.apply(raw)
    assert out.t == 1.5
    assert out.gyr == pytest.approx(np.array(raw.gyr) - gyro.bias, abs=1e-15)
    assert out.acc == pytest.approx(accel.calibrate([raw.acc])[0], rel=1e-14)
    assert out.mag == pytest.approx(mag.calibrate([raw.mag])[0], rel=1e-14)
    assert cal.apply(ImuSample(0.0, raw.gyr, raw.acc, None)).mag is None


def test_file_is_human_readable_with_one_row_per_line(tmp_path):
    path = saved_file(tmp_path)[0]
    text = open(path).read()
    assert '"M": [\n' in text and text.count("\n") < 120
    assert [name for name in os.listdir(tmp_path)] == ["cal.json"]  # no temporary file left behind


def test_failed_write_leaves_the_old_file(tmp_path, monkeypatch):
    path = saved_file(tmp_path)[0]
    before = open(path).read()

    def broken_replace(src, dst):
        raise OSError("disk full")

    monkeypatch.setattr(os, "replace", broken_replace)
    section = json.loads(before)["gyro"]
    with pytest.raises(OSError, match="disk full"):
        calfile.save_section(path, "sim:MPU-9250", "gyro", dict(section, bias_rad_s=[0.5, 0.5, 0.5]))
    assert open(path).read() == before
    assert os.listdir(tmp_path) == ["cal.json"]


def test_another_sensors_file_is_refused_and_kept(tmp_path):
    path = saved_file(tmp_path)[0]
    before = open(path).read()
    with pytest.raises(ConfigError, match=r"cal.json: this calibration is for sensor 'sim:MPU-9250', not for "
                       r"'pi:MPU-9250'"):
        load_calibration(path, sensor="pi:MPU-9250")
    with pytest.raises(ConfigError, match=r"holds the calibration of sensor 'sim:MPU-9250', not "
                       r"'pi:MPU-9250'; choose another --out"):
        calfile.save_section(path, "pi:MPU-9250", "gyro", {"date_utc": "x", "kind": "static_average",
                                                           "bias_rad_s": [0.0, 0.0, 0.0], "quality": None})
    assert open(path).read() == before


def edited(tmp_path, change):
    path = saved_file(tmp_path)[0]
    data = json.load(open(path))
    change(data)
    with open(path, "w") as f:
        json.dump(data, f)
    return path


@pytest.mark.parametrize("change, message", [
    (lambda d: d.update(version=2), r"calibration file version 2 is unknown; this sbmb reads version 1"),
    (lambda d: d.pop("version"), r"version None is unknown"),
    (lambda d: d.update(format="something"), r"field 'format' is 'something', expected 'sbmb-calibration'"),
    (lambda d: d.update(sensor=""), r"field 'sensor' must name the sensor"),
    (lambda d: d["accel"].pop("M"), r"accel: missing field 'M'"),
    (lambda d: d["mag"].update(b_ut=[1, 2]), r"mag.b_ut: expected a list of 3 numbers"),
    (lambda d: d["mag"]["A"][1].__setitem__(2, "x"), r"mag.A\[1\]\[2\]: expected a number, got 'x'"),
    (lambda d: d["accel"].update(M=[[1, 0, 0], [0, 1, 0], [0, 0, 0]]), r"accel.M: matrix has determinant 0"),
    (lambda d: d["gyro"].update(bias_rad_s=[0, True, 0]),
     r"gyro.bias_rad_s\[1\]: expected a number, got True"),
    (lambda d: d.update(gyro=[1, 2, 3]), r"field 'gyro' must be an object"),
])
def test_every_field_error_names_the_field(tmp_path, change, message):
    path = edited(tmp_path, change)
    with pytest.raises(ConfigError, match=message):
        load_calibration(path)
    with pytest.raises(ConfigError, match=message):
        calfile.read_calibration_file(path)


@pytest.mark.parametrize("change, message", [
    (lambda d: d["mag"].update(kind="magic"),
     r"mag.kind is 'magic', expected one of hard_iron, diagonal, full"),
    (lambda d: d["accel"].pop("date_utc"), r"accel.date_utc must be the date of the calibration"),
    (lambda d: d["gyro"].update(quality=3), r"gyro.quality must be an object or null"),
])
def test_record_keeping_fields_are_checked_when_the_file_is_read(tmp_path, change, message):
    with pytest.raises(ConfigError, match=message):
        calfile.read_calibration_file(edited(tmp_path, change))


def test_corrupt_file(tmp_path):
    path = saved_file(tmp_path)[0]
    text = open(path).read()
    with open(path, "w") as f:
        f.write(text[: len(text) // 2])  # cut off mid-write
    with pytest.raises(ConfigError, match=r"cal.json: corrupt calibration file, not valid JSON"):
        load_calibration(path)
    with pytest.raises(ConfigError, match=r"cal.json: corrupt calibration file: line \d+ column \d+"):
        calfile.read_calibration_file(path)


def test_empty_and_missing_files(tmp_path):
    empty = tmp_path / "empty.json"
    empty.write_text("{}")
    with pytest.raises(ConfigError, match="field 'format' is None"):
        load_calibration(str(empty))
    with pytest.raises(ConfigError, match="no.json: cannot read calibration file"):
        load_calibration(str(tmp_path / "no.json"))
    bare = tmp_path / "bare.json"
    bare.write_text('{"format": "sbmb-calibration", "version": 1, "sensor": "s"}')
    with pytest.raises(ConfigError, match="holds no 'gyro', 'accel' or 'mag' section"):
        load_calibration(str(bare))


def test_thesis_numbers_load_and_reproduce_its_formulas_exactly():
    data = calfile.read_calibration_file(THESIS_FILE)
    cal = load_calibration(THESIS_FILE)
    assert cal.acc_bias == THESIS_B and cal.acc_matrix == THESIS_M
    assert cal.mag_bias == THESIS_MAG_B and cal.mag_matrix == THESIS_A
    assert data["mag"]["field_strength_ut"] is None
    rng = np.random.default_rng(7)
    for raw_acc, raw_mag in zip(rng.normal(scale=9.81, size=(200, 3)).tolist(),
                                rng.normal(scale=50, size=(200, 3)).tolist()):
        out = cal.apply(ImuSample(0.0, (0.0, 0.0, 0.0), tuple(raw_acc), tuple(raw_mag)))
        d = [raw_acc[i] - THESIS_B[i] for i in range(3)]
        expected = tuple(THESIS_M[i][0] * d[0] + THESIS_M[i][1] * d[1] + THESIS_M[i][2] * d[2]
                         for i in range(3))
        assert out.acc == expected                                           # M (raw - B), bit for bit
        assert np.allclose(out.acc, np.array(THESIS_M) @ (np.array(raw_acc) - THESIS_B), rtol=1e-15,
                           atol=1e-14)
        # MATLAB's (raw - b) * A with row vectors; A is symmetric, so it is A (raw - b).
        assert np.allclose(out.mag, (np.array(raw_mag) - THESIS_MAG_B) @ np.array(THESIS_A), rtol=1e-15,
                           atol=1e-13)
