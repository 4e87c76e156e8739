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
  the average over one PWM period of the motor current in periodic steady state (`chopper_mean_current`):
  while the pulse is on, the supply minus the source (high-side) and sink (low-side) saturation drops;
  between pulses the outputs are off and the winding's current returns to the supply through the clamp
  diodes ("fast decay", -(supply + 2 diode drops) across the motor) until it reaches zero. With the motor's
  L/R of about 0.3 ms, a PWM period of 1-2 ms lets the current fall to zero in every period
  (discontinuous conduction): then the average current is far from duty x (supply - back-EMF) / R.
  Dead time on a reversal, the PWM register's update at the next period start, and the chip's junction
  temperature with thermal shutdown and recovery are modelled in time.
"""

import math

# The L293D datasheet gives its output saturation and clamp-diode voltages at this current (TI SLRS008,
# ST L293D: VCE(sat)H 1.4 V typ / 1.8 V max, VCE(sat)L 1.2 V typ / 1.8 V max, VOKH/VOKL 1.3 V, at 0.6 A).
DATASHEET_CURRENT_A = 0.6

# PWM generators: how the board turns the integer command into a switching waveform.
PI_PWM_CLOCK_HZ = 10e6  # the Pi's PWM block as the kernel's device tree clocks it (100 ns steps)
NANO_CLOCK_HZ = 16e6
NANO_PRESCALERS = (1, 8, 32, 64, 128, 256, 1024)  # Timer2 has them all; Timer0/1 lack 32 and 128
PWM_GENERATORS = ("pi-hardware", "gpiozero", "nano-fast", "nano-phase-correct")
DECAY_MODES = ("fast", "slow")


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


def chopper_mean_current(duty, period_s, back_emf_v, on_v, on_ohm, off_v, off_ohm, inductance_h):
    """Average motor current over one PWM period in periodic steady state, split by phase.

    The circuit (motor winding resistance included in on_ohm and off_ohm, inductance inductance_h [H],
    back-EMF back_emf_v [V], constant over the period): during the pulse (duty x period_s) the source
    on_v [V] through on_ohm; between pulses the source -off_v through off_ohm while the current flows.
    The current never reverses (each phase conducts one way only: the bridge's transistors source or
    sink, the clamp diodes return). Returns (on_a, off_a, peak_a): the contributions of each phase to
    the period's mean current [A] (their sum is the mean) and the current at the end of the pulse.
    """
    if duty <= 0.0:
        return 0.0, 0.0, 0.0
    i_on = (on_v - back_emf_v) / on_ohm  # where the current heads during the pulse
    if duty >= 1.0:
        i = max(0.0, i_on)
        return i, 0.0, i
    if i_on <= 0.0:
        return 0.0, 0.0, 0.0  # the back-EMF exceeds the pulse's voltage: no current starts
    t_on, t_off = duty * period_s, (1.0 - duty) * period_s
    i_off = (-off_v - back_emf_v) / off_ohm  # where it heads between pulses (< 0: it decays to zero)
    if inductance_h <= 0.0:
        return duty * i_on, 0.0, i_on
    tau_on, tau_off = inductance_h / on_ohm, inductance_h / off_ohm
    a, b = math.exp(-t_on / tau_on), math.exp(-t_off / tau_off)
    # Discontinuous: from zero, up during the pulse, down to zero before the next one.
    peak = i_on * (1.0 - a)
    if i_off < 0.0:
        t_zero = tau_off * math.log((peak - i_off) / -i_off)
        if t_zero <= t_off:
            on_q = i_on * t_on - tau_on * peak  # integral of I_inf + (i0 - I_inf) e^(-t/tau): I_inf t + tau (i0 - i1)
            off_q = i_off * t_zero + tau_off * peak
            return on_q / period_s, off_q / period_s, peak
    # Continuous: the current at the pulse's start is the fixed point of the period's map.
    i0 = (i_off * (1.0 - b) + b * i_on * (1.0 - a)) / (1.0 - a * b)
    i1 = i_on + (i0 - i_on) * a
    on_q = i_on * t_on + tau_on * (i0 - i1)
    off_q = i_off * t_off + tau_off * (i1 - i0)
    return on_q / period_s, off_q / period_s, i1


class PwmGenerator:
    """The PWM a board makes: `period_s`, `duty(pwm)` for a command 0..pwm_max (the resolution of its
    counter), and `next_update_s(t)`: a new duty takes effect at the next period start (the compare
    registers of the Pi's PWM block and of the AVR timers are double-buffered; lgpio starts its next
    period with the new pulse).

    pi-hardware: sysfs PWM, duty rounded to ns by sbmb.hal.sysfs_pwm, then to the block's 100 ns clock.
    gpiozero:    lgpio's software PWM (0.1 Hz-10 kHz), pulse in whole microseconds.
    nano-fast:   AVR 8-bit fast PWM (the bridge firmware's Timer2, analogWrite's Timer0): (OCR + 1) / 256,
                 0 with the output disconnected; 16 MHz / (prescaler x 256).
    nano-phase-correct: AVR 8-bit phase-correct PWM (analogWrite on Timer1/Timer2): OCR / 255;
                 16 MHz / (prescaler x 510).
    """

    def __init__(self, kind, frequency_hz, pwm_max):
        self.kind = kind
        self.pwm_max = pwm_max
        self.frequency_hz = frequency_hz
        self.period_s = 1.0 / frequency_hz
        if kind == "pi-hardware":
            self._period_ns = int(round(1e9 / frequency_hz))
            self._counts = int(round(self._period_ns * PI_PWM_CLOCK_HZ / 1e9))
        elif kind == "gpiozero":
            self._counts = int(round(1e6 / frequency_hz))  # period in whole microseconds
        elif kind not in ("nano-fast", "nano-phase-correct"):
            raise ValueError("unknown PWM generator %r (known: %s)" % (kind, ", ".join(PWM_GENERATORS)))

    def duty(self, pwm):
        """Fraction of the period the pulse is on for a command 0..pwm_max."""
        fraction = min(1.0, max(0.0, pwm / self.pwm_max))
        if self.kind == "pi-hardware":
            duty_ns = int(round(fraction * self._period_ns))
            return min(self._counts, int(round(duty_ns * PI_PWM_CLOCK_HZ / 1e9))) / self._counts
        if self.kind == "gpiozero":
            return int(round(fraction * self._counts)) / self._counts
        ocr = int(round(fraction * 255))
        if ocr == 0:
            return 0.0
        return (ocr + 1) / 256.0 if self.kind == "nano-fast" else ocr / 255.0

    def next_update_s(self, t_s):
        """The first period start at or after t_s [s]. The generator's clock is its own: its periods
        start half a period off the loop's ticks (the mean wait of a random phase)."""
        n = math.ceil(t_s / self.period_s - 0.5 - 1e-9)
        return (n + 0.5) * self.period_s


