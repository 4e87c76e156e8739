"""One identification: the experiments on a board, the fit, the cross-validation (offline).

`run_experiments` opens the board for each experiment (a simulated one is the truth, `plant_params`,
held or released as the experiment needs: a drop is let go SIM_LET_GO_S after the calibration from
SIM_LET_GO_DEG, to alternate sides), runs it through the balancing loop and returns the records; the
wheel experiment is skipped on a board without a wheel encoder. `identify(records, believed, ...)`
turns the records into an `Identification`: the fit on the fit phases, the groups the data cannot fix
kept at their believed values, the cross-validation on the validation phases beside the believed
model's residuals on the same data.
"""

import numpy as np

from sbmb.boards import load_board_config, open_board
from sbmb.control.plant_constants import PlantConstants
from sbmb.errors import UserError
from sbmb.identify import fit as fitting
from sbmb.identify.experiments import FIT, VALIDATION, ExperimentError, run_experiment
from sbmb.identify.model import GROUP_NAMES, groups_from_constants, letters, matrices, wheel_acceleration

SIM_LET_GO_S = 1.0    # the simulated hand lets a drop go this long after the calibration ...
SIM_LET_GO_DEG = 2.0  # ... from this far off upright (the sides alternate)
# Every group is fitted with a weak belief in its believed value: a standard deviation of this fraction
# of it (the data of an identified group weigh thousands of times more) ...
PRIOR_SPREAD = 1.0
# ... and one whose standard deviation then exceeds this fraction of its value is not identified.
NOT_IDENTIFIED_FRACTION = 0.2
INTERVAL_SIGMAS = 3.0  # the intervals reported: the estimate +- this many standard deviations
# The fit's model is not the plant (no current lag, the terminal voltage sampled once a period, the
# estimator's lean): on the tuning bikes entries of A and B came out up to 0.15 % off whatever the data
# (the lean row's input gain, with or without the encoder). No entry's standard deviation is below this
# fraction of its value.
MODEL_ERROR_FRACTION = 1e-3
# The entries of A and B that are not fixed by the structure, as (row, column) of A, (row,) of B: letter
ENTRIES = {"A21": "a", "A23": "b", "A31": "c", "A33": "d", "B2": "e", "B3": "f"}


def interval(value, std):
    """(low, high): value +- INTERVAL_SIGMAS x std."""
    return (value - INTERVAL_SIGMAS * std, value + INTERVAL_SIGMAS * std)
NO_ENCODER_NOTE = ("no wheel encoder: the wheel's groups come from the lean: r = I2 / J from the drops with "
                   "the wheel free and tied, the damping D from the sweep off upright (the back-EMF's "
                   "braking), then g from the lean's input gain e = -r g")
# Without an encoder, what only an experiment shows: a balancing record alone leaves it to the slow wheel's
# faint trace in the lean, where errors of the model the covariance cannot see bias it (D 20 % off while
# its standard deviation says 4 %). Without the experiment such a group is not identified: its standard
# deviation is at least the prior's.
NEEDS = {"wheel_to_lean_inertia": ("drops with the wheel free and tied",
                                   lambda kinds: {"drop", "locked-drop"} <= kinds),
         "wheel_damping_per_s": ("the sweep off upright", lambda kinds: "sweep" in kinds)}
INPUTS = {"measured": "the motor's terminal voltage the board measured (its driver's applied voltage)",
          "model": "the commanded PWM through the driver model the configuration describes (its supply at "
          "the battery voltage the board measured, when it measures one)"}


def is_sim_board(board):
    return load_board_config(board).get("name") == "sim"


