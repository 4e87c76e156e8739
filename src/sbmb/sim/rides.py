"""Scripted rides: the RC app's characters, at their times, through the real RC parser into the riding
plant on the simulated board; the summary metrics of `sbmb ride` and `sbmb bench ride`.

A ride scenario is a list of (time [s] from the release, bytes the app sends) and a duration. Files (one
event per line, `#` starts a comment):

    0.5        q      the characters at 0.5 s (once)
    1.0..6.0   F      a held button: the app resends it every 50 ms from 1.0 s up to 6.0 s

Built-in scenarios (`builtin(name, params, speed_m_s)`), all at the app's 100 % (q) = the ride speed:
figure8 (two opposite full circles), slalom (steering back and forth), start-stop (full speed, stop,
half speed, stop), link-loss (in a turn the app falls silent: after the link timeout the drive stops
and the bars straighten while the bike keeps balancing), tour (turns of half and full steer, a lane
change at half speed, a stop and a start into a turn: the ride riding-lqr's weights were not tuned on). Turns
are sized to a lateral acceleration of 0.2 g and at most 20 deg of steer (the model's valid range).
"""

import math

from sbmb.control.controllers import NEEDS_ENCODER, make_controller
from sbmb.control.gain_design import gains_for
from sbmb.control.plant_constants import PlantConstants
from sbmb.control.ride import RideControl
from sbmb.control.steer_servo import SteerServo
from sbmb.errors import ConfigError
from sbmb.fusion.registry import make_bike_estimator
from sbmb.hal.bluetooth import RcLink, RcProtocol
from sbmb.logs.meta import run_metadata
from sbmb.logs.sinks import Recorder, open_log
from sbmb.sim.board import SimBoard
from sbmb.sim.riding_plant import RidingPlant
from sbmb.sim.scenario import experiment, run_experiment

BUILTIN = ("figure8", "slalom", "start-stop", "link-loss", "tour")
RESEND_S = 0.05  # an RC app resends a held button every 50 ms
TURN_LATERAL_ACC_G = 0.2
TURN_MAX_STEER_DEG = 20.0
SETTLE_S = 3.0  # a file's ride lasts this long after its last event


class RideScenario:
    """events: sorted (t_s, bytes); t = 0 is the release after the calibration hold."""

    def __init__(self, name, events, duration_s, description=""):
        self.name = name
        self.events = sorted(events, key=lambda e: e[0])
        self.duration_s = duration_s
        self.description = description


class ScriptedPort:
    """The simulated Bluetooth module: releases the scenario's bytes once the virtual clock reaches their
    time (`read(n)` as a non-blocking pyserial port)."""

    def __init__(self, clock, events, offset_s=0.0):
        self.clock = clock
        self._events = [(int(round((t + offset_s) * 1e6)), data) for t, data in events]
        self._next = 0
        self._pending = b""

    def read(self, n):
        now = self.clock.now_us()
        while self._next < len(self._events) and self._events[self._next][0] <= now:
            self._pending += self._events[self._next][1]
            self._next += 1
        data, self._pending = self._pending[:n], self._pending[n:]
        return data


# --- scenarios ---------------------------------------------------------------------------------

class _Script:
    """Builds a timeline of app characters."""

    def __init__(self):
        self.t = 0.0
        self.events = []

    def send(self, chars):
        self.events.append((self.t, chars.encode()))

    def wait(self, seconds):
        self.t += seconds

    def hold(self, char, seconds=None, count=None):
        """The button held for `seconds`, or for `count` resends."""
        n = count if count is not None else int(round(seconds / RESEND_S))
        for _ in range(n):
            self.send(char)
            self.t += RESEND_S


def turn_servo_steps(params, speed_m_s, step_deg=1.0):
    """RC steering characters (step_deg of servo each) for a turn at 0.2 g, at most 20 deg of steer."""
    gm, servo = params.geometry, SteerServo(params)
    v = max(abs(speed_m_s), 1e-3)
    tan_steer = (gm.wheelbase_m * TURN_LATERAL_ACC_G * params.bike.g_m_s2
                 / (v * v * math.cos(gm.steer_axis_tilt_rad)))
    steer_deg = min(math.degrees(math.atan(tan_steer)), TURN_MAX_STEER_DEG)
    return max(1, int(round(steer_deg / servo.linkage_ratio / step_deg)))


