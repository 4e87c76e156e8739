"""The identification's model against the project's: PlantConstants' letters, the linearization, and
the simulated plant (sbmb.sim.plant) integrated independently."""

import math

import numpy as np
import pytest

from sbmb.control.linearize import linear_model
from sbmb.control.plant_constants import PlantConstants
from sbmb.identify.model import groups_from_constants, letters, matrices, simulate
from sbmb.params import load_params
from sbmb.sim.plant import Plant


@pytest.mark.parametrize("changes", [{}, {"motor__torque_constant_from": "stall_torque", "bike__l1_m": 0.05}])
def test_letters_are_the_design_models_without_friction(changes):
    params = load_params().replace(motor__viscous_friction_n_m_s=0.0, motor__static_friction_n_m=0.0,
                                   **changes)
    c = PlantConstants(params)
    mine = letters(groups_from_constants(c))
    for k, v in c.letters().items():
        assert mine[k] == pytest.approx(v, rel=1e-12), k
    A, B = matrices(groups_from_constants(c))
    A0, B0 = linear_model(c, 3)
    np.testing.assert_allclose(A, A0, rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(np.array(B).ravel(), B0.ravel(), rtol=1e-12)


def test_viscous_friction_adds_to_the_wheels_damping():
    params = load_params()
    c = PlantConstants(params)
    with_friction, without = letters(groups_from_constants(c)), c.letters()
    extra = params.motor.viscous_friction_n_m_s
    assert with_friction["b"] - without["b"] == pytest.approx(extra / c.lean_inertia_kg_m2, rel=1e-9)
    assert (with_friction["d"] - without["d"]
            == pytest.approx(-extra / c.wheel_inertia_kg_m2 - extra / c.lean_inertia_kg_m2, rel=1e-9))


@pytest.mark.parametrize("held", [False, True])
def test_simulate_follows_the_simulated_4state_plant(held):
    """Same voltage steps into the sim's 4-state plant (a 20 uH winding: its lag negligible) and into the
    identification's model: the lean rate and wheel speed agree."""
    params = load_params().replace(sim__plant="4state", motor__inductance_h=2e-5)
    c = PlantConstants(params)
    plant = Plant(c, 4, 20000.0, (0.02, 0.0, 3.0, 0.0))
    plant.held = held
    period, volts = 0.01, [1.5 * math.sin(0.3 * k) - 0.8 for k in range(60)]
    truth = [plant.x]
    for u in volts:
        plant.set_voltage(u)
        plant.advance(period)
        truth.append(plant.x)
    u = np.array([volts])
    lean, rate, w, angle = simulate(groups_from_constants(c),
                                    (np.array([0.02]), np.array([0.0]), np.array([3.0]),
                                     np.zeros(1)), u, u, 0.0, period, "held" if held else "free")
    truth = np.array(truth)
    np.testing.assert_allclose(rate[0], truth[:, 1], atol=2e-4 * np.abs(truth[:, 1]).max() + 1e-9)
    np.testing.assert_allclose(w[0], truth[:, 2], atol=2e-4 * np.abs(truth[:, 2]).max())
    assert abs(np.abs(truth[:, 2]).max()) > 1.0 and (held or np.abs(truth[:, 1]).max() > 0.05)
