"""Scripted rides through the real RC parser on the riding plant: each riding controller in closed loop,
the servo's limits, RC link loss while riding, the speed estimate against a bike that differs from the
model, the estimators in turns, scenario files."""

import math

import pytest

from sbmb.control.gain_design import gains_for
from sbmb.control.steer_servo import SteerServo
from sbmb.errors import ConfigError
from sbmb.params import load_params
from sbmb.sim.hardware import thesis_model
from sbmb.sim.rides import RESEND_S, builtin, load_scenario_file, simulate_ride


@pytest.fixture(scope="module")
def params():
    # The riding logic on the thesis model (3-state, idealized hardware); the shipped hardware in
    # test_behind_the_shipped_l293d_the_drive_believes_its_bridge.
    return thesis_model(load_params())


@pytest.fixture(scope="module")
def gains(params):
    return gains_for(params)


def ride(params, gains, name, speed, controller="riding-lqr", **kw):
    p = params.replace(ride__top_speed_m_s=speed)
    return simulate_ride(p, builtin(name, p, speed), controller=controller, gains=gains, **kw)


def after_release(result):
    return [r for r in result.recorder.rows if r["t_s"] >= 0.0]


@pytest.fixture(scope="module")
def figure8(params, gains):
    return {c: ride(params, gains, "figure8", 1.0, c) for c in ("riding-wheel", "riding-lqr")}


@pytest.mark.parametrize("controller", ["riding-wheel", "riding-lqr"])
def test_each_riding_controller_rides_the_figure8_leaning_into_its_turns(figure8, controller):
    result = figure8[controller]
    rows = after_release(result)
    assert result.metrics["stayed_up"] and result.stop_reason.startswith("duration reached")
    assert all(r["state"] == "armed" for r in rows)
    # two opposite full turns: the heading sweeps +360 deg, then back through -360 deg, ending near north
    headings = [r["heading_deg"] for r in rows]
    right_turn_end = headings.index(max(headings))
    assert max(headings) > 330.0 and min(headings[right_turn_end:]) < 30.0 and abs(headings[-1]) < 30.0
    for r in rows:
        if abs(r["true_steer_deg"]) > 15.0 and abs(r["true_speed_m_s"] - 1.0) < 0.02:
            assert r["true_lean_deg"] * r["true_steer_deg"] > 0  # leaning into the turn
            assert 5.0 < abs(r["true_lean_deg"]) < 15.0
    assert result.metrics["peak_wheel_speed_fraction"] < 0.1  # no lasting wheel torque in the turns


def test_the_standing_controller_falls_in_a_turn_it_cannot_lean_into(params, gains):
    """Held upright in a 0.6 m turn at 1 m/s, gravity and the turn ask the wheel for more than its stall
    torque."""
    result = ride(params, gains, "figure8", 1.0, "lqr-fast")
    assert not result.metrics["stayed_up"] and result.stop_reason.startswith("fell")


def test_the_servo_stays_within_its_range_and_rate_in_every_ride(params, gains, figure8):
    servo = SteerServo(params)
    rides = list(figure8.values()) + [ride(params, gains, "slalom", 2.0)]
    for result in rides:
        rows = result.recorder.rows
        steer = [math.radians(r["true_steer_deg"]) for r in rows]
        assert servo.min_rad - 1e-12 <= min(steer) and max(steer) <= servo.max_rad + 1e-12
        rates = [abs(b - a) / 0.01 for a, b in zip(steer, steer[1:])]
        assert max(rates) <= servo.max_rate_rad_s * (1 + 1e-9)
        assert max(abs(s) for s in steer) > math.radians(4.0)  # it did steer


@pytest.mark.parametrize("controller", ["riding-wheel", "riding-lqr"])
def test_rc_link_loss_while_riding_stops_the_drive_and_straightens_the_bars_but_keeps_balancing(params, gains,
                                                                                                controller):
    result = ride(params, gains, "link-loss", 1.0, controller)
    rows = after_release(result)
    silent_from = result.scenario.events[-1][0]
    lost_at = silent_from + 0.5  # the protocol's link timeout
    turning = [r for r in rows if silent_from - 0.5 < r["t_s"] < silent_from]
    assert (min(abs(r["true_steer_deg"]) for r in turning) > 10.0
            and min(r["true_speed_m_s"] for r in turning) > 0.9)
    before = [r for r in rows if r["t_s"] < lost_at - 0.02]
    after = [r for r in rows if r["t_s"] > lost_at + 0.02]
    assert before[-1]["steer_cmd_deg"] > 10.0 and before[-1]["speed_cmd_m_s"] == pytest.approx(1.0)
    # the rider's steer goes back to straight at the app's pace, then stays there
    straight_by = lost_at + before[-1]["steer_cmd_deg"] / params.ride.steer_rate_deg_s + 0.02
    assert [r["steer_cmd_deg"] for r in after] == sorted((r["steer_cmd_deg"] for r in after), reverse=True)
    assert all(r["steer_cmd_deg"] == 0.0 for r in after if r["t_s"] > straight_by)
    assert [r["speed_cmd_m_s"] for r in after] == sorted((r["speed_cmd_m_s"] for r in after), reverse=True)
    assert all(r["state"] == "armed" for r in rows)  # balancing all along
    assert result.metrics["stayed_up"]
    end = rows[-1]
    assert abs(end["true_speed_m_s"]) < 0.02 and end["drive_pwm"] == 0
    assert abs(end["true_steer_deg"]) < 0.5 and abs(end["true_lean_deg"]) < 0.5


