"""The bike's forward speed [m/s] from the drive motor's model and, when fitted, a rear-wheel pulse
sensor (MicroPython-safe).

Each period the drive model (sbmb.control.drive) is integrated over the period with what the drive's
command gives the motor through the driver and supply the bike believes (sbmb.control.driver_model
`drive_driver_model`: on the shipped L293D the current flows during the pulses only, so at light load the
back-EMF rises nearly to the pulse's voltage whatever the duty): on flat ground and with the model's
parameters right, that is the speed. A wheel sensor (sbmb.hal.wheel_pulses: `pulses`, `read_rad_s()`)
corrects it two ways, and each correction also teaches the model an extra resisting force (what a
carpet, a slope or a weaker motor than the model's amount to; `resist_n`), so that between pulses it
predicts the bike the sensor sees:
- each new pulse interval is a reading r * |wheel rate| that pulls the estimate toward it with time
  constant `sensor_tau_s` over the time since the last reading (its sign is the model's: one sensor
  cannot tell the direction);
- silence: once the model has the bike moving more than one pulse's distance without a pulse, the wheel
  is slower than the model says, and the estimate is held below twice the pulse distance over the time
  it has been moving since the last pulse (the speed a bike starting from rest reaches at that average).
Without a sensor, a slope, a wrong rolling resistance or motor constant, a driver or a supply that do not
give what their model says all move the true speed away from the model's, and only the yaw-rate check
(sbmb.control.speed_check) sees it, while the bike steers.
"""

# Longest Euler step of the drive model [s]; its time constants are seconds.
_MAX_STEP_S = 0.005
# Share of a correction's apparent force error the learned resisting force takes on each time.
_LEARN = 0.5


class SpeedEstimator:
    """drive: sbmb.control.drive.DriveConstants; driver: its believed driver (`source(command_v, speed)`,
    sbmb.control.driver_model)."""

    def __init__(self, drive, driver, sensor=None, sensor_tau_s=0.05):
        self.drive = drive
        self.driver = driver
        self.sensor = sensor
        self.sensor_tau_s = sensor_tau_s
        self.pulse_distance_m = sensor.pulse_angle_rad * drive.wheel_radius_m if sensor is not None else None
        # the learned force stays within what the drive can push at most (its stall force)
        self.max_resist_n = drive.k_v_s * drive.stall_current_a / drive.wheel_radius_m
        # At rest with the drive off the model stays exactly at 0 (no current, no resisting force):
        # then the integration is skipped (on a Pico it is most of a standing bike's ride work).
        source_v, series_ohm = driver.source(0.0, 0.0)
        self._rest_holds = (drive.acceleration(source_v, series_ohm, 0.0) == 0.0
                            and drive.resisting_sign(0.0) == 0.0)
        self.reset()

    def reset(self, speed_m_s=0.0):
        self.speed_m_s = speed_m_s
        self._since_reading_s = 0.0
        self._pulses = self.sensor.pulses if self.sensor is not None else 0
        self._moving_s = 0.0  # time the model has had the bike moving since the last pulse
        self._moving_m = 0.0  # and the distance it covered meanwhile
        self.resist_n = 0.0  # learned resisting force beyond the model's [N] (negative: a push)

    def update(self, command_v, dt_s):
        """Advances over dt_s with the drive's command command_v [V] (PWM x voltage_max / pwm_max) held;
        returns the estimate [m/s]."""
        v = self.speed_m_s
        if v == 0.0 and command_v == 0.0 and self._rest_holds and dt_s == dt_s:  # a NaN dt_s integrates
            v = 0.0  # what every step of the integration below would give (-0.0 too becomes 0.0)
        else:
            drive, source = self.drive, self.driver.source
            acceleration = drive.acceleration
            steps = int(dt_s / _MAX_STEP_S) + 1
            h = dt_s / steps
            extra = self.resist_n / drive.effective_mass_kg
            for _ in range(steps):
                # no *args call: its argument array is on the heap
                source_v, series_ohm = source(command_v, v)
                v += h * acceleration(source_v, series_ohm, v, extra)
        self._since_reading_s += dt_s
        if self.sensor is not None:
            v = self._correct(v, command_v, dt_s)
        self.speed_m_s = v
        return v

    def _correct(self, v, command_v, dt_s):
        sensor = self.sensor
        if sensor.pulses != self._pulses:
            self._pulses = sensor.pulses
            reading = sensor.read_rad_s()
            if reading > 0.0:
                measured = reading * self.drive.wheel_radius_m
                if v < 0.0 or (v == 0.0 and command_v < 0.0):
                    measured = -measured
                elapsed = self._since_reading_s
                v = self._learn(v, v + elapsed / (self.sensor_tau_s + elapsed) * (measured - v), elapsed)
                self._since_reading_s = 0.0
            elif self._moving_s > 0.0:  # a pulse after a long gap: one pulse's distance in the time moving
                v = self._bound(v, self._moving_s)
            self._moving_s = self._moving_m = 0.0
            return v
        if v == 0.0:
            self._moving_s = self._moving_m = 0.0
            return v
        self._moving_s += dt_s
        self._moving_m += abs(v) * dt_s
        if self._moving_m > self.pulse_distance_m:
            v = self._bound(v, self._moving_s)
        return v

    def _bound(self, v, moving_s):
        """At most twice one pulse's distance over moving_s (a start from rest's speed at that average)."""
        bound = 2.0 * self.pulse_distance_m / moving_s
        if abs(v) > bound:
            v = self._learn(v, bound if v > 0.0 else -bound, moving_s)
        return v

    def _learn(self, predicted, corrected, over_s):
        """The corrected speed; the resisting force learns the share _LEARN of what the correction says
        the model's force was off by over the last over_s seconds."""
        sign = self.drive.resisting_sign(predicted)
        if sign and over_s > 0.0:
            force_error = self.drive.effective_mass_kg * (predicted - corrected) / over_s
            limit = self.max_resist_n
            self.resist_n = max(-limit, min(limit, self.resist_n + _LEARN * force_error / sign))
        return corrected