def nano_frequencies_hz(kind):
    """The PWM frequencies an AVR timer at 16 MHz makes in this mode (one per prescaler)."""
    steps = 256 if kind == "nano-fast" else 510
    return tuple(NANO_CLOCK_HZ / (p * steps) for p in NANO_PRESCALERS)


class L293DChip:
    """One L293D: two channels sharing a die. Junction temperature from the dissipation of both channels
    and the quiescent power through the package's thermal resistance (first order); above
    shutdown_temp_c every output turns off until the die has cooled to recovery_temp_c.

    drops: dict with high_side_v, low_side_v, clamp_diode_v (each at DATASHEET_CURRENT_A) and slope_ohm
    (how much each grows per ampere); limits: continuous_a, peak_a (the ratings, for the report).
    """

    def __init__(self, drops, thermal_resistance_c_per_w, thermal_time_constant_s, shutdown_temp_c,
                 recovery_temp_c, ambient_temp_c, quiescent_w, continuous_a, peak_a):
        slope = drops["slope_ohm"]
        self.slope_ohm = slope
        self.high_side_v0 = drops["high_side_v"] - slope * DATASHEET_CURRENT_A  # drop at zero current
        self.low_side_v0 = drops["low_side_v"] - slope * DATASHEET_CURRENT_A
        self.diode_v0 = drops["clamp_diode_v"] - slope * DATASHEET_CURRENT_A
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

    def high_side_drop_v(self, current_a):
        """Source (high-side) saturation voltage [V] at current_a [A] (>= 0)."""
        return self.high_side_v0 + self.slope_ohm * current_a

    def low_side_drop_v(self, current_a):
        return self.low_side_v0 + self.slope_ohm * current_a

    def clamp_diode_v(self, current_a):
        return self.diode_v0 + self.slope_ohm * current_a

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
        self.temperature_c = steady + (self.temperature_c - steady) * math.exp(-dt_s / self.thermal_time_constant_s)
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
        """(source_v, series_ohm) held over the next step, given the motor current [A] and back-EMF [V] now."""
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
        s = chip.slope_ohm
        if self.decay == "fast":  # outputs off between pulses: clamp diodes to the supply and ground
            off_v, off_extra_ohm = supply_v + 2.0 * chip.diode_v0, 2.0 * s
        else:  # both low sides on between pulses: one sink transistor and one clamp diode to ground
            off_v, off_extra_ohm = chip.low_side_v0 + chip.diode_v0, 2.0 * s
        on_v = supply_v - chip.high_side_v0 - chip.low_side_v0
        on_q, off_q, peak = chopper_mean_current(duty, self.generator.period_s, d * back_emf, on_v, r_m + 2.0 * s,
                                                 off_v, r_m + off_extra_ohm, self.motor_inductance_h)
        mean = on_q + off_q
        series = 2.0 * s if duty >= 1.0 else duty * 2.0 * s + (1.0 - duty) * off_extra_ohm
        source = back_emf + (r_m + series) * d * mean
        self._source_v, self._series_ohm = source, series
        self.current_a = d * mean
        self.applied_voltage_v = back_emf + r_m * self.current_a  # mean terminal voltage (L di/dt averages out)
        self.supply_current_a = on_q - (off_q if self.decay == "fast" else 0.0)
        self.power_w = self._dissipation_w(duty, on_q, off_q, off_v - (supply_v if self.decay == "fast" else 0.0))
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
        ScheduledOutput.advance(self, dt_s)
        if abs(self.current_a) > self.chip.continuous_a:
            self.overload_s += dt_s
        self.chip.heat(self, dt_s)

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
        {"high_side_v": a.high_side_drop_v, "low_side_v": a.low_side_drop_v, "clamp_diode_v": a.clamp_diode_v,
         "slope_ohm": a.drop_slope_ohm},
        a.thermal_resistance_c_per_w, a.thermal_time_constant_s, a.shutdown_temp_c, a.recovery_temp_c,
        a.ambient_temp_c, a.quiescent_w, a.continuous_current_a, a.peak_current_a)
    dead_s = a.dead_time_us * 1e-6
    wheel = chip.channel(c.resistance_ohm, c.inductance_h, pwm_generator(params), dead_s, a.decay)
    drive = chip.channel(_drive_resistance_ohm(params), 0.0, pwm_generator(params), dead_s, a.decay)
    return wheel, drive