def run_experiments(board, experiments, believed, gains, plant_params=None, encoder=False, seed=0,
                    controller="lqr-fast", estimator="kalman2", progress=None, prompt=None):
    """[(experiment, Record or None, note)] for each experiment, in order. `progress(experiment)`
    returns the per-period callback (fraction, advice); `prompt(text)` waits for the user (real boards)."""
    sim = is_sim_board(board)
    out = []
    drops = 0
    for i, experiment in enumerate(experiments):
        if sim:
            hold_s, lean_deg = (1e9 if experiment.frame_held else believed.loop.calibration_s), 0.0
            if not experiment.armed:
                hold_s += SIM_LET_GO_S
                lean_deg = SIM_LET_GO_DEG * (1 - 2 * (drops % 2))
                drops += 1
            b = open_board(board, params=plant_params or believed, hold_s=hold_s, encoder=encoder,
                           seed=seed + i, lean_deg=lean_deg, wheel_locked=experiment.wheel_locked)
        else:
            b = open_board(board)
        try:
            if experiment.frame_held and b.wheel_encoder is None:
                out.append((experiment, None,
                            "skipped: the board has no wheel encoder (the held wheel's speed is "
                            "invisible to the IMU); the balance experiment identifies the wheel "
                            "through the lean alone, less precisely"))
                continue
            if prompt is not None and not sim:
                prompt(experiment.prepare)
            callback = progress(experiment) if progress is not None else None
            try:
                record = run_experiment(b, believed, gains, experiment, controller, estimator, callback)
            except ExperimentError as exc:
                raise UserError(str(exc)) from None
            out.append((experiment, record, record.stop_reason))
        finally:
            b.close()
    return out


def driver_model_voltage(params, record):
    """The terminal voltage [V] per period the configured driver and supply ([actuator], [battery]: the
    simulation's models, sbmb.sim.actuators and sbmb.sim.battery) make of the recorded PWM, each at the end
    of its period as the board's own probe would see it; the supply at the voltage the board measured
    when it measures one (record.battery_v), else the battery model's. The back-EMF they need comes from
    the encoder, or without one from the wheel's absolute speed integrated with the believed model along
    the way."""
    from sbmb.sim.actuators import motor_drivers
    from sbmb.sim.battery import make_supply

    c = PlantConstants(params)
    groups = groups_from_constants(c)
    driver, _ = motor_drivers(params)
    supply = make_supply(params)
    period = record.period_s
    encoder_speed = None if record.encoder_rad is None else np.gradient(record.encoder_rad, period)
    out = np.empty(len(record))
    current = drawn = big_w = 0.0
    for k, pwm in enumerate(record.pwm):
        w = encoder_speed[k] if encoder_speed is not None else big_w - record.rate_rad_s[k]
        driver.command(int(pwm))
        driver.advance(period)
        supply_v = supply.voltage_v(drawn) if record.battery_v is None else record.battery_v[k]
        source, series = driver.output(current, supply_v, c.k_e_v_s * w)
        current = (source - c.k_e_v_s * w) / (c.resistance_ohm + series)
        drawn = driver.supply_current_a
        supply.advance(period, drawn)
        out[k] = driver.applied_voltage_v
        big_w += float(wheel_acceleration(groups, w, out[k])) * period
    return out


def input_voltage(record, params, source):
    """The fit's input per period for `source` ("measured" or "model")."""
    if source == "measured":
        if record.terminal_v is None:
            raise UserError("this board does not report the voltage its driver applied: use --input-voltage "
                            "model (the commanded PWM through the configured driver model)")
        return record.terminal_v
    return driver_model_voltage(params, record)


class Identification:
    """What one identification found. groups: every group's estimate, std its standard deviation;
    identified / not_identified: group names (a group whose std exceeds NOT_IDENTIFIED_FRACTION of its
    value is not identified: the data leave it near the believed value, within the prior's spread);
    delays, delay_std; letters, A, B and their std; fit_rms, validation (identified vs believed
    residual RMS); input source; how many IMU samples a read averages (the gyro's model)."""

    def __init__(self, believed, result, fit_segments, validation_segments, input_source, imu_samples,
                 unseen=()):
        self.believed_groups = groups_from_constants(PlantConstants(believed))
        self.result = result
        self.groups = dict(result.groups)
        self.unseen = list(unseen)
        if self.unseen:
            _widen(result, {g: PRIOR_SPREAD * abs(self.believed_groups[g]) for g in self.unseen})
        self.std = {g: result.std[g] for g in GROUP_NAMES}
        self.not_identified = [g for g in GROUP_NAMES
                               if self.std[g] > NOT_IDENTIFIED_FRACTION * abs(self.groups[g])]
        self.identified = [g for g in GROUP_NAMES if g not in self.not_identified]
        self.delays = result.delays
        self.delay_std = {k: result.std[k] for k in result.delays if k in result.std}
        self.letters = letters(self.groups)
        self.A, self.B = matrices(self.groups)
        self.std_letters = {k: max(v, MODEL_ERROR_FRACTION * abs(self.letters[k]))
                            for k, v in _letters_std(self.groups, list(GROUP_NAMES), result).items()}
        self.letter_identified = {k: self.std_letters[k] <= NOT_IDENTIFIED_FRACTION * abs(v)
                                  for k, v in self.letters.items()}
        s = self.std_letters
        self.std_A = [[0.0, 0.0, 0.0], [s["a"], 0.0, s["b"]], [s["c"], 0.0, s["d"]]]
        self.std_B = [0.0, s["e"], s["f"]]
        self.fit_rms = result.rms
        self.fit_segments = fit_segments
        self.validation_segments = validation_segments
        self.validation = None
        if validation_segments:
            self.validation = {
                "identified": fitting.residual_rms(validation_segments, self.groups, self.delays,
                                                   result.problem.sigma),
                "believed": fitting.residual_rms(validation_segments, self.believed_groups, {},
                                                 result.problem.sigma),
            }
        self.input_source = input_source
        self.imu_samples_per_read = imu_samples
        self.notes = []