def test_the_speed_estimate_needs_the_wheel_sensor_when_the_bike_is_not_the_model(params, gains):
    truth = params.replace(drive__rolling_resistance=0.08)  # a carpet: four times the model's
    model_only = ride(params, gains, "start-stop", 1.0, plant_params=truth)
    with_sensor = ride(params, gains, "start-stop", 1.0, plant_params=truth, speed_sensor_pulses=8)
    matched = ride(params, gains, "start-stop", 1.0)
    assert matched.metrics["speed_rms_error_m_s"] < 0.005
    assert model_only.metrics["speed_rms_error_m_s"] > 0.05
    assert with_sensor.metrics["speed_rms_error_m_s"] < 0.3 * model_only.metrics["speed_rms_error_m_s"]
    # with the sensor the speed loop closes: the bike cruises at the commanded speed on the carpet too
    cruise = [r["true_speed_m_s"] for r in with_sensor.recorder.rows if 5.0 < r["t_s"] < 8.0]
    assert sum(cruise) / len(cruise) == pytest.approx(1.0, abs=0.05)
    assert with_sensor.metrics["max_speed_m_s"] < 1.15
    assert model_only.metrics["max_speed_m_s"] < 0.9


def test_behind_the_shipped_l293d_the_drive_believes_its_bridge():
    """Shipped L293D and 2S battery, no wheel sensor: the speed estimate integrates what the bridge gives
    the drive (at light load the back-EMF rises to the pulse's voltage, not to duty x supply), and the
    drive asks the bridge for the current it wants: the bike rides at the commanded 1 m/s, the estimate
    within a few cm/s (believing an ideal bridge: 1.34 m/s top, 0.26 m/s RMS error)."""
    shipped = load_params()
    result = ride(shipped, gains_for(shipped), "start-stop", 1.0)
    assert result.metrics["stayed_up"]
    assert result.metrics["speed_rms_error_m_s"] < 0.05
    assert 0.9 < result.metrics["max_speed_m_s"] < 1.05


def test_the_gyro_sees_a_speed_estimate_the_bike_contradicts(params, gains):
    """The yaw-rate check (failsafe speed_implausible, a warning): silent on the model's bike and on a
    carpet with the wheel sensor. On a carpet without it the bike rolls at a third of the speed the drive
    model says, riding-lqr's gains are scheduled on the wrong speed and it falls: the warning comes
    first."""
    carpet = params.replace(drive__rolling_resistance=4 * params.drive.rolling_resistance)
    assert ride(params, gains, "figure8", 1.0).metrics["speed_implausible_s"] == 0.0
    with_sensor = ride(params, gains, "figure8", 1.0, plant_params=carpet, speed_sensor_pulses=8)
    assert with_sensor.metrics["speed_implausible_s"] == 0.0
    model_only = ride(params, gains, "figure8", 1.0, plant_params=carpet)
    assert model_only.metrics["speed_implausible_s"] > 0.1
    flagged = [r["t_s"] for r in after_release(model_only)
               if "speed_implausible" in (r["failsafe"] or "").split()]
    assert not model_only.metrics["stayed_up"]
    assert flagged and flagged[0] < model_only.metrics["ride_s"] - 0.1


def test_a_stalled_bike_is_seen_by_the_wheel_sensor_not_by_the_model(params, gains):
    truth = params.replace(drive__rolling_resistance=0.5)  # more than the drive can push: it never rolls
    model_only = ride(params, gains, "start-stop", 1.0, plant_params=truth)
    with_sensor = ride(params, gains, "start-stop", 1.0, plant_params=truth, speed_sensor_pulses=8)
    for result in (model_only, with_sensor):
        assert max(abs(r["true_speed_m_s"]) for r in result.recorder.rows) < 0.05  # creeps at most
    commanded = [r for r in with_sensor.recorder.rows if r["speed_cmd_m_s"] > 0.9]
    assert max(r["speed_m_s"] for r in commanded) < 0.15  # no pulse: the sensor's silence bounds it
    assert min(r["speed_m_s"] for r in model_only.recorder.rows if r["speed_cmd_m_s"] > 0.9) > 0.9


def test_the_bike_estimator_gets_the_speed_and_sees_through_the_turns(params, gains):
    bike = ride(params, gains, "figure8", 2.0, estimator="bike")
    generic = ride(params, gains, "figure8", 2.0, estimator="ahrs9")
    assert bike.metrics["stayed_up"] and generic.metrics["stayed_up"]
    assert bike.metrics["lean_rms_error_deg"] < 0.25 * generic.metrics["lean_rms_error_deg"]


