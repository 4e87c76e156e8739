"""One simulated run: the bike held still for calibration, released at t = 0 from a lean, pushed once.

`simulate(params, scenario)` builds the sim board, estimator, controller and supervisor, runs the
fixed-rate loop on the virtual clock and returns a `SimResult` with the time series and the summary
metrics. Times are counted from the release (the calibration hold is at negative times).
"""

import math

from sbmb.assembly import FIRST_FAULT, assemble
from sbmb.control.controllers import NEEDS_ENCODER, make_controller
from sbmb.control.gain_design import gains_for
from sbmb.core.arming import ARM, SIM_TEST_STAND, Request
from sbmb.fusion.registry import make_bike_estimator
from sbmb.logs.meta import run_metadata
from sbmb.logs.sinks import ImuLog, Recorder, close_all, open_log
from sbmb.sim.board import SimBoard
from sbmb.sim.emulated_imu import use_emulated_imu

SETTLE_BAND_DEG = 0.5
# Two thirds of what the shipped bike (L293D, battery, timing) survives 3 s after recovering from 3 deg: its
# push margin, 0.075 N m (sbmb bench robust --tune).
DEFAULT_PUSH_N_M = 0.05
DEFAULT_PUSH_AT_S = 3.0  # after the release [s]


class Scenario:
    """What to simulate. Push: torque [N m] on the frame (positive increases the lean).
    imu: "model" (the error model's samples) or "emulated" (the real driver over the emulated chip)."""

    def __init__(self, controller="lqr-fast", estimator="kalman2", lean_deg=3.0, duration_s=20.0, seed=0,
                 push_at_s=DEFAULT_PUSH_AT_S, push_torque_n_m=DEFAULT_PUSH_N_M, push_duration_s=0.05,
                 ideal_sensors=False, estimator_settings=None, imu="model"):
        self.controller = controller
        self.estimator = estimator
        self.estimator_settings = estimator_settings or {}
        self.lean_deg = lean_deg
        self.duration_s = duration_s
        self.seed = seed
        self.push_at_s = push_at_s
        self.push_torque_n_m = push_torque_n_m
        self.push_duration_s = push_duration_s
        self.ideal_sensors = ideal_sensors
        self.imu = imu


class SimResult:
    def __init__(self, scenario, recorder, loop_stats, stop_reason, gains, params, fault="", hardware=None):
        self.scenario = scenario
        self.params = params  # the configuration the controller used
        self.recorder = recorder
        self.loop_stats = loop_stats
        self.stop_reason = stop_reason
        self.gains = gains
        self.fault = fault
        self.metrics = _metrics(scenario, recorder, loop_stats, stop_reason, fault)
        if hardware is not None:
            self.metrics["hardware"] = hardware  # sim.board.SimBoard.hardware_report


def simulate(params, scenario, csv_path=None, gains=None, plant_params=None, logs=(), imu_log=None):
    """Runs one scenario; writes the telemetry CSV to csv_path when given, and a log to each path in
    `logs` (.csv or .mcap, sbmb.logs.sinks.open_log), the raw IMU to `imu_log`. The controller and
    the estimator are made from `params` (what the user believes); the simulated bike from
    `plant_params` (the truth; default: the same configuration)."""
    gains = gains if gains is not None else gains_for(params)
    cal_s = params.loop.calibration_s
    board = SimBoard(plant_params or params, seed=scenario.seed, lean_deg=scenario.lean_deg,
                     ideal_sensors=scenario.ideal_sensors,
                     encoder=scenario.controller in NEEDS_ENCODER, hold_until_s=cal_s)
    if scenario.imu == "emulated":
        use_emulated_imu(board)
    if (scenario.push_torque_n_m and scenario.push_at_s is not None
        and scenario.push_at_s < scenario.duration_s):
        board.schedule_push(cal_s + scenario.push_at_s, scenario.push_torque_n_m, scenario.push_duration_s)
    recorder = Recorder()
    sinks = [recorder]
    paths = ([csv_path] if csv_path else []) + list(logs)
    if paths or imu_log:
        meta = run_metadata("sim", params, scenario.controller, scenario.estimator, gains,
                            scenario.estimator_settings, board="sim")
        sinks += [open_log(path, meta, flush_every=50) for path in paths]
        if imu_log:
            sinks.append(ImuLog(imu_log, flush_every=50))
    runner = experiment(params, board, make_controller(scenario.controller, params, gains),
                        make_bike_estimator(scenario.estimator, params, **scenario.estimator_settings), gains,
                        sinks, ideal_sensors=scenario.ideal_sensors)
    stats = run_experiment(runner, scenario.duration_s, sinks)
    supervisor = runner.supervisor
    return SimResult(scenario, recorder, stats, supervisor.reason, gains, params, supervisor.fault,
                     board.hardware_report())


