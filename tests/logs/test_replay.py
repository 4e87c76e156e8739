"""`sbmb replay`: with the recording's settings it reproduces the recorded commands bit for bit; with
other gains it answers what they would have commanded on the same sensor data."""

import json
import math

import pytest

from sbmb import cli
from sbmb.commands import run as run_command
from sbmb.commands.replay import split_settings
from sbmb.control.driver_model import driver_model
from sbmb.control.gain_design import gains_for
from sbmb.core.messages import ImuSample
from sbmb.errors import ConfigError
from sbmb.logs.reader import read_log
from sbmb.logs.replay import compare, replay
from sbmb.params import load_params
from sbmb.sim.hardware import thesis_model
from sbmb.sim.scenario import Scenario, simulate

COMMANDS = ("pwm", "voltage_v", "lean_deg", "wheel_speed_est_rad_s", "u_lean_v", "u_rate_v", "u_wheel_v")


def replay_cli(capsys, *argv):
    assert cli.main(["replay", *argv, "--json", "--no-plot"]) == 0
    return json.loads(capsys.readouterr().out)


@pytest.mark.parametrize("kind", ["csv", "mcap"])
def test_same_settings_reproduce_every_recorded_command_exactly(sim_logs, tmp_path, capsys, kind):
    s = replay_cli(capsys, getattr(sim_logs, kind), "--out", str(tmp_path))
    assert s["replayed_rows"] == s["recorded_rows"] == len(sim_logs.rows)
    for name in ("lean_deg", "voltage_v", "pwm", "wheel_speed_est_rad_s"):
        c = s["compare"][name]
        assert (c["rms_diff"] == 0.0 and c["max_abs_diff"] == 0.0
                and c["equal_rows"] == len(sim_logs.rows)), name
    replayed = read_log(str(tmp_path / "replay.csv"))
    assert [r["pwm"] for r in replayed.rows] == [r["pwm"] for r in sim_logs.rows]


@pytest.mark.parametrize("controller", ["pid", "lqr-encoder"])
def test_every_controller_is_reproduced(tmp_path, controller):
    # The thesis PID survives these 2 s only on the thesis's idealized hardware (behind the L293D it falls in
    # 0.8 s).
    params = thesis_model(load_params()) if controller == "pid" else load_params()
    gains = gains_for(params)
    path = str(tmp_path / "sim.mcap")
    r = simulate(params, Scenario(controller=controller, duration_s=2.0, push_at_s=0.5, push_torque_n_m=0.03),
                 logs=[path], gains=gains)
    from sbmb.control.controllers import make_controller
    from sbmb.fusion.registry import make_bike_estimator

    rows = replay(read_log(path), params, make_bike_estimator("kalman2", params),
                  make_controller(controller, params, gains), encoder=controller == "lqr-encoder")
    terms = ("u_p_v", "u_i_v", "u_d_v") if controller == "pid" else ("u_lean_v", "u_rate_v", "u_wheel_v")
    for name, c in compare(r.recorder.rows, rows, ("pwm", "voltage_v", "lean_deg") + terms).items():
        assert c["equal_rows"] == c["rows"] > 100, name


def test_a_fall_is_replayed_where_it_happened(fall_logs, tmp_path, capsys):
    s = replay_cli(capsys, fall_logs.csv, "--out", str(tmp_path))
    assert s["replayed_stop"] == s["recorded_stop"] and s["replayed_stop"].startswith("fell")
    assert s["replayed_rows"] == len(fall_logs.rows)