def turn_yaw_rate_rad_s(params, speed_m_s, steer_rad):
    """Yaw rate [rad/s] of the steady turn at this steer: v tan(steer) cos(lambda) / (w cos(lean)), with the
    lean that balances it, sin(lean) = v^2 tan(steer) cos(lambda) / (g w)."""
    gm = params.geometry
    curvature = math.tan(steer_rad) * math.cos(gm.steer_axis_tilt_rad) / gm.wheelbase_m
    sin_lean = min(0.99, speed_m_s ** 2 * curvature / params.bike.g_m_s2)
    return speed_m_s * curvature / math.sqrt(1.0 - sin_lean ** 2)


def builtin(name, params, speed_m_s):
    """One of BUILTIN at the ride speed (the app's 100 %)."""
    if name not in BUILTIN:
        raise ConfigError("unknown ride scenario %r (built in: %s; or a scenario file)"
                          % (name, ", ".join(BUILTIN)))
    servo = SteerServo(params)
    n = turn_servo_steps(params, speed_m_s)
    v = abs(speed_m_s)
    yaw_rate = turn_yaw_rate_rad_s(params, v, servo.steer_rad(servo.centre_deg + n))
    accelerate_s = abs(speed_m_s) / params.ride.accel_m_s2 + 2.0
    s = _Script()
    s.wait(0.5)
    s.send("q")
    s.wait(0.5)
    s.hold("F", accelerate_s)
    if name == "figure8":
        # a full turn each way; the app's steering ramps (n characters) count half
        circle_s = 2.0 * math.pi / yaw_rate - n * RESEND_S
        description = "two opposite circles of %.2f m radius (%d deg of servo)" % (v / yaw_rate, n)
        s.hold("I", count=n)
        s.hold("F", max(0.0, circle_s))
        s.hold("G", count=2 * n)
        s.hold("F", max(0.0, circle_s))
        s.hold("I", count=n)
        s.hold("F", 1.0)
        s.hold("S", abs(speed_m_s) / params.ride.accel_m_s2 + 2.0)
    elif name == "slalom":
        description = "5 weaves of +-%d deg of servo" % n
        for _ in range(5):
            s.hold("I", count=n)
            s.hold("G", count=2 * n)
            s.hold("I", count=n)
        s.hold("F", 1.0)
        s.hold("S", abs(speed_m_s) / params.ride.accel_m_s2 + 2.0)
    elif name == "start-stop":
        description = "full speed, stop, half speed, stop"
        stop_s = abs(speed_m_s) / params.ride.accel_m_s2 + 2.0
        s.hold("F", 3.0)
        s.hold("S", stop_s)
        s.send("5")
        s.hold("F", accelerate_s)
        s.hold("S", stop_s)
    elif name == "tour":
        # what the tuning (figure8) never saw: half-steer turns, a half circle, a lane change at half
        # speed, a stop in the middle and a start into a turn
        half = max(1, n // 2)
        half_yaw_rate = turn_yaw_rate_rad_s(params, v, servo.steer_rad(servo.centre_deg + half))
        stop_s = abs(speed_m_s) / params.ride.accel_m_s2 + 1.0
        description = ("a quarter turn left at %d deg, half a circle right at %d deg, a lane change at half "
                       "speed, a stop and a start into a turn" % (half, n))
        s.hold("G", count=half)
        s.hold("F", max(0.0, 0.5 * math.pi / half_yaw_rate - half * RESEND_S))
        s.hold("I", count=half)
        s.hold("F", 1.0)
        s.hold("I", count=n)
        s.hold("F", max(0.0, math.pi / yaw_rate - n * RESEND_S))
        s.hold("G", count=n)
        s.send("5")
        s.hold("F", 2.0)
        s.hold("G", count=n)
        s.hold("I", count=2 * n)
        s.hold("G", count=n)
        s.send("q")
        s.hold("F", 2.0)
        s.hold("S", stop_s)
        s.hold("F", 0.5)
        s.hold("I", count=half)
        s.hold("F", 2.0)
        s.hold("G", count=half)
        s.hold("F", 1.0)
        s.hold("S", abs(speed_m_s) / params.ride.accel_m_s2 + 2.0)
    else:
        description = "silent from the middle of a %d deg turn on" % n
        s.hold("I", count=n)
        s.hold("F", 2.0)
        s.wait(abs(speed_m_s) / params.ride.accel_m_s2 + 4.0)
        return RideScenario(name, s.events, s.t + 1.0, description)
    s.hold("S", 1.0)  # the app connected to the end, nothing pressed: no link loss when the script ends
    return RideScenario(name, s.events, s.t, description)


def load_scenario_file(path):
    """A scenario from a file (format in the module docstring); ConfigError names the line."""
    try:
        with open(path) as f:
            lines = f.read().splitlines()
    except OSError as exc:
        raise ConfigError("%s: cannot read the ride scenario (%s)" % (path, exc.strerror or exc))
    events = []
    for number, line in enumerate(lines, 1):
        text = line.split("#", 1)[0].strip()
        if not text:
            continue
        where = "%s:%d" % (path, number)
        parts = text.split()
        if len(parts) != 2:
            raise ConfigError("%s: expected 'TIME CHARACTERS' or 'START..END CHARACTERS', got %r"
                              % (where, text))
        when, chars = parts
        if not all(32 < ord(ch) < 127 for ch in chars):
            raise ConfigError("%s: characters must be printable ASCII, got %r" % (where, chars))
        times = [_time(t, where) for t in when.split("..")] if when.count("..") <= 1 else None
        if times is None:
            raise ConfigError("%s: expected a time or START..END, got %r" % (where, when))
        if len(times) == 1:
            events.append((times[0], chars.encode()))
            continue
        start, end = times
        if end < start:
            raise ConfigError("%s: the hold ends (%g s) before it starts (%g s)" % (where, end, start))
        for i in range(int(math.floor((end - start) / RESEND_S + 1e-9)) + 1):
            events.append((start + i * RESEND_S, chars.encode()))
    if not events:
        raise ConfigError("%s: no events (lines of 'TIME CHARACTERS')" % path)
    return RideScenario(path, events, max(t for t, _ in events) + SETTLE_S, "scenario file")


def _time(text, where):
    try:
        value = float(text)
    except ValueError:
        raise ConfigError("%s: expected a time in seconds, got %r" % (where, text)) from None
    if not (math.isfinite(value) and value >= 0.0):
        raise ConfigError("%s: a time must be finite and >= 0 s, got %r" % (where, text))
    return value


# --- the ride ----------------------------------------------------------------------------------

class RideResult:
    def __init__(self, scenario, recorder, loop_stats, stop_reason, metrics):
        self.scenario = scenario
        self.recorder = recorder
        self.loop_stats = loop_stats
        self.stop_reason = stop_reason
        self.metrics = metrics


def simulate_ride(params, scenario, controller="riding-lqr", estimator="bike", gains=None, plant_params=None,
                  seed=0, csv_path=None, speed_sensor_pulses=0, ideal_sensors=False):
    """Rides one scenario; writes the telemetry log (sbmb.core.telemetry; .csv or .mcap) to csv_path
    when given. The controller, estimator and the rider's drive/steer mapping come from `params` (what
    the user believes); the simulated bike from `plant_params` (default: the same)."""
    truth = plant_params or params
    gains = gains if gains is not None else gains_for(params)
    cal_s = params.loop.calibration_s
    plant = RidingPlant(truth, truth.sim.ride_physics_rate_hz)
    board = SimBoard(truth, seed=seed, ideal_sensors=ideal_sensors, encoder=controller in NEEDS_ENCODER,
                     hold_until_s=cal_s, plant=plant, speed_sensor_pulses=speed_sensor_pulses)
    servo = params.steer_servo
    board.commands = RcLink(ScriptedPort(board.clock, scenario.events, cal_s), board.clock,
                            RcProtocol(servo.min_angle_deg, servo.max_angle_deg, servo.centre_angle_deg))
    recorder = Recorder()
    sinks = [recorder]
    if csv_path:
        sinks.append(open_log(csv_path,
                              run_metadata("ride", params, controller, estimator, gains, board="sim"),
                              flush_every=50))
    v_max, pwm_max = params.actuator.supply_voltage_v, params.actuator.pwm_max
    runner = experiment(params, board, make_controller(controller, params, gains),
                        make_bike_estimator(estimator, params),
                        gains, sinks, ride=RideControl(board, params, v_max, pwm_max),
                        ideal_sensors=ideal_sensors)
    stats = run_experiment(runner, scenario.duration_s, sinks)
    supervisor = runner.supervisor
    metrics = ride_metrics(truth, recorder, supervisor.reason, params.supervisor.fall_lean_deg)
    return RideResult(scenario, recorder, stats, supervisor.reason, metrics)


def wheel_speed_limit_rad_s(params):
    """The reaction wheel's no-load speed at full voltage: there the motor has no torque left."""
    c = PlantConstants(params)
    return c.voltage_max_v / c.k_e_v_s


def ride_metrics(truth_params, recorder, reason, fall_lean_deg):
    """The summary of `sbmb ride` (JSON keys in docs/riding.md) over the samples after the release. Stayed
    up: the ride ran its duration (no fault cut the motor) and the true lean stayed within the fall limit."""
    rows = [r for r in recorder.rows if r["t_s"] >= 0.0]
    lean = [r["true_lean_deg"] for r in rows]
    limit = wheel_speed_limit_rad_s(truth_params)
    volts = [r["voltage_v"] for r in rows]
    distance = 0.0
    for a, b in zip(rows, rows[1:]):
        distance += math.hypot(b["x_m"] - a["x_m"], b["y_m"] - a["y_m"])
    armed = [r for r in rows if r["state"] == "armed"]
    peak_wheel = max((abs(r["true_wheel_speed_rad_s"]) for r in rows), default=0.0)
    max_lean = max((abs(x) for x in lean), default=0.0)
    servo = truth_params.steer_servo
    rating = servo.stall_torque_n_m / servo.linkage_ratio  # the servo's stall torque at the steer axis
    max_torque = max((abs(r["steer_torque_n_m"]) for r in rows), default=0.0)
    return {
        "stayed_up": bool(rows) and reason.startswith("duration reached") and max_lean < fall_lean_deg,
        "max_abs_lean_deg": max_lean,
        "max_abs_wheel_speed_rad_s": peak_wheel,
        "wheel_speed_limit_rad_s": limit,
        "rms_wheel_voltage_v": _rms(volts),
        "distance_m": distance,
        "stop_reason": reason,
        "peak_wheel_speed_fraction": peak_wheel / limit,
        "max_abs_steer_deg": max((abs(r["true_steer_deg"]) for r in rows), default=0.0),
        "max_speed_m_s": max((abs(r["true_speed_m_s"]) for r in rows), default=0.0),
        "speed_rms_error_m_s": _rms([r["speed_m_s"] - r["true_speed_m_s"] for r in armed]),
        "lean_rms_error_deg": _rms([r["lean_deg"] - r["true_lean_deg"] for r in armed]),
        "ride_s": rows[-1]["t_s"] if rows else 0.0,
        "speed_implausible_s": _failsafe_s(rows, "speed_implausible"),
        "max_steer_torque_n_m": max_torque,
        "steer_servo_stall_torque_n_m": rating,
        "steer_torque_fraction": max_torque / rating,
    }


def _failsafe_s(rows, name):
    """Seconds of the rows (one per loop period) with this failsafe on."""
    on = [b["t_s"] - a["t_s"] for a, b in zip(rows, rows[1:]) if name in (a["failsafe"] or "").split()]
    return sum(on)


def _rms(values):
    return math.sqrt(sum(v * v for v in values) / len(values)) if values else 0.0
