import math

import numpy as np
import pytest

from sbmb.control.design import (
    controllability_rank,
    discretize_euler,
    discretize_zoh,
    lqr_continuous,
    lqr_discrete,
    observability_by_sensor_set,
    place_poles,
)
from sbmb.control.linearize import JACOBIANS, linear_model, numeric_jacobians
from sbmb.control.model import DERIVATIVES
from sbmb.control.plant_constants import PlantConstants
from sbmb.commands.model import open_loop_responses
from sbmb.params import load_params


@pytest.fixture(scope="module")
def constants():
    return PlantConstants(load_params())


@pytest.fixture(scope="module")
def thesis():
    """The thesis's form of the model (It in the lean equation), for its printed numbers."""
    return PlantConstants(load_params(), as_in_thesis=True)


def sig3(x):
    return float("%.3g" % x)


def test_the_thesis_form_reproduces_eq_5_25_to_three_significant_figures(thesis):
    A, B = linear_model(thesis, 3)
    assert [sig3(v) for v in A.ravel()] == [0, 1, 0, 26.9, 0, 0.0219, -26.9, 0, -0.0694]
    assert [sig3(v) for v in B.ravel()] == [0, -0.571, 1.81]
    eig = sorted(np.linalg.eigvals(A).real)
    assert [round(e, 3) for e in eig] == [-5.199, -0.048, 5.177]


def test_the_thesis_form_gives_the_design_notes_lqr_gains(thesis):
    A, B = linear_model(thesis, 3)
    np.testing.assert_allclose(lqr_continuous(A, B, [10, 1, 1], 1), [-117.95, -23.770, -1.0390], rtol=2e-4)
    np.testing.assert_allclose(lqr_discrete(A, B, [10, 1, 1], 1, 0.01), [-114.22, -22.993, -0.9822],
                               rtol=2e-4)


@pytest.mark.parametrize("n_states", [3, 4])
def test_angular_momentum_about_the_contact_line_changes_by_the_gravity_torque_only(constants, thesis,
                                                                                    n_states):
    """H = (It - I2) lean' + I2 (lean' + w): the motor torque is internal, so H' = M g l sin(lean). The
    thesis's eq. 5.7 (It in the lean equation) breaks this whenever the motor pushes."""
    x = (0.1, 0.3, 12.0, 0.4)[:n_states]
    for c, balanced in ((constants, True), (thesis, False)):
        d = DERIVATIVES[n_states](c, x, 4.0)
        frame = c.inertia_total_kg_m2 - c.wheel_inertia_kg_m2
        h_rate = frame * d[1] + c.wheel_inertia_kg_m2 * (d[1] + d[2])
        assert math.isclose(h_rate, c.gravity_torque_n_m * math.sin(x[0]), rel_tol=1e-12) is balanced


@pytest.mark.parametrize("n", [2, 3, 4])
@pytest.mark.parametrize("point", [0, 1])
def test_analytic_jacobians_match_numeric_ones(constants, n, point):
    x0 = [(0.0, 0.0, 0.0, 0.0), (0.12, -0.4, 35.0, 0.2)][point][:n]
    u0 = [0.0, 3.0][point]
    A, B = JACOBIANS[n](constants, x0, u0)
    An, Bn = numeric_jacobians(constants, n, x0, u0)
    np.testing.assert_allclose(A, An, rtol=1e-6, atol=1e-6 * np.abs(A).max())
    np.testing.assert_allclose(B, Bn, rtol=1e-6, atol=1e-9)


def test_linear_model_predicts_the_nonlinear_one_for_small_deviations(constants):
    A, B = linear_model(constants, 3)
    x, u = np.array([1e-4, -2e-4, 0.3]), 0.05
    f = np.array(DERIVATIVES[3](constants, tuple(x), u))
    np.testing.assert_allclose(f, A @ x + B.ravel() * u, rtol=1e-6, atol=1e-12)


def test_controllable_and_observable_for_every_sensor_set(constants):
    for n in (2, 3, 4):
        A, B = linear_model(constants, n)
        assert controllability_rank(A, B) == n
    A, _ = linear_model(constants, 3)
    assert observability_by_sensor_set(A) == {"angle": 3, "angle+rate": 3, "angle+rate+wheel": 3}


