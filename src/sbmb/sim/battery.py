"""The simulated bike's battery: Li-ion cells in series and parallel (pure Python).

Each cell is an open-circuit voltage that follows its state of charge (a typical Li-ion curve: 3.0 V
empty, about 3.7 V at half charge, 4.2 V full: sbmb.control.actuator_model.cell_open_circuit_v, which the
controller's belief shares) behind its internal resistance; the pack adds the wiring,
switch and connector resistance. Under a load of I amperes the pack's terminals sag to

    V = n_series * OCV(SOC) - I * (n_series * R_cell / n_parallel + R_wiring)

and the charge drawn lowers the state of charge (SOC -= I dt / (n_parallel * capacity)). A negative
current (the H-bridge's clamp diodes returning the motor's current during fast decay) charges it back.
Constant loads (the Pi and the other electronics behind their regulator) draw their power on top.

The supply protocol (docs/architecture.md): `voltage_v(current_a)` at the current drawn by the motor
drivers, `advance(dt_s, current_a)`, `current_dependent`.
"""

from sbmb.control.actuator_model import cell_open_circuit_v


class Battery:
    """A pack of cells_series x cells_parallel Li-ion cells.

    cell_capacity_ah [Ah], cell_resistance_ohm (DC internal resistance of one cell), wiring_ohm (pack
    wiring, switch, connectors), state_of_charge (initial, 0..1), load_w (constant power drawn by the
    electronics through their regulator, on top of the motor drivers' current).
    """

    # the board evaluates it at each step's draw; the draw changes with the commands
    current_dependent = False
    sags = True

    def __init__(self, cells_series=2, cells_parallel=2, cell_capacity_ah=2.0, cell_resistance_ohm=0.1,
                 wiring_ohm=0.05, state_of_charge=0.5, load_w=0.0):
        self.cells_series = cells_series
        self.cells_parallel = cells_parallel
        self.capacity_ah = cell_capacity_ah * cells_parallel
        self.resistance_ohm = cells_series * cell_resistance_ohm / cells_parallel + wiring_ohm
        self.state_of_charge = state_of_charge
        self.load_w = load_w
        self.charge_drawn_ah = 0.0
        self._ocv_soc, self._ocv = state_of_charge, cells_series * cell_open_circuit_v(state_of_charge)
        self.last_voltage_v = self._ocv
        self.min_voltage_v = self.last_voltage_v

    def open_circuit_v(self):
        """The pack's voltage with no load [V] (recomputed once the charge moved by 1e-4)."""
        if abs(self.state_of_charge - self._ocv_soc) > 1e-4:
            self._ocv_soc = self.state_of_charge
            self._ocv = self.cells_series * cell_open_circuit_v(self.state_of_charge)
        return self._ocv

    def load_current_a(self, voltage_v):
        """Current [A] the constant electronics load draws at the pack voltage voltage_v."""
        return self.load_w / voltage_v if voltage_v > 0.0 else 0.0

    def voltage_v(self, current_a):
        """Terminal voltage [V] while the drivers draw current_a [A] (and the electronics their power)."""
        ocv = self.open_circuit_v()
        v = ocv - current_a * self.resistance_ohm
        if self.load_w:
            # V = ocv - R (I + P / V): the positive root of V^2 - (ocv - R I) V + R P = 0.
            disc = v * v - 4.0 * self.resistance_ohm * self.load_w
            v = 0.5 * (v + disc ** 0.5) if disc > 0.0 else 0.5 * v
        self.last_voltage_v = v
        if v < self.min_voltage_v:
            self.min_voltage_v = v
        return v

    def advance(self, dt_s, current_a):
        """Draws current_a [A] (plus the electronics load) for dt_s [s] from the state of charge."""
        v = self.last_voltage_v
        total_a = current_a + (self.load_w / v if v > 0.0 else 0.0)  # load_current_a(v)
        drawn_ah = total_a * dt_s / 3600.0
        self.charge_drawn_ah += drawn_ah
        self.state_of_charge = min(1.0, max(0.0, self.state_of_charge - drawn_ah / self.capacity_ah))

    def report(self):
        return {"supply": "battery", "cells": "%dS%dP" % (self.cells_series, self.cells_parallel),
                "state_of_charge": self.state_of_charge, "charge_drawn_mah": 1000.0 * self.charge_drawn_ah,
                "min_voltage_v": self.min_voltage_v, "open_circuit_v": self.open_circuit_v()}


def make_supply(params):
    """The supply of a configuration: the [battery] pack, or with [battery] model = "ideal" a source of
    [actuator] supply_voltage_v that never sags."""
    b = params.battery
    if b.model == "ideal":
        from sbmb.sim.actuators import IdealSupply

        return IdealSupply(params.actuator.supply_voltage_v)
    return Battery(b.cells_series, b.cells_parallel, b.cell_capacity_ah, b.cell_resistance_ohm, b.wiring_ohm,
                   b.state_of_charge, b.load_w)
