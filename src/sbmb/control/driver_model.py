"""The motor drivers as the bike believes them (MicroPython-safe): what a command gives the motor, and
which command gives the voltage the controller wants. The reaction wheel's (`driver_model`) and the
drive motor's (`drive_driver_model`: the same formulas, its "wheel speed" the forward speed).

A command is what the loop speaks (sbmb.core.balance): a voltage of the ideal driver, PWM x
supply_voltage_v / pwm_max. Both directions take the wheel's speed relative to the frame, for the
back-EMF k_e w the motor turns against:

- `source(command_v, wheel_speed_rad_s)` -> (source_v, series_ohm): the Thevenin pair the motor sees,
  its mean current over a PWM period (source_v - k_e w) / (R + series_ohm) (the wheel-speed estimate
  integrates it);
- `command_v(terminal_v, wheel_speed_rad_s)`: the command whose mean current is the one a motor at
  terminal_v would draw, (terminal_v - k_e w) / R (the design model's input; the state feedback asks
  for it, so small commands are not lost in the driver's dead zone).

IdealDriverModel: the command is the terminal voltage (what every controller assumed before the driver
was modelled). L293DDriverModel: the configured PWM generator and L293D (sbmb.control.actuator_model,
the formulas the simulated board uses), fed by the believed supply: [battery]'s open-circuit voltage at
its configured state of charge (or [actuator] supply_voltage_v with [battery] model = "ideal"), without
its sag under load (at most 0.15 V on the shipped pack), the dead time and the PWM's update wait.
"""

from sbmb.control.actuator_model import (cell_open_circuit_v, chopper_mean_current, l293d_drops, L293DBridge,
                                         pwm_generator)
from sbmb.core.finite import clamp, is_finite


class IdealDriverModel:
    """A lossless driver: the command is the motor's terminal voltage, within +-voltage_max_v."""

    def __init__(self, voltage_max_v):
        self.voltage_max_v = voltage_max_v

    def source(self, command_v, wheel_speed_rad_s):
        return command_v, 0.0

    def command_v(self, terminal_v, wheel_speed_rad_s):
        return clamp(terminal_v, self.voltage_max_v)  # NaN stays NaN: the supervisor stops the motor


