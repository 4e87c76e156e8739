"""What the simulated board's outputs become at the motors and the plant (pure Python).

A motor driver turns the signed PWM a pin was given into the source the motor sees: a Thevenin pair
(source voltage [V], series resistance [ohm]), so the motor's terminal voltage is
source_v - series_ohm * current. The plant solves its circuit with its winding resistance plus
series_ohm, so a drop that grows linearly with the current is exact within a physics step. The board
evaluates every driver at each physics step from the plant's present current and the supply's voltage,
and holds the result over the step (zero-order hold). Drivers and supplies whose output does not depend
on the current say so (`current_dependent = False`): the board then holds them over a whole loop
period and the plant integrates it in one call, which is what keeps the ideal simulation fast.

Drivers also report `supply_current_a` (what they draw from the supply over the step), `advance(dt_s)`
(time passing: thermal state, scheduled changes) and `next_event_s` (the time of their next scheduled
output change, or None), at which the board splits its physics steps.

- IdealDriver: the average output is pwm / pwm_max of the supply, whatever the current.
- L293DChannel: one H-bridge channel of an L293D (two half-H drivers), driven as sbmb's boards drive
  it: PWM on the enable pin, direction on the inputs (sbmb.hal.l293d, the bridge firmware). The model is
  the average over one PWM period of the motor current in periodic steady state (the formulas the
  controller's belief shares, sbmb.control.actuator_model: `L293DBridge.period_mean`):
  while the pulse is on, the supply minus the source (high-side) and sink (low-side) saturation drops;
  between pulses the outputs are off and the winding's current returns to the supply through the clamp
  diodes ("fast decay", -(supply + 2 diode drops) across the motor) until it reaches zero. With the motor's
  L/R of about 0.3 ms, a PWM period of 1-2 ms lets the current fall to zero in every period
  (discontinuous conduction): then the average current is far from duty x (supply - back-EMF) / R.
  Dead time on a reversal, the PWM register's update at the next period start, and the chip's junction
  temperature with thermal shutdown and recovery are modelled in time.

The PWM generators (`pwm_generator(params)`) are sbmb.control.actuator_model's.
"""

import math

from sbmb.control.actuator_model import DECAY_MODES, L293DBridge, l293d_drops, pwm_generator

class ScheduledOutput:
    """Time and scheduled changes of a driver's outputs: `t_s` follows `advance(dt_s)` (the board's
    physics time), changes wait in time order until due (`next_event_s`)."""

    def __init__(self):
        self.t_s = 0.0
        self._pending = []  # (t_s, state) in time order

    @property
    def next_event_s(self):
        return self._pending[0][0] if self._pending else None

    def actuation_time_s(self):
        """When the last command reaches the outputs [s]."""
        return self._pending[-1][0] if self._pending else self.t_s

    def _schedule(self, t_s, state):
        """state from t_s on; pending changes at or after t_s are superseded."""
        self._pending = [p for p in self._pending if p[0] < t_s - 1e-12]
        self._pending.append((t_s, state))

    def _due(self):
        """The latest state that is due now, or None."""
        state = None
        while self._pending and self._pending[0][0] <= self.t_s + 1e-9:
            state = self._pending.pop(0)[1]
        return state

    def advance(self, dt_s):
        self.t_s += dt_s


class IdealDriver(ScheduledOutput):
    """An H-bridge without losses: the average output is pwm / pwm_max of the supply, whatever the current."""

    current_dependent = False

    def __init__(self, pwm_max):
        ScheduledOutput.__init__(self)
        self.pwm_max = pwm_max
        self.pwm = 0  # the last command
        self._pwm_out = 0  # at the outputs
        self.applied_voltage_v = 0.0
        self.supply_current_a = 0.0

    def command(self, pwm, delay_s=0.0):
        """The signed PWM [-pwm_max, pwm_max] the board's pin was given now; it reaches the outputs
        after delay_s [s] (a serial link, a latency study)."""
        self.pwm = pwm
        self._schedule(self.t_s + delay_s, pwm)

    def output(self, current_a, supply_v, back_emf_v=None):
        """(source_v, series_ohm) held over the next step, given the motor current now [A]."""
        due = self._due()
        if due is not None:
            self._pwm_out = due
        fraction = self._pwm_out / self.pwm_max
        self.applied_voltage_v = fraction * supply_v
        self.supply_current_a = fraction * current_a  # a lossless switch: the supply's power is the motor's
        return self.applied_voltage_v, 0.0

    def report(self):
        return {"driver": "ideal"}


