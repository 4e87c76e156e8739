"""Identification recovers a known bike: the simulated truth differs from the believed configuration;
the experiments see only the loop's signals; the fit's groups are scored against the truth's."""

import copy

import numpy as np
import pytest
from scipy.optimize._numdiff import approx_derivative

from sbmb.control.plant_constants import PlantConstants
from sbmb.identify import fit as fitting
from sbmb.identify.experiments import FIT
from sbmb.identify.model import GROUP_NAMES, groups_from_constants, letters
from sbmb.identify.session import identify, interval


def _records(runs):
    return [r for _, r, _ in runs if r is not None]


def test_experiments_ran_to_the_end_on_the_loops_signals(runs):
    kinds = [(e.kind, r.stop_reason) for e, r, _ in runs]
    assert kinds == [("wheel", "experiment complete"), ("balance", "experiment complete")]
    wheel, balance = _records(runs)
    assert wheel.encoder_rad is not None and wheel.terminal_v is not None
    assert np.abs(np.diff(wheel.encoder_rad)).max() > 0.05  # the wheel turned (5 rad/s through the L293D)
    assert np.degrees(np.abs(wheel.rate_rad_s)).max() < 1.0  # the frame did not
    assert np.degrees(np.abs(balance.lean_rad - balance.target_rad)).max() < 5.0


def test_where_the_model_is_the_plant_the_fit_is_unbiased(ideal_runs, ideal_believed, ideal_truth):
    """Idealized hardware: every group within 4 standard deviations of the truth."""
    believed = ideal_believed
    ident = identify(_records(ideal_runs), believed)
    true = groups_from_constants(PlantConstants(ideal_truth))
    start = groups_from_constants(PlantConstants(believed))
    assert ident.identified == list(GROUP_NAMES)
    for name in GROUP_NAMES:
        error = ident.groups[name] - true[name]
        assert abs(error) < 4.0 * ident.std[name] + 1e-9, (name, ident.groups[name], true[name],
                                                           ident.std[name])
        # far closer than believed
        assert abs(error) < 0.05 * abs(true[name] - start[name]) + 2e-3 * true[name], name
    mine, theirs = letters(ident.groups), letters(true)
    for k in "abcdef":
        assert mine[k] == pytest.approx(theirs[k], rel=0.01), k
    # data never fitted: the identified model explains them about as well as the fitted data, the
    # believed one much worse
    v = ident.validation
    assert v["identified"]["gyro"] < 1.5 * ident.fit_rms["gyro"] < v["believed"]["gyro"] / 5.0
    assert v["identified"]["encoder"] < v["believed"]["encoder"]


def test_behind_the_shipped_hardware_the_model_meets_the_targets(runs, believed, truth):
    """The L293D, the battery and the IMU's delays between the loop and the plant: a within 2 %, the
    input gains within 3 %, the wheel's damping within 5 %; the delays come out physical."""
    ident = identify(_records(runs), believed)
    mine, true = letters(ident.groups), letters(groups_from_constants(PlantConstants(truth)))
    assert mine["a"] == pytest.approx(true["a"], rel=0.02)
    assert mine["e"] == pytest.approx(true["e"], rel=0.03) and mine["f"] == pytest.approx(true["f"], rel=0.03)
    assert mine["d"] == pytest.approx(true["d"], rel=0.05)
    # The sample-to-PWM latency the board models is 2.3 ms (sbmb sim's hardware.latency_ms: DLPF, bus,
    # compute, PWM); a 100 Hz fit cannot split so short a delay between the IMU's side and the input's,
    # so their sum is what must come out physical.
    delays = ident.delays
    assert delays["imu_delay_s"] >= 0.0 and delays["input_delay_s"] >= 0.0
    assert 1.5e-3 < delays["imu_delay_s"] + delays["input_delay_s"] < 4e-3
    v = ident.validation
    assert v["identified"]["gyro"] < v["believed"]["gyro"] / 5.0


def test_the_pis_input_the_driver_model_needs_the_right_winding_resistance(runs, believed, truth):
    """On the Pi the fit's input is the PWM through the configured driver: the L293D's drops follow the
    current, so the believed winding resistance matters. Right (8 ohm, measured): the targets hold;
    believed from the datasheet (6.7 ohm): the wheel's input gain comes out biased."""
    true = letters(groups_from_constants(PlantConstants(truth)))
    measured_r = letters(identify(_records(runs), believed.replace(motor__resistance_ohm=8.0),
                                  "model").groups)
    assert (measured_r["e"] == pytest.approx(true["e"], rel=0.03)
            and measured_r["f"] == pytest.approx(true["f"], rel=0.03))
    assert measured_r["d"] == pytest.approx(true["d"], rel=0.05)
    datasheet_r = letters(identify(_records(runs), believed, "model").groups)
    assert abs(datasheet_r["f"] / true["f"] - 1.0) > 2.0 * abs(measured_r["f"] / true["f"] - 1.0) + 0.01


