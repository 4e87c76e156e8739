import math

import pytest

from sbmb.control.plant_constants import PlantConstants
from sbmb.params import load_params
from sbmb.control.actuator_model import cell_open_circuit_v
from sbmb.sim.envelope import envelope, max_recoverable_lean_deg
from sbmb.sim.hardware import ideal_hardware, thesis_model
from sbmb.sim.limits import dynamic_limit_deg, full_command_recovers, stall_current_a, static_limit_deg


@pytest.fixture(scope="module")
def thesis():
    """The thesis's model: an ideal driver at 6 V, no time passing (the figures of DESIGN.md section 5)."""
    return thesis_model(load_params())


def test_physical_limits_of_the_thesis_bike(thesis):
    c = PlantConstants(thesis)
    stall_torque = c.k_t_n_m_a * c.voltage_max_v / c.resistance_ohm
    assert (static_limit_deg(thesis)
            == pytest.approx(math.degrees(math.asin(stall_torque / c.gravity_torque_n_m)), rel=1e-9))
    assert static_limit_deg(thesis) == pytest.approx(7.314, abs=5e-4)
    limit = dynamic_limit_deg(thesis)
    # Below the static bound (the back-EMF erodes the torque while the wheel spins up), and just so:
    assert 0.99 * static_limit_deg(thesis) < limit < static_limit_deg(thesis)
    assert (full_command_recovers(thesis, math.radians(limit - 0.01))
            and not full_command_recovers(thesis, math.radians(limit + 0.01)))


def test_the_shipped_bike_is_limited_by_its_l293d_and_battery():
    """Stalled at full PWM the motor draws what the 2S pack (sagging under the motor and the 3 W of
    electronics) less the bridge's 2.0 V + 1.0 ohm x I lets through; the limits follow from it."""
    p = load_params()
    c = PlantConstants(p)
    ocv = 2 * cell_open_circuit_v(p.battery.state_of_charge)
    r_pack = 2 * p.battery.cell_resistance_ohm / 2 + p.battery.wiring_ohm
    i, v = 0.0, ocv
    for _ in range(100):
        v = ocv - r_pack * (i + p.battery.load_w / v)
        i = (v - 2.0) / (c.resistance_ohm + 1.0)
    assert stall_current_a(p) == pytest.approx(i, abs=1e-6)
    assert (static_limit_deg(p)
            == pytest.approx(math.degrees(math.asin(c.k_t_n_m_a * i / c.gravity_torque_n_m)), abs=1e-6))
    limit = dynamic_limit_deg(p)
    assert limit < 0.8 * dynamic_limit_deg(ideal_hardware(p))
    full = p.replace(battery__state_of_charge=1.0)
    assert dynamic_limit_deg(full) > limit  # a charged pack does better


def test_best_imu_only_controller_reaches_the_limit_with_noise_and_gyro_bias(thesis):
    assert abs(thesis.sensor_model.gyro_bias_dps[0]) >= 1.0  # the default sensor has a 1 deg/s roll-gyro bias
    e = envelope(thesis, "lqr-fast", hold_s=60.0, tolerance_deg=0.005)
    assert e["max_lean_noisy_deg"] >= 7.20
    assert e["max_lean_deg"] <= e["physical_limit_deg"] + 0.005
    assert abs(e["steady_lean_noisy_deg"]) <= 0.3
    assert e["settling_time_from_5deg_s"] <= 1.3
    assert e["ideal_physical_limit_deg"] == e["physical_limit_deg"]


def test_on_the_shipped_bike_it_still_reaches_its_limit():
    p = load_params()
    limit = dynamic_limit_deg(p)
    reached = max_recoverable_lean_deg(p, "lqr-fast", hold_s=20.0, ideal=False, tolerance_deg=0.02)
    assert 0.98 * limit <= reached <= limit + 0.02


def test_thesis_pid_never_holds_a_minute(thesis):
    assert max_recoverable_lean_deg(thesis, "pid", hold_s=60.0, ideal=True) == 0.0


def test_a_different_bike_gets_its_own_limit():
    base = load_params()
    other = base.replace(bike__m2_kg=0.2, bike__i2_kg_m2=9.0e-3, motor__torque_constant_from="stall_torque")
    assert dynamic_limit_deg(other) > 1.5 * dynamic_limit_deg(base)
    assert static_limit_deg(other) > 1.5 * static_limit_deg(base)
