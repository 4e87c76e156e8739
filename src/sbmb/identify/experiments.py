"""The identification experiments, run through the balancing loop on any board (sim, pi, bridge).

Each experiment is a list of phases played after the loop's calibration hold and arming; every phase's
data is used for the fit, for the cross-validation, or not at all (the settling after a release):

- wheel (the frame held upright by hand or on a stand; needs a wheel encoder): the wheel spins up at a
  fixed fraction of the full command, then coasts (PWM 0) long enough to see its ~20 s time constant,
  both ways; a last spin-up and coast at another level is kept for the cross-validation. The "controller"
  plays the voltage schedule (`ScriptedVoltage`). It stops when the frame moves.
- balance (the bike balancing by itself, hands off): the believed gains balance it while the target lean
  follows a PRBS (for the fit), then a chirp (for the cross-validation). It stops when the lean leaves
  the safe band around the target.
- drop and locked-drop (no wheel encoder needed; the motor stays off, nothing is armed): the owner holds
  the bike still a little off upright, lets go when asked and catches it (or a stand's stops do) after
  it has fallen DROP_MAX_LEAN_DEG; with the reaction wheel free (drop: the frame falls with its own
  inertia J, a = M g l / J) or tied to the frame with a cable tie (locked-drop: the whole bike's It =
  J + I2, a / (1 + r)). Together they measure r = I2 / J, which no balancing record fixes well.

What is recorded is what the loop sees: the estimated lean, the bias-corrected roll gyro, the PWM and
the voltage it stands for, the encoder when the board has one, and the motor's terminal voltage when
the board can say what its driver applied (the simulated board: `board.wheel_driver.applied_voltage_v`,
sampled at the start of the next period, when it still holds the last command). The outputs stay within
the supervisor's limits and ours: the wheel's command within MAX_WHEEL_FRACTION of the full PWM, its
speed within MAX_WHEEL_SPEED_FRACTION of the no-load speed, the lean within the safe band; the motor is
off on every fault, every stop and every exit.
"""

import math

import numpy as np

from sbmb.assembly import assemble
from sbmb.control.controllers import make_controller
from sbmb.control.plant_constants import PlantConstants
from sbmb.core.arming import ARM, Request
from sbmb.core.supervisor import ARMED, CALIBRATING, FAULT
from sbmb.fusion.registry import make_bike_estimator
from sbmb.identify.excitation import Chirp, Prbs, Ramps, Steps

MAX_WHEEL_FRACTION = 0.6        # the wheel experiment's command: at most this fraction of the full PWM
MAX_WHEEL_SPEED_FRACTION = 0.8  # ... and its speed at most this fraction of the no-load speed
HELD_MAX_LEAN_CHANGE_DEG = 3.0  # the held frame moved: more than this from where it was held ...
HELD_MAX_RATE_DEG_S = 30.0      # ... or rotating faster than this
SAFE_BAND_EXTRA_DEG = 4.0       # balancing: the lean within the excitation amplitude plus this of the target
SWEEP_DEG = 1.0                 # the sweep's target lean off upright ...
SWEEP_S = 50.0                  # ... and its duration in sbmb identify's experiments
DROPS = 2                       # sbmb identify's drops with the wheel free, and as many with it tied
ARM_TIMEOUT_S = 10.0            # arming is asked for every period after the calibration until this long
ARMED_BY = "sbmb identify"
DROP_MAX_LEAN_DEG = 10.0        # a drop ends when the lean moved this far from where the bike was let go ...
DROP_WAIT_S = 15.0              # ... or, without a fall, this long after the calibration
DROP_ONSET_DEG_S = 2.0          # the fall starts at the first roll rate beyond this (the hand let go)
# a full record's stop reasons
COMPLETE, CAUGHT = "experiment complete", "fell %.0f deg: caught" % DROP_MAX_LEAN_DEG

FIT, VALIDATION, UNUSED = "fit", "validation", "unused"
DROP_KINDS = ("drop", "locked-drop")


class Phase:
    """duration_s of signal (value(t) from the phase start), its data used for `use`, `advice` shown."""

    def __init__(self, name, duration_s, signal, use, advice):
        self.name = name
        self.duration_s = duration_s
        self.signal = signal
        self.use = use
        self.advice = advice