def experiment(params, board, controller, estimator, gains, sinks, ride=None, ideal_sensors=False):
    """The runner of a simulated experiment (sbmb.assembly): the test stand arms as it lets go, and the
    run ends at the first fault (the motor is off, the bike lies on the ground)."""
    # A noise-free IMU repeats its samples while the bike is held: it cannot be told from a stuck one.
    runner = assemble(params, board, controller, estimator, gains, sinks, ride=ride, arming=SIM_TEST_STAND,
                      stop=FIRST_FAULT,
                      supervisor_overrides={"imu_stuck_samples": 0} if ideal_sensors else None)
    runner.request(Request(ARM, "test stand", at_s=0.0))
    return runner


def run_experiment(runner, duration_s, sinks):
    """Runs the calibration hold and duration_s after it (or to the first fault), then closes the sinks
    (the runner turned the motors off, all a simulated board's close does); returns the LoopStats."""
    try:
        return runner.run(duration_s)
    finally:
        close_all(sinks)


def settling_time_s(times, leans_deg, t_from, t_to, band_deg=SETTLE_BAND_DEG):
    """Time [s] from t_from to the first sample after which the lean stays within +-band_deg up to t_to
    (the last sample outside, plus one sample period); None if it is outside at t_to."""
    last_outside = None
    for t, lean in zip(times, leans_deg):
        if t_from <= t <= t_to and abs(lean) > band_deg:
            last_outside = t
    inside_at_end = [abs(l) <= band_deg for t, l in zip(times, leans_deg) if t_from <= t <= t_to]
    if not inside_at_end or not inside_at_end[-1]:
        return None
    return 0.0 if last_outside is None else last_outside - t_from + (times[1] - times[0])


def _metrics(scenario, recorder, stats, reason, fault=""):
    t = recorder.column("t_s")
    lean = recorder.column("true_lean_deg")
    volts = recorder.column("voltage_v")
    after = [i for i, ti in enumerate(t) if ti >= 0.0]
    fell = bool(fault)  # fell, or stopped by a fault: either way not recovered
    end = t[-1] if t else 0.0
    push_at = scenario.push_at_s if scenario.push_torque_n_m and scenario.push_at_s is not None else None
    first_phase_end = push_at if push_at is not None and push_at < end else end
    tail = [lean[i] for i in after if t[i] >= end - max(1.0, 0.2 * scenario.duration_s)]
    settle = settling_time_s(t, lean, 0.0, first_phase_end)
    recovered = (not fell) and bool(tail) and abs(lean[-1]) <= SETTLE_BAND_DEG
    metrics = {
        "recovered": recovered,
        "stop_reason": reason,
        "max_abs_lean_deg": max(abs(lean[i]) for i in after) if after else 0.0,
        "settling_time_s": settle,
        "steady_lean_deg": sum(tail) / len(tail) if tail and not fell else None,  # a fall has none
        "rms_voltage_v": math.sqrt(sum(volts[i] ** 2 for i in after) / len(after)) if after else 0.0,
        "overruns": stats.overruns,
        "simulated_s": end,
        "loop": stats.as_dict(),
    }
    if push_at is not None and push_at < end:
        metrics["push_settling_time_s"] = settling_time_s(t, lean, push_at, end)
    return metrics