def _drive_resistance_ohm(params):
    """The drive motor's winding (the riding model's, sbmb.control.drive; without inductance)."""
    d = params.drive
    return d.nominal_voltage_v / d.stall_current_a


def pwm_generator(params):
    """The PwmGenerator of [actuator] pwm_generator / pwm_frequency_hz, checked against what it can make."""
    from sbmb.errors import ConfigError

    a = params.actuator
    kind, f = a.pwm_generator, a.pwm_frequency_hz
    where = "%s: actuator.pwm_frequency_hz = %r" % (params.source, f)
    if kind in ("nano-fast", "nano-phase-correct"):
        made = nano_frequencies_hz(kind)
        if not any(abs(f - m) <= 1e-3 * m for m in made):
            raise ConfigError("%s: a %s timer at 16 MHz makes %s Hz" % (where, kind, ", ".join("%.6g" % m for m in made)))
    elif kind == "gpiozero" and not 0.1 <= f <= 10000.0:
        raise ConfigError("%s: lgpio's software PWM runs at 0.1 ... 10000 Hz" % where)
    elif kind == "pi-hardware" and f > PI_PWM_CLOCK_HZ / a.pwm_max:
        raise ConfigError("%s: above %.0f Hz the Pi's 10 MHz PWM clock has fewer steps than pwm_max"
                          % (where, PI_PWM_CLOCK_HZ / a.pwm_max))
    return PwmGenerator(kind, f, a.pwm_max)