class L293DDriverModel:
    """A motor (resistance_ohm, inductance_h, k_e_v_s) on one L293D channel (bridge: an
    L293DBridge; generator: a PwmGenerator; decay "fast" | "slow") fed by supply_v [V]; commands are
    PWM x voltage_max_v / pwm_max."""

    def __init__(self, bridge, generator, decay, supply_v, voltage_max_v, pwm_max, resistance_ohm,
                 inductance_h, k_e_v_s):
        self.bridge = bridge
        self.generator = generator
        self.decay = decay
        self.supply_v = supply_v
        self.voltage_max_v = voltage_max_v
        self.pwm_max = pwm_max
        self.resistance_ohm = resistance_ohm
        self.inductance_h = inductance_h
        self.k_e_v_s = k_e_v_s
        self._duties = [generator.duty(step) for step in range(pwm_max + 1)]  # of each whole PWM step
        self._last_step = 0  # where command_v's search starts: the commands change little period to period
        self._slope = 0.0  # the current's growth per PWM step there [A]; 0: not known yet
        # The period mean of command_v's answer (its duty, the back-EMF in its direction, the mean current
        # and series resistance): the wheel-speed estimate asks source() for the same command at the same
        # back-EMF in that period.
        self._kept_duty = self._kept_emf = self._kept_mean = self._mean = None
        self._command = self._d = self._duty = self._circuit = None  # source()'s last command, its circuit

    def _step_current(self, step, d, back_emf_v):
        """The mean current [A] of PWM d x step (a whole step > 0) in the direction d, >= 0 (with its
        series resistance in _mean)."""
        duty = self._duties[step]
        on_v, on_ohm, off_v, off_ohm, series = self.bridge.circuit(duty, self.supply_v, self.resistance_ohm,
                                                                   self.decay)
        on_q, off_q, _ = chopper_mean_current(duty, self.generator.period_s, d * back_emf_v, on_v, on_ohm,
                                              off_v, off_ohm, self.inductance_h)  # the bridge's period_mean
        current = on_q + off_q
        self._mean = current, series
        return current

    def source(self, command_v, wheel_speed_rad_s):
        back_emf = self.k_e_v_s * wheel_speed_rad_s
        kept, self._kept_mean = self._kept_mean, None  # this period's only
        if command_v != self._command:  # its direction, duty and circuit: the speed estimate's steps ask
            self._command = command_v   # for one command several times a period
            pwm = command_v * self.pwm_max / self.voltage_max_v
            d = self._d = 1 if pwm > 0 else -1 if pwm < 0 else 0
            if d:
                duty = self._duty = self.generator.duty(d * pwm)
                self._circuit = self.bridge.circuit(duty, self.supply_v, self.resistance_ohm, self.decay)
        d = self._d
        if not d:
            current = series = 0.0  # outputs off: no current flows (fast decay) or the wheel coasts (slow)
        else:
            duty, emf = self._duty, d * back_emf
            if kept is None or duty != self._kept_duty or emf != self._kept_emf:
                on_v, on_ohm, off_v, off_ohm, series = self._circuit  # period_mean's, by parts
                on_q, off_q, _ = chopper_mean_current(duty, self.generator.period_s, emf, on_v, on_ohm,
                                                      off_v, off_ohm, self.inductance_h)
                current = d * (on_q + off_q)
            else:
                current, series = d * kept[0], kept[1]
        return back_emf + (self.resistance_ohm + series) * current, series

    def command_v(self, terminal_v, wheel_speed_rad_s):
        """The command of the whole PWM step whose mean current is closest to what terminal_v would draw
        (the full command when even that gives less)."""
        self._kept_mean = None
        if not is_finite(terminal_v):
            return terminal_v  # the supervisor stops the motor
        back_emf = self.k_e_v_s * wheel_speed_rad_s
        wanted = (terminal_v - back_emf) / self.resistance_ohm
        if wanted == 0.0:
            return 0.0
        d = 1 if wanted > 0.0 else -1
        wanted *= d

        # The whole step where the current crosses wanted: current(lo) <= wanted < current(hi = lo + 1),
        # unique as the current grows with the step. Found from the last answer by the current's slope
        # per step there (it is nearly linear in the step: two or three evaluations), then interpolating
        # inside the bracket, and by doubling or bisection where that is slow.
        top = self.pwm_max
        slope = self._slope
        lo = hi = None
        c = min(self._last_step, top - 1)
        tries = 0
        while True:
            # the mean current of PWM d x c in the direction d: >= 0, growing with c
            i_c = self._step_current(c, d, back_emf) if c else 0.0
            tries += 1
            if i_c <= wanted:
                if c == top:
                    self._last_step = top
                    return d * self.voltage_max_v
                lo, i_lo, mean_lo = c, i_c, self._mean if c else None
            else:
                hi, i_hi, mean_hi = c, i_c, self._mean
            if hi is None:  # jumps capped at top before int(): a huge command gives an infinite one
                jump = int(min((wanted - i_lo) / slope, top)) if slope and tries < 4 else 1 << tries
                c = min(top, lo + max(1, jump))
            elif lo is None:
                jump = int(min((i_hi - wanted) / slope, top)) + 1 if slope and tries < 4 else 1 << tries
                c = max(0, hi - max(1, jump))
            elif hi - lo > 1:
                c = lo + int((wanted - i_lo) / (i_hi - i_lo) * (hi - lo)) if tries < 6 else (lo + hi) // 2
                c = min(max(c, lo + 1), hi - 1)
            else:
                break
        self._slope = i_hi - i_lo
        step = lo if wanted - i_lo <= i_hi - wanted else hi
        self._last_step = step
        self._kept_mean = mean_lo if step == lo else mean_hi
        self._kept_duty, self._kept_emf = self._duties[step], d * back_emf
        return d * step * self.voltage_max_v / self.pwm_max


def believed_supply_v(params):
    """The supply voltage [V] the bike believes: [battery]'s open-circuit voltage at its configured state
    of charge, or [actuator] supply_voltage_v with [battery] model = "ideal"."""
    a, b = params.actuator, params.battery
    return (a.supply_voltage_v if b.model == "ideal"
            else b.cells_series * cell_open_circuit_v(b.state_of_charge))


def _model(params, resistance_ohm, inductance_h, k_e):
    a = params.actuator
    if a.driver == "ideal":
        return IdealDriverModel(a.supply_voltage_v)
    return L293DDriverModel(L293DBridge(l293d_drops(params)), pwm_generator(params), a.decay,
                            believed_supply_v(params),
                            a.supply_voltage_v, a.pwm_max, resistance_ohm, inductance_h, k_e)


def driver_model(params):
    """The wheel's driver model of a configuration's [actuator] (and [battery]) section."""
    from sbmb.control.plant_constants import PlantConstants

    c = PlantConstants(params)
    return _model(params, c.resistance_ohm, c.inductance_h, c.k_e_v_s)


def drive_driver_model(params, drive):
    """The drive motor's driver model (the other channel of the same L293D and supply): drive is a
    sbmb.control.drive.DriveConstants; its "wheel speed" is the forward speed [m/s], its back-EMF
    k_v_s / wheel_radius_m per m/s; no inductance (the riding model's drive has none)."""
    return _model(params, drive.resistance_ohm, 0.0, drive.k_v_s / drive.wheel_radius_m)
