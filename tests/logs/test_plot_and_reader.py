"""`sbmb plot` on simulated and real-shaped logs, and the one-line errors for files that are not logs."""

import pytest

from sbmb import cli
from sbmb.core.telemetry import CsvLog
from sbmb.imu_csv import read_imu_csv
from sbmb.logs.reader import read_log
from sbmb.params import load_params


def image_is_drawn(path):
    import matplotlib.image

    pixels = matplotlib.image.imread(path)
    colours = {tuple(p) for p in pixels.reshape(-1, pixels.shape[-1])[::37]}
    return pixels.shape[0] > 500 and len(colours) > 20  # lines in several colours, not a blank canvas


@pytest.mark.parametrize("kind", ["csv", "mcap"])
def test_plot_draws_a_log_of_either_format(sim_logs, tmp_path, capsys, kind):
    out = tmp_path / ("run-%s.png" % kind)
    assert cli.main(["plot", getattr(sim_logs, kind), "--out", str(out)]) == 0
    assert "wrote %s" % out in capsys.readouterr().out and image_is_drawn(out)


def test_plot_marks_the_fall_on_every_panel(fall_logs, tmp_path, monkeypatch):
    import matplotlib.axes

    lines = []
    real = matplotlib.axes.Axes.axvline
    monkeypatch.setattr(matplotlib.axes.Axes, "axvline",
                        lambda self, x=0, *a, **kw: lines.append((x, kw.get("color")))
                        or real(self, x, *a, **kw))
    assert cli.main(["plot", fall_logs.csv, "--out", str(tmp_path / "fall.png")]) == 0
    fall_t = next(r["t_s"] for r in fall_logs.rows if r["fault"])
    marks = [x for x, colour in lines if colour == "tab:red" and x != pytest.approx(1.0)]  # not the push
    # lean, outputs, wheel, loop timing (time passes in sim)
    assert marks == pytest.approx([fall_t] * 4, abs=1e-5)


def test_a_log_with_only_the_old_columns_still_plots(tmp_path):
    """A run.csv from before the blackbox rows (8 columns) still draws, with default settings."""
    path = str(tmp_path / "old.csv")
    log = CsvLog(path, ("t_s", "state", "lean_deg", "lean_rate_deg_s", "target_deg", "wheel_speed_est_rad_s",
                        "pwm", "voltage_v"))
    for i in range(200):
        log.write({"t_s": i * 0.01, "state": "armed", "lean_deg": 1.0, "lean_rate_deg_s": 0.0,
                   "target_deg": 0.0, "wheel_speed_est_rad_s": 0.1 * i, "pwm": 10, "voltage_v": 10 * 6 / 255})
    log.close()
    assert cli.main(["plot", path]) == 0 and image_is_drawn(tmp_path / "old.png")