def _widen(result, floors):
    """Raises the standard deviations of the groups in floors ({name: std}) to at least those, scaling
    their rows and columns of the covariance (the correlations kept)."""
    names = result.problem.global_names
    for name, floor in floors.items():
        i = names.index(name)
        factor = max(1.0, floor / max(result.std[name], 1e-300))
        result.cov[i, :] *= factor
        result.cov[:, i] *= factor
        result.std[name] *= factor


def _letters_std(groups, free, result):
    """Standard deviations of a..f by the delta method over the identified groups' covariance."""
    names = result.problem.global_names
    idx = [names.index(g) for g in free]
    cov = result.cov[np.ix_(idx, idx)]
    base = letters(groups)
    jac = np.zeros((6, len(free)))
    for j, name in enumerate(free):
        h = 1e-6 * max(abs(groups[name]), 1e-12)
        moved = dict(groups)
        moved[name] += h
        jac[:, j] = [(letters(moved)[k] - base[k]) / h for k in "abcdef"]
    var = np.einsum("ij,jk,ik->i", jac, cov, jac)
    return {k: float(np.sqrt(max(v, 0.0))) for k, v in zip("abcdef", var)}


def _phases_fitted(record, segments):
    """The names of the record's phases at least half of which the segments cover."""
    covered = np.bincount(record.phase[np.unique(segments.index)], minlength=len(record.experiment.phases))
    return {p.name for p, n in zip(record.experiment.phases,
                                   covered) if n * record.period_s >= 0.5 * p.duration_s}


def imu_samples_per_read(params):
    """How many of the chip's samples one read averages, as the configuration's [timing] says (its
    FIFO's rate over the loop's): above one, the gyro reports the lean rate's mean over the period."""
    from sbmb.sim.timing import Timing

    return Timing(params).samples_per_read(params)


def identify(records, believed, input_source="measured"):
    """The Identification of `records` (Record objects) for the believed configuration."""
    fit_segments, validation_segments = [], []
    boxcar = imu_samples_per_read(believed) > 1
    fitted = set()  # the kinds of experiment and the names of phases in the fit
    for record in records:
        u = input_voltage(record, believed, input_source)
        for use, into in ((FIT, fit_segments), (VALIDATION, validation_segments)):
            try:
                into.append(fitting.Segments(record, record.mask(use), u, gyro_boxcar=boxcar))
            except ValueError:
                continue  # the experiment stopped before that phase
            if use == FIT:
                fitted |= {record.kind} | _phases_fitted(record, into[-1])
    if not fit_segments:
        raise UserError("no experiment gave data to fit (each stopped before its first fit phase)")
    start = groups_from_constants(PlantConstants(believed))
    result = fitting.fit(fit_segments, start, GROUP_NAMES, prior_spread=PRIOR_SPREAD)
    unseen, notes = [], []
    if not any(s.encoder is not None for s in fit_segments):
        notes.append(NO_ENCODER_NOTE)
        for group, (experiment, ran) in NEEDS.items():
            if not ran(fitted):
                unseen.append(group)
                notes.append("%s: not identified without %s (balancing alone cannot tell it)"
                             % (group, experiment))
    ident = Identification(believed, result, fit_segments, validation_segments, input_source,
                           imu_samples_per_read(believed), unseen)
    ident.notes += notes
    return ident