def test_without_an_encoder_balancing_alone_identifies_the_lean(runs, believed, truth):
    balance = copy.copy(_records(runs)[1])
    balance.encoder_rad = None
    ident = identify([balance], believed)
    true = letters(groups_from_constants(PlantConstants(truth)))
    mine = letters(ident.groups)
    assert mine["a"] == pytest.approx(true["a"], rel=0.02)
    assert mine["e"] == pytest.approx(true["e"], rel=0.03)
    # the wheel's own gain and damping only show through the lean: their standard deviations say so
    assert ident.std_letters["f"] > 10 * abs(true["f"]) * ident.std_letters["a"] / abs(true["a"])


def test_without_an_encoder_the_drops_and_the_sweep_identify_the_wheel_row(no_encoder_runs, believed, truth):
    """The thesis hardware (IMU and PWM, the terminal voltage measured): balancing with the sweep, a drop
    with the wheel free and one tied to the frame. a within 2 %, the lean row's input gain e within 3 %,
    the wheel row's d and f within 10 %, r = I2 / J from the drops; every entry's interval (+-3 std)
    holds the truth."""
    assert [(e.kind, r.stop_reason) for e, r, _ in no_encoder_runs] == [
        ("balance", "experiment complete"), ("drop", "fell 10 deg: caught"),
        ("locked-drop", "fell 10 deg: caught")]
    ident = identify(_records(no_encoder_runs), believed)
    true_groups = groups_from_constants(PlantConstants(truth))
    mine, true = letters(ident.groups), letters(true_groups)
    assert ident.not_identified == [] and ident.unseen == []
    for k, target in (("a", 0.02), ("e", 0.03), ("d", 0.10), ("f", 0.10)):
        assert mine[k] == pytest.approx(true[k], rel=target), k
    assert (ident.groups["wheel_to_lean_inertia"]
            == pytest.approx(true_groups["wheel_to_lean_inertia"], rel=0.05))
    for k in "abcdef":
        low, high = interval(mine[k], ident.std_letters[k])
        assert low <= true[k] <= high, (k, mine[k], true[k], ident.std_letters[k])


def test_the_drops_alone_fix_the_lean_and_leave_the_motor_unidentified(no_encoder_runs, believed, truth):
    """The motor off, nothing tells the motor's gain or its back-EMF: a and r come out, g and D stay at
    the belief with the prior's spread, reported as not identified, their intervals holding the truth."""
    drops = [r for r in _records(no_encoder_runs) if r.kind != "balance"]
    ident = identify(drops, believed)
    true = groups_from_constants(PlantConstants(truth))
    assert ident.groups["lean_a_per_s2"] == pytest.approx(true["lean_a_per_s2"], rel=0.02)
    assert ident.groups["wheel_to_lean_inertia"] == pytest.approx(true["wheel_to_lean_inertia"], rel=0.05)
    assert {"wheel_gain_rad_s2_per_v", "wheel_damping_per_s"} <= set(ident.not_identified)
    for name in ("wheel_gain_rad_s2_per_v", "wheel_damping_per_s"):
        low, high = interval(ident.groups[name], ident.std[name])
        assert low <= true[name] <= high and ident.std[name] > 0.5 * ident.believed_groups[name], name


def test_without_the_drops_r_is_not_identified_and_no_entry_is_confidently_wrong(no_encoder_runs, believed,
                                                                                 truth):
    balance = _records(no_encoder_runs)[:1]
    ident = identify(balance, believed)
    assert ident.unseen == ["wheel_to_lean_inertia"] and "wheel_to_lean_inertia" in ident.not_identified
    assert any("not identified without drops" in n for n in ident.notes)
    true = letters(groups_from_constants(PlantConstants(truth)))
    mine = letters(ident.groups)
    assert mine["a"] == pytest.approx(true["a"], rel=0.02) and mine["e"] == pytest.approx(true["e"], rel=0.03)
    for k in "abcdef":
        low, high = interval(mine[k], ident.std_letters[k])
        assert low <= true[k] <= high or not ident.letter_identified[k], (k, mine[k], true[k])


def test_the_fits_jacobian_is_the_residuals_derivative(runs, believed):
    segments = [fitting.Segments(r, r.mask(FIT) & (r.t_s < 4.0 + 2.0 * (r.kind == "balance")), r.terminal_v)
                for r in _records(runs)]
    problem = fitting.Problem(segments, groups_from_constants(PlantConstants(believed)), GROUP_NAMES)
    p = problem.start_vector() + 1e-4
    analytic = problem.jacobian(p).toarray()
    numeric = approx_derivative(problem.residuals, p, method="3-point")
    assert np.abs(analytic - numeric).max() < 1e-5 * np.abs(numeric).max()