class IdealSupply:
    """A supply whose voltage never sags."""

    current_dependent = False
    sags = False

    def __init__(self, voltage_v):
        self.nominal_voltage_v = voltage_v

    def voltage_v(self, current_a):
        return self.nominal_voltage_v

    def advance(self, dt_s, current_a):
        """Nothing to deplete."""

    def report(self):
        return {"supply": "ideal", "voltage_v": self.nominal_voltage_v}


class L293DChip(L293DBridge):
    """One L293D: two channels sharing a die, with the drops of L293DBridge. Junction temperature from
    the dissipation of both channels and the quiescent power through the package's thermal resistance
    (first order); above shutdown_temp_c every output turns off until the die has cooled to
    recovery_temp_c. limits: continuous_a, peak_a (the ratings, for the report).
    """

    def __init__(self, drops, thermal_resistance_c_per_w, thermal_time_constant_s, shutdown_temp_c,
                 recovery_temp_c, ambient_temp_c, quiescent_w, continuous_a, peak_a):
        L293DBridge.__init__(self, drops)
        self.thermal_resistance_c_per_w = thermal_resistance_c_per_w
        self.thermal_time_constant_s = thermal_time_constant_s
        self.shutdown_temp_c = shutdown_temp_c
        self.recovery_temp_c = recovery_temp_c
        self.ambient_temp_c = ambient_temp_c
        self.quiescent_w = quiescent_w
        self.continuous_a = continuous_a
        self.peak_a = peak_a
        self.temperature_c = ambient_temp_c
        self.max_temperature_c = ambient_temp_c
        self.shut_down = False
        self.shutdowns = 0
        self.channels = []

    def channel(self, motor_resistance_ohm, motor_inductance_h, generator, dead_time_s=0.0, decay="fast"):
        ch = L293DChannel(self, motor_resistance_ohm, motor_inductance_h, generator, dead_time_s, decay)
        self.channels.append(ch)
        return ch

    def heat(self, channel, dt_s):
        """Integrates the junction temperature over dt_s; done once per step, by the first channel."""
        if channel is not self.channels[0]:
            return
        power = 0
        for ch in self.channels:
            power += ch.power_w
        power = self.quiescent_w + power
        steady = self.ambient_temp_c + self.thermal_resistance_c_per_w * power
        self.temperature_c = (steady + (self.temperature_c
                                        - steady) * math.exp(-dt_s / self.thermal_time_constant_s))
        self.max_temperature_c = max(self.max_temperature_c, self.temperature_c)
        if not self.shut_down and self.temperature_c >= self.shutdown_temp_c:
            self.shut_down = True
            self.shutdowns += 1
        elif self.shut_down and self.temperature_c <= self.recovery_temp_c:
            self.shut_down = False