def test_another_lean_gain_changes_only_its_own_term(sim_logs, tmp_path, capsys):
    """The estimator and the wheel-speed estimate see the same data as recorded (the wheel got the recorded
    voltage), so doubling K_lean doubles the lean term and leaves the others as they were."""
    k_lean = gains_for(load_params())["lqr_fast_discrete"][0]
    s = replay_cli(capsys, sim_logs.mcap, "--out", str(tmp_path), "--set", "controller.k_lean=%r"
                   % (2 * k_lean))
    assert s["compare"]["lean_deg"]["rms_diff"] == 0.0
    assert s["compare"]["voltage_v"]["rms_diff"] > 0.1
    replayed = read_log(str(tmp_path / "replay.csv")).rows
    armed = [(a, b) for a, b in zip(sim_logs.rows, replayed) if a["state"] == "armed"]
    assert len(armed) > 200
    driver = driver_model(load_params())
    for a, b in armed:
        assert b["u_lean_v"] == pytest.approx(2 * a["u_lean_v"], rel=1e-5, abs=1e-9)
        assert b["u_rate_v"] == pytest.approx(a["u_rate_v"], rel=1e-5, abs=1e-9)
        assert b["u_wheel_v"] == pytest.approx(a["u_wheel_v"], rel=1e-5, abs=1e-9)
        u = b["u_lean_v"] + b["u_rate_v"] + b["u_wheel_v"]
        assert b["pwm"] == round(driver.command_v(u, b["wheel_speed_est_rad_s"]) * 255 / 6.0)
    # replay.csv records what made it; replaying it applies the same gain again
    assert read_log(str(tmp_path / "replay.csv")).metadata["controller_settings"] == {"k_lean": 2 * k_lean}
    replay_cli(capsys, str(tmp_path / "replay.csv"), "--out", str(tmp_path / "again"))
    again = read_log(str(tmp_path / "again" / "replay.csv")).rows
    assert [r["u_lean_v"] for r in again] == [r["u_lean_v"] for r in replayed]


def test_configuration_and_filter_settings_are_applied(sim_logs, tmp_path, capsys):
    s = replay_cli(capsys, sim_logs.csv, "--out", str(tmp_path), "--set", "controller.fast_lqr_q=[1e3, 1, 1]",
                   "--set", "filter.q_angle=1e-3", "--filter", "kalman2")
    assert s["compare"]["lean_deg"]["rms_diff"] > 1e-4  # another Kalman tuning
    assert s["compare"]["voltage_v"]["rms_diff"] > 0.05  # gains designed again for the new weights



def test_a_tighter_fall_limit_stops_the_replay_earlier(fall_logs, tmp_path, capsys):
    s = replay_cli(capsys, fall_logs.csv, "--out", str(tmp_path), "--set", "supervisor.capture_margin_deg=0")
    assert "outside the capture region" in s["replayed_stop"]
    first_fault = [[r["state"] for r in read_log(p).rows].index("fault")
                   for p in (fall_logs.csv, str(tmp_path / "replay.csv"))]
    assert first_fault[1] < first_fault[0]


