"""The IMU CSV format: one writer, one reader, the same rules for `sbmb fuse` and `sbmb calibrate --from`."""

import math
import os

import pytest

from micropython_runner import run_micropython, scratch_dir
from sbmb.errors import UserError
from sbmb.imu_csv import COLUMNS, ImuCsvWriter, read_imu_csv

ROWS = [
    (0.0, (0.01, -0.02, 0.03), (0.1, 0.2, -9.81), (18.0, 0.5, 45.0), 2.5),
    (0.01, (0.011, -0.021, 0.031), (0.11, 0.21, -9.8), None, None),
    (0.02, (1e-7, 2.5e3, -3.0), (0.0, 0.0, -9.81), (float("nan"), 1.0, 2.0), 0.0),
]


def test_round_trip_keeps_values_and_empty_cells(tmp_path):
    path = str(tmp_path / "imu.csv")
    with ImuCsvWriter(path) as log:
        for row in ROWS:
            log.write(*row)
    got = read_imu_csv(path)
    assert [r[0] for r in got] == [0.0, 0.01, 0.02]
    for (t, gyr, acc, mag, speed), want in zip(got, ROWS):
        assert gyr == pytest.approx(want[1], rel=1e-8) and acc == pytest.approx(want[2], rel=1e-8)
    assert got[0][3] == pytest.approx(ROWS[0][3]) and got[0][4] == 2.5
    assert got[1][3] is None and got[1][4] is None  # no magnetometer sample, speed unknown
    assert got[2][3] is None and got[2][4] == 0.0  # a non-finite field sample is no sample
    assert open(path).readline().strip() == ",".join(COLUMNS)


def test_each_row_is_on_disk_when_written(tmp_path):
    path = str(tmp_path / "imu.csv")
    log = ImuCsvWriter(path)
    log.write(*ROWS[0])
    assert len(read_imu_csv(path)) == 1  # flushed per row by default: a crash loses nothing written
    log.close()


def test_reader_takes_any_column_order_and_ignores_extras(tmp_path):
    path = tmp_path / "imu.csv"
    path.write_text("acc_z,t,note,gyr_x,gyr_y,gyr_z,acc_x,acc_y\n-9.8,0.5,x,1,2,3,4,5\n")
    (t, gyr, acc, mag, speed), = read_imu_csv(str(path))
    assert (t, gyr, acc, mag, speed) == (0.5, (1.0, 2.0, 3.0), (4.0, 5.0, -9.8), None, None)


HEADER = ",".join(COLUMNS)


@pytest.mark.parametrize("text, message", [
    ("", "empty file"),
    ("t,gyr_x,gyr_y,gyr_z,acc_x,acc_y\n", "missing column(s) acc_z"),
    ("t,gyr_x,gyr_y,gyr_z,acc_x,acc_y,acc_z,mag_x\n", "missing column(s) mag_y, mag_z"),
    (HEADER + "\n", "header but no samples"),
    (HEADER + "\n0,0,0,0,0,0,-9.8,,,,\n0.01,0,0,0,0,zero,-9.8,,,,\n",
     "row 3, column acc_y: expected a number, got 'zero'"),
    (HEADER + "\n0,0,0,0,0,0,-9.8,,,,\n0.01,0,nan,0,0,0,-9.8,,,,\n",
     "row 3, column gyr_y: expected a finite number, got nan"),
    (HEADER + "\n0,0,0,0,0,0,-9.8,,,\n", "row 2 has 10 cells, the header 11"),
    (HEADER + "\n0,0,0,0,0,0,-9.8,,,,\n0,0,0,0,0,0,-9.8,,,,\n", "row 3, column t: 0 does not increase"),
    (HEADER + "\n0,0,0,0,0,0,-9.8,1,,3,\n", "row 2, column mag_y: expected a number, got ''"),
    (HEADER + "\n0,0,0,0,0,0,-9.8,,,,fast\n", "row 2, column speed: expected a number, got 'fast'"),
])
def test_bad_logs_name_the_file_row_and_column(tmp_path, text, message):
    path = tmp_path / "bad.csv"
    path.write_text(text)
    with pytest.raises(UserError) as err:
        read_imu_csv(str(path))
    assert str(path) in str(err.value) and message in str(err.value)


def test_need_mag(tmp_path):
    path = tmp_path / "nomag.csv"
    path.write_text("t,gyr_x,gyr_y,gyr_z,acc_x,acc_y,acc_z\n0,0,0,0,0,0,-9.8\n")
    with pytest.raises(UserError, match="missing column"):
        read_imu_csv(str(path), need_mag=True)
    path.write_text(HEADER + "\n0,0,0,0,0,0,-9.8,,,,\n")
    with pytest.raises(UserError, match="no row has a magnetometer sample"):
        read_imu_csv(str(path), need_mag=True)


def test_missing_file_and_unwritable_path_are_user_errors(tmp_path):
    with pytest.raises(UserError, match="cannot open"):
        read_imu_csv(str(tmp_path / "none.csv"))
    with pytest.raises(UserError, match="cannot write"):
        ImuCsvWriter(str(tmp_path / "no" / "such" / "dir.csv"))


def test_writer_and_reader_run_under_micropython():
    """The runtime writes raw-IMU logs with the same module; what MicroPython writes, CPython reads."""
    with scratch_dir() as folder:
        writer_and_reader_under_micropython(os.path.join(folder, "mp.csv"))


def writer_and_reader_under_micropython(path):
    out = run_micropython("""
from sbmb.imu_csv import ImuCsvWriter, read_imu_csv
w = ImuCsvWriter(%r)
w.write(0.0, (0.1, 0.2, 0.3), (0.0, 0.0, -9.81), (18.0, 0.0, 45.0), 1.5)
w.write(0.01, (0.1, 0.2, 0.3), (0.0, 0.0, -9.81), None)
w.close()
rows = read_imu_csv(%r)
print(len(rows), rows[1][3], rows[0][4])
""" % (path, path))
    assert out.split() == ["2", "None", "1.5"]
    rows = read_imu_csv(path)
    assert rows[0][3] == (18.0, 0.0, 45.0) and math.isclose(rows[1][0], 0.01)