class Experiment:
    """`kind` "wheel" (frame held, the phases' signal is the command as a fraction of the full PWM),
    "balance" (the phases' signal is the target lean [rad]) or one of DROP_KINDS (the motor off, the
    phases' signal unused); `prepare`: what the user does first."""

    def __init__(self, kind, phases, prepare):
        self.kind = kind
        self.phases = phases
        self.prepare = prepare
        self.duration_s = sum(p.duration_s for p in phases)

    @property
    def frame_held(self):
        return self.kind == "wheel"

    @property
    def armed(self):
        """The motor runs: the supervisor arms it (a drop never arms)."""
        return self.kind not in DROP_KINDS

    @property
    def wheel_locked(self):
        return self.kind == "locked-drop"

    def phase_at(self, t_s):
        """(index, phase, time since its start) at t_s after arming; the last phase after the end."""
        start = 0.0
        for i, phase in enumerate(self.phases):
            if t_s < start + phase.duration_s or i == len(self.phases) - 1:
                return i, phase, t_s - start
            start += phase.duration_s

    def signal(self, t_s):
        _, phase, t = self.phase_at(t_s)
        return phase.signal.value(t)

    def amplitude(self):
        return max(abs(getattr(p.signal, "amplitude", 0.0)) for p in self.phases)


def wheel_experiment(fraction=0.5, spin_s=15.0, coast_s=25.0, validation_fraction=0.3):
    """Spin up at +fraction, coast, spin up at -fraction, coast (fit); +validation_fraction and coast
    (cross-validation). Fractions of the full PWM, at most MAX_WHEEL_FRACTION."""
    for f in (fraction, validation_fraction):
        if not 0.0 < f <= MAX_WHEEL_FRACTION:
            raise ValueError("wheel command fraction %r outside (0, %g]" % (f, MAX_WHEEL_FRACTION))
    hold = "hold the frame upright and still; the wheel "
    phases = [
        Phase("spin-up +", spin_s, Steps([(fraction, spin_s)]), FIT, hold + "spins up"),
        Phase("coast", coast_s, Steps([(0.0, coast_s)]), FIT, hold + "coasts down"),
        Phase("spin-up -", spin_s, Steps([(-fraction, spin_s)]), FIT, hold + "spins up the other way"),
        Phase("coast", coast_s, Steps([(0.0, coast_s)]), FIT, hold + "coasts down"),
        Phase("validation spin-up", spin_s, Steps([(validation_fraction, spin_s)]), VALIDATION,
              hold + "spins up (validation)"),
        Phase("validation coast", coast_s, Steps([(0.0, coast_s)]), VALIDATION,
              hold + "coasts down (validation)"),
    ]
    return Experiment("wheel", phases, "Hold the frame upright and still (or clamp it on a stand) with the "
                      "reaction wheel free to turn; keep holding until the experiment ends.")


def balance_experiment(amplitude_deg=0.5, fit_s=30.0, validation_s=15.0, settle_s=2.0, bit_s=0.25, seed=1,
                       sweep_s=0.0, sweep_deg=SWEEP_DEG):
    """Balancing: settle, PRBS of +-amplitude_deg on the target lean (fit), then for sweep_s (when
    above 0) a trapezoid of the target lean, +sweep_deg, -sweep_deg, +sweep_deg for about
    a quarter, a half and a quarter of it, ramps of a twentieth between them (fit: the motor holds the
    lean by spinning the wheel up, to one side, the other and back to rest, so that the back-EMF's
    braking shows in the voltage it takes), a 0.1-2 Hz chirp of the PRBS's amplitude (cross-validation).
    """
    a = math.radians(amplitude_deg)
    phases = [
        Phase("settle", settle_s, Steps([(0.0, settle_s)]), UNUSED, "balancing: hands off"),
        Phase("prbs", fit_s, Prbs(a, bit_s, seed), FIT,
              "balancing with a PRBS on the target lean: hands off"),
    ]
    if sweep_s > 0.0:
        # the lean's integral over it zero: the wheel ends at rest
        lean, t = math.radians(sweep_deg), sweep_s / 20.0
        trapezoid = Ramps([(0.0, 0.0), (t, lean), (4.25 * t, lean), (6.25 * t, -lean), (13.75 * t, -lean),
                           (15.75 * t, lean), (19 * t, lean), (20 * t, 0.0)])
        phases.append(Phase("sweep", sweep_s, trapezoid, FIT,
                            "balancing off upright to spin the wheel up and back: hands off"))
    phases.append(Phase("chirp", validation_s, Chirp(a, 0.1, 2.0, validation_s), VALIDATION,
                        "balancing with a chirp on the target lean (validation): hands off"))
    return Experiment("balance", phases,
                      "Hold the bike upright and still for the calibration, then let go: it "
                      "balances by itself. Be ready to catch it.")


