"""`sbmb fuse`: CSV and .mat input, output columns, --set/--list, clear errors, --plot."""

import csv
import math

import numpy as np
import pytest

from fusion_data import dataset
from sbmb.cli import main
from sbmb.commands import fuse


def write_log(path, data, n=None, speed=True):
    n = len(data["t"]) if n is None else n
    with open(path, "w") as f:
        f.write("t,gyr_x,gyr_y,gyr_z,acc_x,acc_y,acc_z,mag_x,mag_y,mag_z" + (",speed" if speed else "")
                + "\n")
        for k in range(n):
            values = [data["t"][k], *data["gyr"][k], *data["acc"][k], *data["mag"][k]]
            if speed:
                values.append(data["speed"][k])
            f.write(",".join("%.9f" % v for v in values) + "\n")


@pytest.fixture(scope="module")
def ride():
    return dataset("bike", 100.0, duration_s=20.0)


def read_rows(path):
    with open(path) as f:
        return list(csv.DictReader(f))


def test_fuse_csv_writes_the_output_columns_and_tracks_roll(tmp_path, ride, capsys):
    log, out = tmp_path / "ride.csv", tmp_path / "out.csv"
    write_log(log, ride)
    assert main(["fuse", str(log), "--filter", "bike", "--set", "imu_height=0.07", "--out", str(out)]) == 0
    rows = read_rows(out)
    assert list(rows[0].keys()) == ["t", "qw", "qx", "qy", "qz", "roll", "pitch", "yaw"]
    assert len(rows) == len(ride["t"])
    roll = np.array([float(r["roll"]) for r in rows])
    true_roll = np.degrees(np.arctan2(2 * (ride["quat"][:, 0] * ride["quat"][:, 1]
                                           + ride["quat"][:, 2] * ride["quat"][:, 3]),
                                      1 - 2 * (ride["quat"][:, 1] ** 2 + ride["quat"][:, 2] ** 2)))
    assert np.sqrt(np.mean((roll[200:] - true_roll[200:]) ** 2)) < 1.6  # measured 1.38; ahrs9 2.9


def test_speed_column_matters_for_the_bike_filter(tmp_path, ride):
    with_speed, without = tmp_path / "a.csv", tmp_path / "b.csv"
    write_log(with_speed, ride)
    write_log(without, ride, speed=False)
    a = fuse.fuse(fuse.load_input(str(with_speed)), "bike", {})
    b = fuse.fuse(fuse.load_input(str(without)), "bike", {})
    assert any(abs(x[5] - y[5]) > 1.0 for x, y in zip(a, b))


def test_list_names_every_estimator(capsys):
    assert main(["fuse", "--list"]) == 0
    text = capsys.readouterr().out
    for name in ("accel", "gyro", "compass", "complementary", "qcomplementary", "kalman2", "ahrs6", "ahrs9",
                 "bike", "inertial6", "inertial9"):
        assert "\n%s — " % name in "\n" + text
    assert "imu_height" in text


@pytest.mark.parametrize("content,expected", [
    ("t,gyr_x,gyr_y,gyr_z,acc_x,acc_y\n0,0,0,0,0,0\n", "missing column(s) acc_z"),
    ("t,gyr_x,gyr_y,gyr_z,acc_x,acc_y,acc_z\n0,0,0,0,0,0,-9.8\n0.01,0,zero,0,0,0,-9.8\n",
     "row 3, column gyr_y: expected a number, got 'zero'"),
    ("t,gyr_x,gyr_y,gyr_z,acc_x,acc_y,acc_z\n0,0,0,0,0,0,-9.8\n0,0,0,0,0,0,-9.8\n", "row 3, column t"),
    ("", "empty file"),
])
def test_bad_csv_names_file_row_and_column(tmp_path, capsys, content, expected):
    log = tmp_path / "bad.csv"
    log.write_text(content)
    assert main(["fuse", str(log)]) == 2
    err = capsys.readouterr().err
    assert "bad.csv" in err and expected in err


def test_bad_set_and_filter_are_clear(tmp_path, ride, capsys):
    log = tmp_path / "ride.csv"
    write_log(log, ride, n=10)
    assert main(["fuse", str(log), "--set", "imu_heigth=0.1", "--filter", "bike"]) == 2
    assert "imu_heigth" in capsys.readouterr().err
    assert main(["fuse", str(log), "--set", "imu_height=tall", "--filter", "bike"]) == 2
    assert "expected a number" in capsys.readouterr().err
    assert main(["fuse", str(log), "--filter", "madgwick"]) == 2
    assert "unknown estimator 'madgwick'" in capsys.readouterr().err


def test_mat_input_and_missing_field(tmp_path, ride):
    import scipy.io
    good, bad = tmp_path / "trial.mat", tmp_path / "bad.mat"
    scipy.io.savemat(good, {"imu_gyr": ride["gyr"][:300], "imu_acc": ride["acc"][:300],
                            "imu_mag": ride["mag"][:300], "sampling_rate": np.array([[100.0]])})
    scipy.io.savemat(bad, {"imu_gyr": ride["gyr"][:300]})
    samples = fuse.load_input(str(good))
    assert len(samples) == 300 and abs(samples[1][0] - 0.01) < 1e-12 and samples[0][3] is not None
    rows = fuse.fuse(samples, "ahrs9", {})
    assert all(math.isfinite(v) for r in rows for v in r)
    from sbmb.errors import UserError
    with pytest.raises(UserError, match="bad.mat: missing field imu_acc"):
        fuse.load_input(str(bad))


def test_plot_writes_a_png(tmp_path, ride):
    log, png = tmp_path / "ride.csv", tmp_path / "roll.png"
    write_log(log, ride, n=300)
    assert main(["fuse", str(log), "--out", str(tmp_path / "o.csv"), "--plot", str(png)]) == 0
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_plot_shows_the_chosen_filter_and_unwrapped_roll(tmp_path):
    """A full barrel roll (roll through +-180 deg): the plotted roll is continuous, not a band between
    the edges; the --filter estimator (with its --set settings) is the first, bold line."""
    n, rate = 600, 100.0
    t = [k / rate for k in range(n)]
    roll_rate = 2 * math.pi / 4.0  # one turn in 4 s
    samples = []
    for k in range(n):
        roll = roll_rate * t[k]
        acc = (0.0, -9.81 * math.sin(roll), -9.81 * math.cos(roll))
        samples.append((t[k], (roll_rate, 0.0, 0.0), acc, None, None))
    series = fuse.roll_series(samples, "qcomplementary", {"tau_acc": 2.0})
    assert series[0][0] == "qcomplementary (--filter)"
    assert ([s[0] for s in series[1:]] == ["accelerometer", "gyroscope", "complementary", "Kalman 2D",
                                           "AHRS 3D"])
    label, times, roll = series[0]
    assert np.max(np.abs(np.diff(roll))) < 10.0  # no +-360 deg jumps
    assert roll[-1] - roll[0] > 360.0  # it shows the full turn and more
    wrapped = np.array([r[5] for r in fuse.fuse(samples, "qcomplementary", {"tau_acc": 2.0})])
    assert np.max(np.abs(np.diff(wrapped))) > 300.0  # what the output CSV holds: wrapped angles
    png = tmp_path / "roll.png"
    fuse.plot_roll(series, str(png), "barrel roll")
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