def test_the_tour_turns_both_ways_stops_and_starts_into_a_turn(params, gains):
    """The scoring ride the weights were not tuned on: turns of both signs, a stop mid-ride, a restart."""
    result = ride(params, gains, "tour", 1.0)
    assert result.metrics["stayed_up"]
    rows = after_release(result)
    headings = [r["heading_deg"] for r in rows]
    assert max(headings) > 60.0 and min(headings) < -60.0  # a quarter turn one way, a half circle the other
    speeds = [r["true_speed_m_s"] for r in rows]
    assert max(speeds) > 0.9
    # the first stop
    stop = next(k for k in range(speeds.index(max(speeds)), len(speeds)) if speeds[k] < 0.02)
    assert max(speeds[stop:]) > 0.3
    restart = [r for r in rows[stop:] if r["true_speed_m_s"] > 0.05]
    assert max(abs(r["true_steer_deg"]) for r in restart) > 2.0  # the restart is into a turn


def test_a_scenario_file_holds_buttons_and_names_bad_lines(tmp_path):
    path = tmp_path / "ride.txt"
    path.write_text("# t   chars\n0.5 q\n1.0..1.2 F   # held\n2.0 S\n")
    scenario = load_scenario_file(str(path))
    assert scenario.events == [(0.5, b"q"), (1.0, b"F"), (1.0 + RESEND_S, b"F"), (1.0 + 2 * RESEND_S, b"F"),
                               (1.0 + 3 * RESEND_S, b"F"), (1.0 + 4 * RESEND_S, b"F"), (2.0, b"S")]
    assert scenario.duration_s == pytest.approx(5.0)
    for text, words in (("1.0\n", ":1: expected 'TIME CHARACTERS'"),
                        ("x F\n", ":1: expected a time in seconds"),
                        ("-1 F\n", "finite and >= 0"), ("2..1 F\n", r"ends \(1 s\) before it starts"),
                        ("# nothing\n", "no events")):
        path.write_text(text)
        with pytest.raises(ConfigError, match=words):
            load_scenario_file(str(path))


def test_a_scenario_file_rides_through_the_rc_parser(params, gains, tmp_path):
    path = tmp_path / "ride.txt"
    path.write_text("0.5 q\n1.0..6.0 F\n6.0..6.5 R\n6.5..8.0 F\n")
    result = simulate_ride(params, load_scenario_file(str(path)), gains=gains)
    rows = after_release(result)
    assert result.metrics["stayed_up"]
    assert max(r["steer_cmd_deg"] for r in rows) == pytest.approx(11.0)  # 11 R characters, 1 deg each
    assert max(r["true_speed_m_s"] for r in rows) > 0.9 and rows[-1]["heading_deg"] > 20.0


def test_unknown_builtin_names_the_known_ones(params):
    with pytest.raises(ConfigError, match="figure8, slalom, start-stop, link-loss"):
        builtin("loop-the-loop", params, 1.0)


def test_replay_reproduces_a_ride_with_its_recorded_speed(params, gains, tmp_path):
    from sbmb.control.controllers import make_controller
    from sbmb.fusion.registry import make_bike_estimator
    from sbmb.logs.reader import read_log
    from sbmb.logs.replay import compare, replay

    path = str(tmp_path / "ride.mcap")
    p = params.replace(ride__top_speed_m_s=1.5)
    recorded = simulate_ride(p, builtin("slalom", p, 1.5), gains=gains, csv_path=path)
    rows = replay(read_log(path), p, make_bike_estimator("bike", p), make_controller("riding-lqr", p, gains))
    assert max(abs(r["speed_m_s"]) for r in recorded.recorder.rows) > 1.4
    for name, c in compare(recorded.recorder.rows, rows,
                           ("lean_deg", "voltage_v", "pwm", "steer_deg")).items():
        if name == "steer_deg":  # the rider's steer comes back from the log in degrees: to rounding
            assert c["max_abs_diff"] < 1e-12 and c["rows"] > 1000
        else:
            assert c["equal_rows"] == c["rows"] > 1000, name


def test_a_script_that_ends_normally_ends_without_a_link_loss(figure8):
    """The app stays connected to the end: no rc_link_lost failsafe, no warning (link-loss has one)."""
    rows = figure8["riding-lqr"].recorder.rows
    assert not any("rc_link_lost" in (r["failsafe"] or "") for r in rows)
    assert rows[-1]["t_s"] > 15.0


def test_ride_help_names_the_ride_sections_top_speed(capsys):
    from sbmb import cli

    with pytest.raises(SystemExit):
        cli.main(["ride", "--help"])
    out = " ".join(capsys.readouterr().out.split())
    assert "[ride] top_speed_m_s" in out and "[drive] top_speed_m_s" not in out