def drop_experiment(locked=False, wait_s=DROP_WAIT_S):
    """The bike let go from still, the motor off: a free fall of DROP_MAX_LEAN_DEG (the wheel free, or
    `locked` to the frame)."""
    if locked:
        kind, wheel = "locked-drop", ("Tie the reaction wheel to the frame (a cable tie through it and the "
                                      "frame: it must not turn). ")
    else:
        kind, wheel = "drop", "The reaction wheel free (nothing tied to it); the motor stays off. "
    advice = "let go now; catch the bike once it has fallen %.0f deg" % DROP_MAX_LEAN_DEG
    phases = [Phase("fall", wait_s, Steps([(0.0, wait_s)]), FIT, advice)]
    return Experiment(kind, phases,
                      wheel + "Hold the bike still about 2 deg off upright, to the side you will catch it "
                      "on (or over a stand's stop); let go when asked, without a push, and catch it after it "
                      "has fallen about %.0f deg." % DROP_MAX_LEAN_DEG)


def identify_experiments(amplitude_deg=0.5, balance_s=30.0, sweep_s=SWEEP_S, drops=DROPS, spin_s=15.0,
                         coast_s=25.0):
    """sbmb identify's experiments, in the order they run: the held wheel (boards with an encoder), the
    balancing (PRBS of balance_s, the sweep, a chirp of half balance_s), the drops with the wheel free,
    then with it tied (last: the owner unties it after)."""
    return ([wheel_experiment(spin_s=spin_s, coast_s=coast_s),
             balance_experiment(amplitude_deg, balance_s, balance_s / 2.0, sweep_s=sweep_s)]
            + [drop_experiment() for _ in range(drops)] + [drop_experiment(True) for _ in range(drops)])


class ScriptedVoltage:
    """The wheel experiment's "controller": the voltage schedule of an experiment, timed from arming."""

    TERMS = ()

    def __init__(self, experiment, voltage_max_v):
        self.experiment = experiment
        self.voltage_max_v = voltage_max_v
        self.reset()

    def reset(self):
        self.t_s = 0.0
        self.wheel_speed_rad_s = 0.0

    def step(self, m, sp, dt_s):
        if m.wheel_speed_rad_s is not None:
            self.wheel_speed_rad_s = m.wheel_speed_rad_s
        voltage = self.experiment.signal(self.t_s) * self.voltage_max_v
        self.t_s += dt_s
        return voltage, None

    def observe_applied(self, voltage_v, lean_rate_rad_s, dt_s):
        """Nothing to estimate."""


class Record:
    """One experiment's data, numpy arrays per loop period from arming on (a drop: from the end of the
    calibration) (SI): t_s, lean_rad (estimate), rate_rad_s (bias-corrected roll gyro), pwm, command_v
    (the voltage the PWM stands for), terminal_v (the motor's terminal voltage the board reported, None
    when it cannot), battery_v (the supply's voltage the board measured over the same period, None
    when it cannot), encoder_rad (the wheel's angle from the encoder, None without one), phase (index),
    and `use` per phase; `stop_reason`; `onset` (a drop: the index of the fall's first sample, None when
    it never fell)."""

    def __init__(self, experiment, rows, terminal_v, stop_reason, period_s, battery_v=False):
        self.experiment = experiment
        self.kind = experiment.kind
        self.period_s = period_s
        self.stop_reason = stop_reason
        if experiment.armed:
            armed = [r for r in rows if r["state"] == ARMED]
        else:
            armed = [r for r in rows if r["state"] != CALIBRATING and r["t_s"] >= 0.0]
        if not armed:
            raise ValueError("never armed" if experiment.armed else "never calibrated")
        t0 = armed[0]["t_s"]
        self.t_s = np.array([r["t_s"] - t0 for r in armed])
        self.lean_rad = np.radians([r["lean_deg"] for r in armed])
        self.rate_rad_s = np.radians([r["lean_rate_deg_s"] for r in armed])
        self.target_rad = np.radians([r["target_deg"] for r in armed])
        self.pwm = np.array([r["pwm"] for r in armed], dtype=float)
        self.command_v = np.array([r["voltage_v"] for r in armed])
        self.terminal_v = np.array([r["_terminal_v"] for r in armed]) if terminal_v else None
        self.battery_v = np.array([r["_battery_v"] for r in armed]) if battery_v else None
        enc = [r["wheel_speed_enc_rad_s"] for r in armed]
        self.encoder_rad = None
        if all(v is not None for v in enc):
            # The encoder's speed is its whole counts over the last period: summed, its angle (counts exact).
            increments = np.array(enc) * period_s
            increments[0] = 0.0
            self.encoder_rad = np.cumsum(increments)
        self.phase = np.array([experiment.phase_at(t)[0] for t in self.t_s])
        self.uses = [p.use for p in experiment.phases]
        self.onset = None
        if self.kind in DROP_KINDS:
            falling = np.flatnonzero(np.abs(self.rate_rad_s) > math.radians(DROP_ONSET_DEG_S))
            self.onset = int(falling[0]) if len(falling) else None

    def __len__(self):
        return len(self.t_s)

    def mask(self, use):
        """Samples of the phases used for `use` (FIT or VALIDATION); of a drop, those of its fall."""
        used = np.isin(self.phase, [i for i, u in enumerate(self.uses) if u == use])
        if self.kind in DROP_KINDS:
            used &= np.arange(len(self)) >= (len(self) if self.onset is None else self.onset)
        return used

    def summary(self):
        return {"kind": self.kind, "samples": len(self),
                "duration_s": float(self.t_s[-1]) if len(self) else 0.0,
                "stop_reason": self.stop_reason, "encoder": self.encoder_rad is not None,
                "phases": [{"name": p.name, "duration_s": p.duration_s,
                            "use": p.use} for p in self.experiment.phases]}