class L293DChannel(ScheduledOutput):
    """One motor on an L293D (EN = PWM, 1A/2A = direction), averaged over the PWM period.

    `output` wants the motor's back-EMF; a board that cannot give it passes None and the driver takes it
    from the current and the source it last gave (E = source - (R + series) i: exact for a plant whose
    current follows its source at once). The pair it returns is exact at that back-EMF and follows the
    average's slope around it; the back-EMF moves by millivolts over a loop period, so it is held over
    whole periods (current_dependent False) and re-evaluated at every scheduled change.
    """

    current_dependent = False

    def __init__(self, chip, motor_resistance_ohm, motor_inductance_h, generator, dead_time_s, decay):
        if decay not in DECAY_MODES:
            raise ValueError("unknown decay %r (known: %s)" % (decay, ", ".join(DECAY_MODES)))
        ScheduledOutput.__init__(self)
        self.chip = chip
        self.motor_resistance_ohm = motor_resistance_ohm
        self.motor_inductance_h = motor_inductance_h
        self.generator = generator
        self.dead_time_s = dead_time_s
        self.decay = decay
        self.pwm = 0  # the last command
        self.direction = 0  # at the pins now: +1, -1, 0 (outputs off)
        self.duty = 0.0
        self._off_until_s = -1.0  # end of a dead time in progress
        self._source_v = 0.0
        self._series_ohm = 0.0
        self.applied_voltage_v = 0.0
        self.current_a = 0.0
        self.supply_current_a = 0.0
        self.power_w = 0.0
        self.peak_current_a = 0.0
        self.overload_s = 0.0  # time with the mean current above the continuous rating

    def command(self, pwm, delay_s=0.0):
        """The signed PWM the board's pin was given now; it reaches the outputs after delay_s [s] (a
        serial link), at the next PWM period start, after the dead time when the direction reverses."""
        self.pwm = pwm
        generator = self.generator
        t = generator.next_update_s(self.t_s + delay_s)
        self._pending = [p for p in self._pending if p[0] < t - 1e-12]
        direction = (pwm > 0) - (pwm < 0)
        duty = generator.duty(abs(pwm)) if direction else 0.0
        before = self._pending[-1][1][0] if self._pending else self.direction
        if direction and before and direction != before and self.dead_time_s > 0.0:
            self._schedule(t, (0, 0.0))
            self._off_until_s = t + self.dead_time_s
            t = generator.next_update_s(self._off_until_s)
        elif direction and t < self._off_until_s:
            t = generator.next_update_s(self._off_until_s)
        self._schedule(t, (direction, duty))

    def output(self, current_a, supply_v, back_emf_v=None):
        """(source_v, series_ohm) held over the next step, given the motor current [A] and back-EMF [V]
        now."""
        pending = self._pending
        if pending and pending[0][0] <= self.t_s + 1e-9:
            self.direction, self.duty = self._due()
        if not self.direction and not current_a and not self._source_v:  # idle: nothing flows, nothing heats
            self.applied_voltage_v = self.supply_current_a = self.power_w = self.current_a = 0.0
            return 0.0, 0.0
        chip, r_m = self.chip, self.motor_resistance_ohm
        back_emf = self._source_v - (r_m + self._series_ohm) * current_a if back_emf_v is None else back_emf_v
        d = self.direction if not chip.shut_down else 0
        duty = self.duty if d else 0.0
        on_q, off_q, peak, series, off_v = chip.period_mean(duty, self.generator.period_s, d * back_emf,
                                                            supply_v, r_m,
                                                            self.motor_inductance_h, self.decay)
        mean = on_q + off_q
        source = back_emf + (r_m + series) * d * mean
        self._source_v, self._series_ohm = source, series
        self.current_a = d * mean
        # mean terminal voltage (L di/dt averages out)
        self.applied_voltage_v = back_emf + r_m * self.current_a
        self.supply_current_a = on_q - (off_q if self.decay == "fast" else 0.0)
        self.power_w = self._dissipation_w(duty, on_q, off_q,
                                           off_v - (supply_v if self.decay == "fast" else 0.0))
        self.peak_current_a = max(self.peak_current_a, peak)
        return source, series

    def _dissipation_w(self, duty, on_q, off_q, off_drop_v0):
        """Chip power [W]: the saturation drops while pulsing, the clamp path between pulses, at each
        phase's mean current."""
        chip, s = self.chip, self.chip.slope_ohm
        p = 0.0
        if on_q > 0.0:
            i = on_q / duty
            p += on_q * (chip.high_side_v0 + chip.low_side_v0 + 2.0 * s * i)
        if off_q > 0.0:
            i = off_q / (1.0 - duty)
            p += off_q * (off_drop_v0 + 2.0 * s * i)
        return p

    def advance(self, dt_s):
        self.t_s += dt_s  # ScheduledOutput.advance
        chip = self.chip
        if abs(self.current_a) > chip.continuous_a:
            self.overload_s += dt_s
        if chip.channels[0] is self:  # the chip's heat is integrated once per step, by its first channel
            chip.heat(self, dt_s)

    def report(self):
        chip = self.chip
        return {"driver": "l293d", "peak_current_a": self.peak_current_a, "overload_s": self.overload_s,
                "continuous_rating_a": chip.continuous_a, "peak_rating_a": chip.peak_a,
                "max_junction_temp_c": chip.max_temperature_c, "thermal_shutdowns": chip.shutdowns}


def motor_drivers(params):
    """(wheel_driver, drive_driver) of a configuration's [actuator] section: ideal, or both motors on
    the two channels of one L293D (as the Pi and the bridge boards wire them)."""
    a = params.actuator
    if a.driver == "ideal":
        return IdealDriver(a.pwm_max), IdealDriver(a.pwm_max)
    from sbmb.control.plant_constants import PlantConstants

    c = PlantConstants(params)
    chip = L293DChip(
        l293d_drops(params), a.thermal_resistance_c_per_w, a.thermal_time_constant_s, a.shutdown_temp_c,
        a.recovery_temp_c, a.ambient_temp_c, a.quiescent_w, a.continuous_current_a, a.peak_current_a)
    dead_s = a.dead_time_us * 1e-6
    wheel = chip.channel(c.resistance_ohm, c.inductance_h, pwm_generator(params), dead_s, a.decay)
    drive = chip.channel(_drive_resistance_ohm(params), 0.0, pwm_generator(params), dead_s, a.decay)
    return wheel, drive


def _drive_resistance_ohm(params):
    """The drive motor's winding (the riding model's, sbmb.control.drive; without inductance)."""
    d = params.drive
    return d.nominal_voltage_v / d.stall_current_a