@pytest.mark.parametrize("content, message", [
    (b"", "empty file"),
    (b"t,gyr_x,gyr_y,gyr_z,acc_x,acc_y,acc_z\n0,0,0,0,0,0,-9.8\n",
     "line 1 has no t_s column (an IMU log: sbmb fuse reads it)"),
    (b"\x89PNG\r\n\x1a\n\x00\x00\xff\xfe", "byte 0 is not UTF-8: neither a CSV nor an MCAP file"),
    (b"t_s,lean_deg,pwm\n0,1.5,3\n0.01,abc,3\n", "line 3, column lean_deg: 'abc' is not a number"),
    (b"t_s,lean_deg,pwm\n0,1.5,3.5\n", "line 2, column pwm: '3.5' is not a whole number"),
    (b"t_s,lean_deg\n0,1.5,7\n", "line 2: 3 cells, the header has 2"),
    (b"t_s,lean_deg\n", "the log has no rows"),
    (b"\x89MCAP0\r\n\x01\x02", "not a readable MCAP log"),
])
def test_a_file_that_is_not_a_log_is_one_line_naming_it(tmp_path, capsys, content, message):
    path = tmp_path / "bad.csv"
    path.write_bytes(content)
    assert cli.main(["plot", str(path)]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("sbmb plot: error: %s" % path) and message in err and "\n" not in err


def test_a_missing_file_is_named(tmp_path, capsys):
    assert cli.main(["plot", str(tmp_path / "none.csv")]) == 2
    assert "none.csv: cannot open the log (No such file or directory)" in capsys.readouterr().err


def test_the_raw_imu_log_is_what_the_loop_read(sim_logs):
    samples = read_imu_csv(sim_logs.imu)
    assert len(samples) == len(sim_logs.rows)
    for (t, gyr, acc, mag, speed), row in zip(samples, sim_logs.rows):
        assert t == pytest.approx(row["t_s"], abs=1e-6)
        assert (gyr == pytest.approx((row["gyr_raw_x_rad_s"], row["gyr_raw_y_rad_s"], row["gyr_raw_z_rad_s"]),
                                     rel=1e-8))
        assert (acc == pytest.approx((row["acc_raw_x_m_s2"], row["acc_raw_y_m_s2"], row["acc_raw_z_m_s2"]),
                                     rel=1e-8))
        assert (mag is None) == (row["mag_raw_x_ut"] is None) and speed is None


def test_sbmb_fuse_and_calibrate_read_the_raw_imu_log(sim_logs, tmp_path, capsys):
    out = tmp_path / "attitude.csv"
    assert cli.main(["fuse", sim_logs.imu, "--filter", "kalman2", "--out", str(out)]) == 0
    fused = out.read_text().splitlines()
    assert len(fused) == 1 + len(sim_logs.rows)
    roll_at_end = float(fused[-1].split(",")[5])
    assert roll_at_end == pytest.approx(sim_logs.rows[-1]["true_lean_deg"], abs=0.3)
    capsys.readouterr()
    # the log is read: the bike balanced after 1 s held still, so the 5 s gyro measurement sees it move
    assert cli.main(["calibrate", "gyro", "--from", sim_logs.imu, "--out", str(tmp_path / "cal.json")]) == 2
    assert "the sensor moved while the gyro bias was measured: it turned" in capsys.readouterr().err


def test_mcap_and_csv_read_to_the_same_rows(sim_logs):
    a, b = read_log(sim_logs.csv), read_log(sim_logs.mcap)
    assert a.columns == b.columns and a.metadata == b.metadata and len(a.rows) == len(b.rows)
    assert b.rows == [{k: r[k] for k in b.columns} for r in sim_logs.rows]


def test_riding_and_timing_panels_appear_only_when_the_log_has_them(sim_logs, tmp_path):
    import matplotlib.image

    from sbmb.params import load_params
    from sbmb.plots import plot_log

    log = read_log(sim_logs.csv)
    for row in log.rows:  # as a clock on which no step takes time would fill them
        row.update(step_us=0, lateness_us=0)
    plot_log(log, str(tmp_path / "standing.png"), load_params())
    for i, row in enumerate(log.rows):  # as a ride on a real clock would fill them
        row.update(steer_deg=0.01 * i, speed_m_s=1.0, lateness_us=120)
    plot_log(log, str(tmp_path / "riding.png"), load_params())
    heights = [matplotlib.image.imread(tmp_path / n).shape[0] for n in ("standing.png", "riding.png")]
    assert heights[1] / heights[0] == pytest.approx(5 / 3, rel=0.01)


def test_the_plot_scales_the_wheel_speed_names_every_trace_and_labels_modelled_timing(sim_logs):
    """A standing run's wheel speed is far below the no-load limit: scaled to the data, the limit named
    off scale; the output panel's legend names PWM and voltage; the sim's loop timing is modelled."""
    from sbmb.control.plant_constants import PlantConstants
    from sbmb.plots import log_figure

    params = load_params()
    log = read_log(sim_logs.csv)
    fig = log_figure(log, params)
    axes = [a for a in fig.axes if a.get_legend() is not None]
    legends = [[t.get_text() for t in a.get_legend().get_texts()] for a in axes]
    assert ["PWM", "voltage (right axis)"] in legends
    wheel = next(a for a in fig.axes if a.get_ylabel() == "wheel speed [rad/s]")
    names = ("true_wheel_speed_rad_s", "wheel_speed_est_rad_s")
    peak = max(abs(v) for name in names for v in log.column(name))
    limit = PlantConstants(params).no_load_speed_rad_s
    assert peak < 0.5 * limit and wheel.get_ylim()[1] == pytest.approx(1.2 * peak)
    assert any("off this scale" in t.get_text() for t in wheel.texts)
    timing = next(a for a in fig.axes if a.get_ylabel().startswith("loop [us]"))
    assert timing.get_ylabel() == "loop [us], modelled"
    assert "step duration (modelled)" in [t.get_text() for t in timing.get_legend().get_texts()]