class _Rows:
    """Telemetry sink keeping the fields the fit needs, with the terminal voltage of each period."""

    KEEP = ("t_s", "state", "lean_deg", "lean_rate_deg_s", "target_deg", "pwm", "voltage_v",
            "wheel_speed_enc_rad_s", "wheel_speed_est_rad_s")

    def __init__(self):
        self.rows = []

    def write(self, row):
        kept = {k: row.get(k) for k in self.KEEP}
        kept["_terminal_v"] = kept["_battery_v"] = None
        self.rows.append(kept)


def battery_probe(board):
    """The board's measurement of its supply's voltage [V] (an ADC on the battery), or None."""
    return getattr(board, "battery_voltage_v", None)


def terminal_voltage_probe(board):
    """What the board says its wheel driver applied to the motor [V] (a simulated board), or None."""
    driver = getattr(board, "wheel_driver", None)
    if driver is None or not hasattr(driver, "applied_voltage_v"):
        return None
    return lambda: driver.applied_voltage_v


def run_experiment(board, params, gains, experiment, controller="lqr-fast", estimator="kalman2",
                   progress=None):
    """Runs one experiment on `board` (what the user believes: `params`, `gains`) and returns its Record.
    Arming is asked for after the calibration (the supervisor's pre-arm checks apply) and again every
    period while it refuses, for ARM_TIMEOUT_S. Any fault, a refusal to arm or our own limits end the
    experiment with the motor off; the Record's stop_reason says why. `progress(fraction, advice)` is
    called every period."""
    c = PlantConstants(params)
    scripted = experiment.frame_held or not experiment.armed
    ctrl = (ScriptedVoltage(experiment,
                            c.voltage_max_v) if scripted else make_controller(controller, params, gains))
    rows = _Rows()
    runner = assemble(params, board, ctrl, make_bike_estimator(estimator, params), gains, [rows])
    balance, supervisor, period_us = runner.balance, runner.supervisor, runner.period_us
    probe, battery = terminal_voltage_probe(board), battery_probe(board)
    guard = _Guard(experiment, c)
    state = {"armed_at": None, "refusal": "",
             "request": runner.request(Request(ARM, ARMED_BY, at_s=0.0)) if experiment.armed else None}

    def _probe_last_period():
        """The last period's row gets what the board measured while its command still holds."""
        if rows.rows:
            if probe is not None:
                rows.rows[-1]["_terminal_v"] = probe()
            if battery is not None:
                rows.rows[-1]["_battery_v"] = battery()

    def step(t_us):
        _probe_last_period()
        going = runner.step(t_us)
        row = rows.rows[-1]
        t_s = row["t_s"]
        if not experiment.armed:
            return going and _drop(row, t_s)
        if state["armed_at"] is None:
            return going and _before_arming(t_s)
        if supervisor.state != ARMED:
            balance.stop(supervisor.fault or supervisor.reason or "disarmed: %s" % supervisor.state)
            return False
        t = t_s - state["armed_at"]
        _, phase, _ = experiment.phase_at(t)
        if not experiment.frame_held:
            balance.setpoint.lean_rad = experiment.signal(t + period_us * 1e-6)
        problem = guard.check(row, t)
        if problem:
            balance.stop(problem)
            return False
        if progress is not None:
            progress(min(t / experiment.duration_s, 1.0), phase.advice)
        if t >= experiment.duration_s:
            balance.stop(COMPLETE)
            return False
        return going

    def _drop(row, t_s):
        """The motor off throughout: wait for the fall after the calibration, end it once caught."""
        if supervisor.state == CALIBRATING or t_s < 0.0:
            if progress is not None:
                progress(0.0, experiment.prepare)
            return True
        if state["armed_at"] is None:
            state["armed_at"], state["let_go_deg"] = t_s, row["lean_deg"]
        t = t_s - state["armed_at"]
        if abs(row["lean_deg"] - state["let_go_deg"]) > DROP_MAX_LEAN_DEG:
            balance.stop(CAUGHT)
            return False
        if t >= experiment.duration_s:
            balance.stop("no fall within %.0f s" % experiment.duration_s)
            return False
        if progress is not None:
            progress(min(t / experiment.duration_s, 1.0), experiment.phases[0].advice)
        return True

    def _before_arming(t_s):
        if supervisor.state == ARMED:
            state["armed_at"] = t_s
            return True
        if supervisor.state == FAULT:
            balance.stop(supervisor.fault)
            return False
        if supervisor.calibrated:
            if t_s > ARM_TIMEOUT_S:
                balance.stop("never armed in %.0f s: %s" % (ARM_TIMEOUT_S, state["refusal"]))
                return False
            if state["request"].answer is not None:  # refused: asked again in the next period
                state["refusal"] = state["request"].answer
                state["request"] = runner.request(Request(ARM, ARMED_BY))
        if progress is not None:
            progress(0.0, state["refusal"] or experiment.prepare)
        return True

    try:
        runner.run_for(balance.calibration_s + ARM_TIMEOUT_S + experiment.duration_s + 2.0, step)
        _probe_last_period()
    finally:
        runner.finish("loop ended")
    try:
        return Record(experiment, rows.rows, probe is not None, supervisor.reason, period_us * 1e-6,
                      battery is not None)
    except ValueError as exc:
        raise ExperimentError("%s experiment: %s"
                              % (experiment.kind, supervisor.reason or str(exc))) from None