def test_angle_alone_is_unobservable_without_the_wheel_coupling(constants):
    A, _ = linear_model(constants, 3)
    A = A.copy()
    A[1, 2] = 0.0  # no reaction of the wheel speed on the frame: the wheel is invisible from the angle
    assert observability_by_sensor_set(A)["angle"] == 2


def test_forward_euler_drifts_from_zoh_which_is_exact(thesis):
    A, _ = linear_model(thesis, 3)
    r = open_loop_responses(A)
    t_c, x_c = r["continuous"]
    t_z, x_z = r["ZOH"]
    exact_at_samples = x_c[::20]
    np.testing.assert_allclose(x_z, exact_at_samples, rtol=1e-9, atol=1e-9)
    euler = r["Euler (eq. 4.8)"][1]
    assert math.isclose(np.max(np.abs(euler[:, 0] - x_z[:, 0])), 1.08, rel_tol=0.01)


def test_euler_discretization_is_eq_4_8(constants):
    A, B = linear_model(constants, 3)
    Ad, Bd = discretize_euler(A, B, 0.01)
    x, u = np.array([0.1, 0.2, 0.3]), 1.5
    np.testing.assert_allclose(Ad @ x + Bd.ravel() * u, x + 0.01 * (A @ x + B.ravel() * u))
    Az, _ = discretize_zoh(A, B, 0.01)
    assert not np.allclose(Ad, Az)


def test_pole_placement_places_the_poles(constants):
    A, B = linear_model(constants, 3)
    poles = [-6.0, -8.0, -10.0]
    K = place_poles(A, B, poles)
    np.testing.assert_allclose(sorted(np.linalg.eigvals(A - B @ K.reshape(1, 3)).real), sorted(poles),
                               rtol=1e-6)


def test_a_heavier_wheel_with_the_datasheet_torque_gets_its_own_model():
    base = load_params()
    other = base.replace(bike__m2_kg=0.2, bike__i2_kg_m2=9.0e-3, motor__torque_constant_from="stall_torque")
    c0, c1 = PlantConstants(base), PlantConstants(other)
    assert math.isclose(c1.k_t_n_m_a * 0.9, c1.stall_torque_datasheet_n_m, rel_tol=1e-12)
    assert math.isclose(c0.k_t_n_m_a * 0.9, c0.stall_torque_from_k_n_m, rel_tol=1e-12)
    # one constant in SI units: the back-EMF absorbs the power the torque puts out
    assert c0.k_e_v_s == c0.k_t_n_m_a and c1.k_e_v_s == c1.k_t_n_m_a
    A0, B0 = linear_model(c0, 3)
    A1, B1 = linear_model(c1, 3)
    assert abs(B1[1, 0]) > 1.5 * abs(B0[1, 0])
    K0 = lqr_continuous(A0, B0, [10, 1, 1], 1)
    K1 = lqr_continuous(A1, B1, [10, 1, 1], 1)
    assert np.all(np.abs(K1[:2] - K0[:2]) > 0.1 * np.abs(K0[:2]))  # lean and rate gains are redesigned


def test_the_stall_torque_motor_runs_free_as_slowly_as_its_constant_says():
    """k = 0.8 kg cm / 0.9 A = 0.0872 N m/A: at 6 V, less R x 0.08 A, it runs free at 599 rpm (the
    datasheet's 1363 rpm is the back-EMF constant's 0.0383)."""
    base = load_params()
    c0, c1 = PlantConstants(base), PlantConstants(base.replace(motor__torque_constant_from="stall_torque"))
    assert math.isclose(c1.k_t_n_m_a, 0.8 * 9.80665e-2 / 0.9, rel_tol=1e-12)
    rpm = 60.0 / (2.0 * math.pi)
    assert math.isclose(c0.free_run_speed_rad_s * rpm, 1363.0, rel_tol=1e-12)
    assert math.isclose(c1.free_run_speed_rad_s * rpm, (6.0 - 6.0 / 0.9 * 0.08) / c1.k_e_v_s * rpm,
                        rel_tol=1e-12)
    assert 598.0 < c1.free_run_speed_rad_s * rpm < 600.0
    assert c1.free_run_speed_datasheet_rad_s == c0.free_run_speed_rad_s
    assert math.isclose(c1.no_load_speed_rad_s, c1.free_run_speed_rad_s, rel_tol=1e-12)  # 6 V supply