def test_a_replay_plot_is_drawn(sim_logs, tmp_path, capsys):
    assert cli.main(["replay", sim_logs.csv, "--out", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert "pwm" in out and "RMS diff 0, max 0" in out and (tmp_path / "replay.png").stat().st_size > 20000


class Offset:
    """A calibration that removes a fixed gyro offset (the shape of sbmb.calibration.apply's)."""

    def apply(self, s):
        return ImuSample(s.t, (s.gyr[0] - 0.01, s.gyr[1], s.gyr[2]), s.acc, s.mag)


def test_a_run_with_a_calibration_replays_from_its_calibrated_values(tmp_path, capsys):
    from sbmb.logs.meta import run_metadata
    from sbmb.logs.sinks import open_log
    from sbmb.sim.board import SimBoard

    params = load_params()
    gains = gains_for(params)
    path = str(tmp_path / "run.csv")
    log = open_log(path, run_metadata("run", params, "lqr-fast", "kalman2", gains, board="sim"))
    try:
        board = SimBoard(params, lean_deg=2.0, hold_until_s=params.loop.calibration_s)
        board.scripted_arm_s = 0.0  # a test stand: armed as it lets go
        run_command.ride(board, params, run_command.make_bike_estimator("kalman2", params),
                         run_command.make_controller("lqr-fast", params, gains), [log], 2.0,
                         calibration=Offset(), gains=gains)
    finally:
        log.close()
    rows = read_log(path).rows
    assert rows[50]["gyr_x_rad_s"] == rows[50]["gyr_raw_x_rad_s"] - 0.01
    s = replay_cli(capsys, path, "--out", str(tmp_path / "r"))
    assert s["compare"]["pwm"]["equal_rows"] == s["compare"]["pwm"]["rows"] == len(rows)


@pytest.mark.parametrize("pair, message", [
    ("bike.m1_kg", "expected SECTION.KEY=VALUE"),
    ("bike.mass=3", "no key mass in [bike]"),
    ("wheel.k=3", "unknown section 'wheel'"),
    ("controller.k_lean=abc", "expected a number"),
    ("controller.k_lean=nan", "expected a finite number"),
])
def test_bad_settings_are_named(pair, message):
    with pytest.raises(ConfigError, match=message.replace("[", r"\[").replace("]", r"\]")):
        split_settings([pair])


def test_unknown_gain_and_bad_config_value_are_one_line_errors(sim_logs, tmp_path, capsys):
    assert cli.main(["replay", sim_logs.csv, "--out", str(tmp_path), "--set", "controller.kp=3"]) == 2
    assert "lqr-fast has no such gain (known: k_lean, k_rate, k_wheel" in capsys.readouterr().err
    assert cli.main(["replay", sim_logs.csv, "--out", str(tmp_path), "--set", "bike.m1_kg=-1"]) == 2
    assert "bike.m1_kg = -1.0 is not physical" in capsys.readouterr().err


def test_a_log_without_raw_imu_cannot_be_replayed(tmp_path, capsys):
    path = tmp_path / "old.csv"
    path.write_text("t_s,state,lean_deg,pwm,voltage_v\n0,armed,1,2,0.05\n")
    assert cli.main(["replay", str(path), "--controller", "lqr", "--filter", "kalman2"]) == 2
    assert "no raw IMU columns (gyr_raw_x_rad_s, ...)" in capsys.readouterr().err
    assert cli.main(["replay", str(path)]) == 2
    assert "the log does not record its controller; give --controller" in capsys.readouterr().err


def test_the_log_benchmark_reports_every_writer_and_an_exact_replay(capsys):
    assert cli.main(["bench", "log", "--duration", "1", "--json"]) == 0
    f = json.loads(capsys.readouterr().out)
    assert (len(f["writers"]) == 6
            and all(w["us_per_row"] or w["bytes_per_min"] for w in f["writers"].values()))
    for replayed in f["replay"].values():
        assert replayed["rows"] == f["rows"] and set(replayed["max_abs_diff"].values()) == {0.0}


def test_another_calibration_is_applied_to_the_raw_samples(sim_logs, tmp_path, capsys):
    import os

    import sbmb

    thesis = os.path.join(os.path.dirname(sbmb.__file__), "data", "thesis_calibration.json")
    s = replay_cli(capsys, sim_logs.mcap, "--out", str(tmp_path), "--calibration", thesis)
    # the thesis bike's accelerometer fit moves the lean
    assert s["compare"]["lean_deg"]["max_abs_diff"] > 0.1
    replayed = read_log(str(tmp_path / "replay.csv")).rows
    assert (replayed[10]["acc_z_m_s2"] is not None
            and replayed[10]["acc_z_m_s2"] != replayed[10]["acc_raw_z_m_s2"])


def test_replayed_rows_reach_the_live_page(sim_logs):
    """`sbmb replay --live`: the replayed rows go through the live view's feed to its WebSocket."""
    pytest.importorskip("sbmb.live.server", reason="the live view is not in this tree")
    connect = pytest.importorskip("websockets.sync.client").connect
    from sbmb.commands.replay import show_live
    from sbmb.control.controllers import make_controller
    from sbmb.fusion.registry import make_bike_estimator

    params = load_params()
    rows = replay(read_log(sim_logs.mcap), params, make_bike_estimator("kalman2", params),
                  make_controller("lqr-fast", params, gains_for(params)))
    got, info = [], []

    def page(server):
        from urllib.request import ProxyHandler, Request, build_opener

        asked = Request(server.url + "info", headers={"Authorization": "Bearer " + server.token})
        info.append(json.loads(build_opener(ProxyHandler({})).open(asked, timeout=5).read()))
        with connect(server.url.replace("http", "ws") + "ws?token=" + server.token, proxy=None) as ws:
            while not got or got[-1]["t_s"] < rows[-1]["t_s"]:
                got.append(json.loads(ws.recv(timeout=5)))

    show_live(rows, "127.0.0.1:0", params, {"controller": "lqr-fast"}, 0.0, page)
    assert info[0]["source"] == "replay" and info[0]["controller"] == "lqr-fast"
    assert info[0]["limits"]["pwm_max"] == 255
    by_time = {round(r["t_s"], 6): r for r in rows}  # the page's rows carry t_s to the microsecond
    assert len(got) > len(rows) / 5  # decimated to the feed's rate, every state change kept
    assert all(g["lean_deg"] == pytest.approx(by_time[round(g["t_s"], 6)]["lean_deg"], rel=1e-6) for g in got)
    assert {g["state"] for g in got} == {"calibrating", "armed"}


def test_a_nan_from_the_sensor_is_kept_in_the_csv_and_replayed_as_it_was(tmp_path, capsys):
    from sbmb.logs.meta import run_metadata
    from sbmb.imu_csv import read_imu_csv
    from sbmb.logs.sinks import ImuLog, close_all, open_log
    from sbmb.sim.board import SimBoard

    params = load_params()
    gains = gains_for(params)
    board = SimBoard(params, lean_deg=2.0, hold_until_s=params.loop.calibration_s)
    board.scripted_arm_s = 0.0  # a test stand: armed as it lets go
    read, count = board.imu.read, [0]

    def glitchy():
        count[0] += 1
        s = read()
        return (ImuSample(s.t, (float("nan"), s.gyr[1], s.gyr[2]), s.acc,
                          s.mag) if count[0] in (150, 151) else s)

    board.imu.read = glitchy
    path, imu = str(tmp_path / "run.csv"), str(tmp_path / "imu.csv")
    logs = [open_log(path, run_metadata("run", params, "lqr-fast", "kalman2", gains, board="sim")),
            ImuLog(imu)]
    try:
        run_command.ride(board, params, run_command.make_bike_estimator("kalman2", params),
                         run_command.make_controller("lqr-fast", params, gains), logs, 2.0, gains=gains)
    finally:
        close_all(logs)
    rows = read_log(path).rows
    assert math.isnan(rows[149]["gyr_raw_x_rad_s"]) and rows[149]["state"] == "fault"  # motor off, latched
    assert (rows[149]["fault_code"] == "imu_nonfinite" and rows[149]["pwm"] == 0
            and rows[148]["state"] == "armed")
    # after the fault the disarmed bike falls:
    read_rows = [r for r in rows if r["gyr_raw_x_rad_s"] is not None]
    assert len(read_rows) < len(rows) - 2  # its gyro saturates, a sensor fault, no sample in those rows
    # the IMU format has no NaN: those two samples are left out
    assert (len(read_imu_csv(imu)) == len([r for r in read_rows
                                           if not math.isnan(r["gyr_raw_x_rad_s"])]) == len(read_rows) - 2)
    assert cli.main(["plot", path]) == 0 and "wrote" in capsys.readouterr().out
    s = replay_cli(capsys, path, "--out", str(tmp_path / "r"))
    assert s["compare"]["pwm"]["equal_rows"] == len(rows) == s["replayed_rows"]


def test_a_recorded_configuration_comes_back_as_it_was_and_an_older_one_gets_the_new_defaults():
    from sbmb.params import params_from_dict

    params = load_params().replace(bike__m1_kg=0.7, supervisor__fall_lean_deg=20.0)
    assert params_from_dict(params.as_dict(), "log").as_dict() == params.as_dict()
    older = {k: v for k, v in params.as_dict().items() if k != "supervisor"}  # before a section existed
    assert params_from_dict(older, "log").supervisor.fall_lean_deg == load_params().supervisor.fall_lean_deg
    with pytest.raises(ConfigError, match="log: unknown section"):
        params_from_dict(dict(older, wheels={}), "log")


def test_a_fall_limit_under_the_arm_limit_is_refused_in_one_line(sim_logs, tmp_path, capsys):
    assert (cli.main(["replay", sim_logs.csv, "--out", str(tmp_path), "--set",
                      "supervisor.fall_lean_deg=2"]) == 2)
    err = capsys.readouterr().err
    assert "supervisor.arm_max_lean_deg = 3.0 must be below supervisor.fall_lean_deg = 2.0" in err
    assert len(err.strip().splitlines()) == 1
