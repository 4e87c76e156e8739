"""The simulated battery: four Li-ion cells, open-circuit voltage against charge, sag, charge drawn."""

import pytest

from sbmb.params import load_params
from sbmb.sim.actuators import IdealSupply
from sbmb.control.actuator_model import cell_open_circuit_v
from sbmb.sim.battery import Battery, make_supply


def test_cell_voltage_runs_from_empty_to_full():
    assert cell_open_circuit_v(0.0) == 3.0 and cell_open_circuit_v(1.0) == 4.2
    assert 3.6 < cell_open_circuit_v(0.5) < 3.8  # the nominal 3.6-3.7 V plateau
    curve = [cell_open_circuit_v(k / 100) for k in range(101)]
    assert all(b > a for a, b in zip(curve, curve[1:]))
    assert cell_open_circuit_v(-0.5) == 3.0 and cell_open_circuit_v(2.0) == 4.2


def test_series_parallel_sets_voltage_resistance_and_capacity():
    b = Battery(cells_series=2, cells_parallel=2, cell_capacity_ah=2.0, cell_resistance_ohm=0.1,
                wiring_ohm=0.05, state_of_charge=1.0)
    assert b.open_circuit_v() == pytest.approx(8.4)
    assert b.resistance_ohm == pytest.approx(0.15) and b.capacity_ah == pytest.approx(4.0)
    four = Battery(cells_series=4, cells_parallel=1, cell_resistance_ohm=0.1, wiring_ohm=0.0,
                   state_of_charge=0.0)
    assert four.open_circuit_v() == pytest.approx(12.0) and four.resistance_ohm == pytest.approx(0.4)


def test_sag_under_load():
    b = Battery(state_of_charge=0.5)
    ocv = b.open_circuit_v()
    assert b.voltage_v(0.0) == pytest.approx(ocv)
    assert b.voltage_v(1.0) == pytest.approx(ocv - 0.15)
    assert b.voltage_v(-0.5) == pytest.approx(ocv + 0.075)  # the clamp diodes return current: it rises
    loaded = Battery(state_of_charge=0.5, load_w=3.0)
    v = loaded.voltage_v(1.0)
    assert v == pytest.approx(ocv - 0.15 * (1.0 + 3.0 / v), abs=1e-9)  # the electronics' power on top


def test_charge_is_drawn_down():
    b = Battery(cells_parallel=2, cell_capacity_ah=2.0, state_of_charge=0.5)
    ocv = b.open_circuit_v()
    for _ in range(360):
        b.voltage_v(1.0)
        b.advance(1.0, 1.0)  # 1 A for 6 minutes: 0.1 Ah of 4 Ah
    assert b.state_of_charge == pytest.approx(0.5 - 0.1 / 4.0)
    assert b.charge_drawn_ah == pytest.approx(0.1)
    assert b.open_circuit_v() < ocv


def test_configuration_chooses_the_supply():
    p = load_params()
    pack = make_supply(p)
    assert isinstance(pack, Battery) and pack.cells_series == p.battery.cells_series
    assert pack.state_of_charge == p.battery.state_of_charge
    ideal = make_supply(p.replace(battery__model="ideal"))
    assert isinstance(ideal, IdealSupply) and ideal.voltage_v(5.0) == p.actuator.supply_voltage_v