class ExperimentError(Exception):
    """An experiment could not give data."""


class _Guard:
    """Our own limits on top of the supervisor's: the held frame stays put, the lean within the safe band
    around the target, the wheel below its speed limit."""

    def __init__(self, experiment, constants):
        self.experiment = experiment
        self.max_wheel_rad_s = MAX_WHEEL_SPEED_FRACTION * constants.no_load_speed_rad_s
        self.band_rad = math.radians(math.degrees(experiment.amplitude()) + SAFE_BAND_EXTRA_DEG)
        self.held_lean_rad = None

    def check(self, row, t_s):
        """A reason to stop now, or None."""
        lean = math.radians(row["lean_deg"])
        wheel = row["wheel_speed_enc_rad_s"]
        if wheel is None:
            wheel = row["wheel_speed_est_rad_s"]
        if wheel is not None and abs(wheel) > self.max_wheel_rad_s:
            return "wheel at %.0f rad/s, beyond our limit of %.0f rad/s" % (abs(wheel), self.max_wheel_rad_s)
        if self.experiment.frame_held:
            if self.held_lean_rad is None:
                self.held_lean_rad = lean
            if abs(lean - self.held_lean_rad) > math.radians(HELD_MAX_LEAN_CHANGE_DEG) or \
                    abs(row["lean_rate_deg_s"]) > HELD_MAX_RATE_DEG_S:
                return (
                    "the frame moved (lean %.1f deg, rate %.0f deg/s): hold it still while the wheel runs"
                    % (row["lean_deg"], row["lean_rate_deg_s"])
                )
            return None
        if abs(lean - math.radians(row["target_deg"])) > self.band_rad:
            return "lean %.1f deg left the safe band (%.1f deg around the target)" % (
                row["lean_deg"],
                math.degrees(self.band_rad),
            )
        return None
