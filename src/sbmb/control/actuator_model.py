"""What a PWM command becomes at the motor, averaged over one PWM period (pure Python, MicroPython-safe).

The one place for the actuator's steady-state output: the simulated board builds the truth from it
(sbmb.sim.actuators and sbmb.sim.battery add time, dead time, heat and the battery's charge around it),
and the controller its belief (sbmb.control.driver_model: what the motor really got, and the PWM that
gives the voltage it wants).

- PwmGenerator: the duty a board makes of an integer command (its counter's resolution) and when a new
  duty takes effect; `pwm_generator(params)` checks [actuator] pwm_frequency_hz against what it makes.
- L293DBridge: the L293D's output drops (datasheet figures at DATASHEET_CURRENT_A, each growing by
  slope_ohm per ampere) and `period_mean`, the motor's mean current over one PWM period through it.
- chopper_mean_current: the periodic steady state of a pulsed R-L motor with back-EMF.
- cell_open_circuit_v: a Li-ion cell's open-circuit voltage against its state of charge.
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

# Open-circuit voltage of one Li-ion (NMC/LCO 18650-type) cell [V] against its state of charge [0..1]:
# the shape of the usual discharge curves at a low rate (a steep knee below 10 %, a plateau 3.6-3.9 V).
OCV_CURVE = (
    (0.00, 3.00), (0.05, 3.30), (0.10, 3.45), (0.20, 3.56), (0.30, 3.63), (0.40, 3.68),
    (0.50, 3.73), (0.60, 3.79), (0.70, 3.87), (0.80, 3.96), (0.90, 4.07), (1.00, 4.20),
)


def cell_open_circuit_v(soc):
    """Open-circuit voltage [V] of one cell at state of charge soc (clamped to 0..1), interpolated."""
    soc = min(1.0, max(0.0, soc))
    for (s0, v0), (s1, v1) in zip(OCV_CURVE, OCV_CURVE[1:]):
        if soc <= s1:
            return v0 + (v1 - v0) * (soc - s0) / (s1 - s0)
    return OCV_CURVE[-1][1]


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
    if inductance_h <= 0.0:
        return duty * i_on, 0.0, i_on
    t_on, t_off = duty * period_s, (1.0 - duty) * period_s
    i_off = (-off_v - back_emf_v) / off_ohm  # where it heads between pulses (< 0: it decays to zero)
    tau_on, tau_off = inductance_h / on_ohm, inductance_h / off_ohm
    a, b = math.exp(-t_on / tau_on), math.exp(-t_off / tau_off)
    # Discontinuous: from zero, up during the pulse, down to zero before the next one.
    peak = i_on * (1.0 - a)
    if i_off < 0.0:
        t_zero = tau_off * math.log((peak - i_off) / -i_off)
        if t_zero <= t_off:
            # integral of I_inf + (i0 - I_inf) e^(-t/tau): I_inf t + tau (i0 - i1)
            on_q = i_on * t_on - tau_on * peak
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


def pwm_generator(params):
    """The PwmGenerator of [actuator] pwm_generator / pwm_frequency_hz, checked against what it can make."""
    from sbmb.errors import ConfigError

    a = params.actuator
    kind, f = a.pwm_generator, a.pwm_frequency_hz
    where = "%s: actuator.pwm_frequency_hz = %r" % (params.source, f)
    if kind in ("nano-fast", "nano-phase-correct"):
        made = nano_frequencies_hz(kind)
        if not any(abs(f - m) <= 1e-3 * m for m in made):
            raise ConfigError("%s: a %s timer at 16 MHz makes %s Hz"
                              % (where, kind, ", ".join("%.6g" % m for m in made)))
    elif kind == "gpiozero" and not 0.1 <= f <= 10000.0:
        raise ConfigError("%s: lgpio's software PWM runs at 0.1 ... 10000 Hz" % where)
    elif kind == "pi-hardware" and f > PI_PWM_CLOCK_HZ / a.pwm_max:
        raise ConfigError("%s: above %.0f Hz the Pi's 10 MHz PWM clock has fewer steps than pwm_max"
                          % (where, PI_PWM_CLOCK_HZ / a.pwm_max))
    return PwmGenerator(kind, f, a.pwm_max)


class L293DBridge:
    """The L293D's outputs, driven as sbmb's boards drive it: PWM on the enable pin, direction on the
    inputs. drops: dict with high_side_v, low_side_v, clamp_diode_v (the source and sink saturation
    voltages and the clamp diodes' forward voltage at DATASHEET_CURRENT_A [V]) and slope_ohm (how much
    each grows per ampere)."""

    def __init__(self, drops):
        slope = drops["slope_ohm"]
        self.slope_ohm = slope
        self.high_side_v0 = drops["high_side_v"] - slope * DATASHEET_CURRENT_A  # drop at zero current
        self.low_side_v0 = drops["low_side_v"] - slope * DATASHEET_CURRENT_A
        self.diode_v0 = drops["clamp_diode_v"] - slope * DATASHEET_CURRENT_A

    def high_side_drop_v(self, current_a):
        """Source (high-side) saturation voltage [V] at current_a [A] (>= 0)."""
        return self.high_side_v0 + self.slope_ohm * current_a

    def low_side_drop_v(self, current_a):
        return self.low_side_v0 + self.slope_ohm * current_a

    def clamp_diode_v(self, current_a):
        return self.diode_v0 + self.slope_ohm * current_a

    def circuit(self, duty, supply_v, motor_resistance_ohm, decay):
        """What the motor sees at this duty whatever its back-EMF: (on_v, on_ohm, off_v, off_ohm) as
        chopper_mean_current takes them, and the series resistance [ohm] the drops add around it."""
        s = self.slope_ohm
        if decay == "fast":
            off_v, off_extra_ohm = supply_v + 2.0 * self.diode_v0, 2.0 * s
        else:
            off_v, off_extra_ohm = self.low_side_v0 + self.diode_v0, 2.0 * s
        on_v = supply_v - self.high_side_v0 - self.low_side_v0
        series = 2.0 * s if duty >= 1.0 else duty * 2.0 * s + (1.0 - duty) * off_extra_ohm
        return on_v, motor_resistance_ohm + 2.0 * s, off_v, motor_resistance_ohm + off_extra_ohm, series

    def period_mean(self, duty, period_s, back_emf_v, supply_v, motor_resistance_ohm, inductance_h, decay):
        """The motor's mean current over one PWM period at this duty, in the driven direction, with the
        back-EMF back_emf_v [V] in that direction: (on_a, off_a, peak_a) as chopper_mean_current, the
        series resistance [ohm] the drops add around it, and the voltage the circuit sees between pulses
        ("fast" decay: outputs off, the clamp diodes to the supply and ground, -(supply + 2 diodes);
        "slow": both low sides on, one sink transistor and one clamp diode)."""
        on_v, on_ohm, off_v, off_ohm, series = self.circuit(duty, supply_v, motor_resistance_ohm, decay)
        on_q, off_q, peak = chopper_mean_current(duty, period_s, back_emf_v, on_v, on_ohm, off_v, off_ohm,
                                                 inductance_h)
        return on_q, off_q, peak, series, off_v


def l293d_drops(params):
    """The L293DBridge drops of a configuration's [actuator] section."""
    a = params.actuator
    return {"high_side_v": a.high_side_drop_v, "low_side_v": a.low_side_drop_v,
            "clamp_diode_v": a.clamp_diode_v, "slope_ohm": a.drop_slope_ohm}
