"""One way to build and run the balancing loop (MicroPython-safe): `assemble(...)` returns a `Runner`.

Every run of the loop is built here (`sbmb run` on every board, `sbmb sim` and `sbmb ride`, the fault
campaigns, identification, replay, the loop benchmark, a Pico's main.py): the supervisor from the
configuration (its saturation check at the full scale the board's IMU driver runs at), the BalanceLoop, the
FixedRateLoop with the period computed once, the output watchdog on every board with an `emergency_stop` (the
simulated board's too), the stop flag's check once per period. What is made offline (gains, log sinks, a
calibration) comes in made; nothing here imports design or logging code.

Stop policies: UNTIL_STOPPED (`sbmb run`: a fault turns the motor off and the loop waits for a reset
and an arm request) and FIRST_FAULT (an experiment: the run ends at the first latched fault); both end
at the duration given to `Runner.run`, a stop flag or `Runner.stop`.
"""

from sbmb.control.plant_constants import PlantConstants
from sbmb.core.arming import RIDER
from sbmb.core.balance import BalanceLoop
from sbmb.core.failsafe import CaptureRegion
from sbmb.core.loop import FixedRateLoop
from sbmb.core.supervisor import FAULT, STOPPED, Supervisor, supervisor_settings
from sbmb.core.watchdog import OutputWatchdog
from sbmb.errors import ConfigError

try:
    import logging

    _LOG = logging.getLogger("sbmb.assembly")
except ImportError:  # MicroPython without micropython-lib's logging
    _LOG = None

UNTIL_STOPPED = "until stopped"
FIRST_FAULT = "first fault"


def supervisor_from_params(params, gains=None, arming=RIDER, full_scale=None, **overrides):
    """The supervisor a configuration asks for: its loop period, the IMU's full scales (`full_scale`,
    (accel [g], gyro [deg/s]); None: the configuration's [imu] ones), the wheel's no-load speed at full
    voltage, the capture region designed with the gains (gains["capture"], when there), the
    [supervisor] settings; `overrides` win (SETTINGS names)."""
    c = PlantConstants(params)
    settings = supervisor_settings(params)
    settings.update(overrides)
    capture = gains.get("capture") if gains is not None else None
    accel_g, gyro_dps = full_scale or (params.imu.accel_full_scale_g, params.imu.gyro_full_scale_dps)
    return Supervisor(loop_period_s=1.0 / params.loop.rate_hz, gyro_range_dps=gyro_dps, accel_range_g=accel_g,
                      wheel_no_load_rad_s=c.voltage_max_v / c.k_e_v_s,
                      capture=CaptureRegion(capture) if capture is not None else None, arming=arming,
                      **settings)


def imu_full_scale(board, params):
    """(accel [g], gyro [deg/s]): the full scales the board's IMU driver runs at (its SaturationWatch,
    set by the board file), else the configuration's [imu] ones. One warning line names both when they
    differ: the driver's are what the chip measures."""
    configured = (params.imu.accel_full_scale_g, params.imu.gyro_full_scale_dps)
    watch = getattr(board.imu, "saturation", None)
    if watch is None:
        return configured
    running = (watch.accel_range_g, watch.gyro_range_dps)
    if running != configured and _LOG is not None:
        _LOG.warning("the IMU runs at +-%d g, +-%d deg/s (the board file's [imu] accel_range_g, "
                     "gyro_range_dps); the bike configuration says +-%d g, +-%d deg/s "
                     "(imu.accel_full_scale_g, imu.gyro_full_scale_dps): the supervisor uses the IMU's"
                     % (running + configured))
    return running


def assemble(params, board, controller, estimator, gains=None, sinks=(), calibration=None, ride=None,
             arming=RIDER, stop=UNTIL_STOPPED, clock=None, stop_flag=None, signals=False, watchdog=True,
             supervisor_overrides=None, lateness_log=None, pwm_limit=None):
    """The runner of one run. `params`: the configuration the controller believes; `gains`: the
    designed gains (their capture region bounds the supervisor's cut-off); `sinks`: telemetry sinks
    (`write(row)`); `calibration`: the IMU calibration (`apply(sample)`) or None; `ride`: the drive and
    steering part (sbmb.control.ride.RideControl) or None for a standing bike; `arming`: the run's
    sbmb.core.arming.ArmingPolicy (SIM_TEST_STAND only on a board with `simulated` True); `stop`:
    UNTIL_STOPPED or FIRST_FAULT; `clock`: the loop's clock (default the board's); `stop_flag`: an
    object whose `reason` ends the run once set (sbmb.core.stop.StopFlag; `signals`: its handlers are
    installed while the run lasts); `watchdog`: False leaves the output watchdog out (a board with its
    own); `supervisor_overrides`: SETTINGS names that win over the configuration's; `pwm_limit`: the
    wheel's PWM cut to +-pwm_limit inside the loop (its applied voltage, which the estimator uses, is
    the limited one; None: the full pwm_max)."""
    if stop not in (UNTIL_STOPPED, FIRST_FAULT):
        raise ValueError("unknown stop policy %r" % (stop,))
    if arming.simulated_only and not getattr(board, "simulated", False):
        raise ConfigError("the %s arming policy is for simulated boards only; this board drives real motors"
                          % arming.name)
    try:
        supervisor = supervisor_from_params(params, gains, arming, imu_full_scale(board, params),
                                            **(supervisor_overrides or {}))
    except ValueError as exc:
        raise ConfigError("%s: [supervisor] %s" % (params.source, exc)) from None
    v_max, pwm_max = params.actuator.supply_voltage_v, params.actuator.pwm_max
    if pwm_limit is not None:
        if not 0 < pwm_limit <= pwm_max:
            raise ValueError("pwm_limit %r outside 1..%d" % (pwm_limit, pwm_max))
        v_max, pwm_max = v_max * pwm_limit / pwm_max, pwm_limit
    balance = BalanceLoop(board, estimator, controller, supervisor, v_max, pwm_max,
                          calibration_s=params.loop.calibration_s, calibration=calibration, sinks=sinks,
                          truth=getattr(board, "truth", None), ride=ride)
    period_us = int(round(1e6 / params.loop.rate_hz))
    loop = FixedRateLoop(clock if clock is not None else board.clock, period_us, lateness_log)
    balance.timing = loop.stats
    trip = getattr(board, "emergency_stop", None) if watchdog else None
    dog = OutputWatchdog(board.clock, supervisor.settings["stall_s"], trip) if trip is not None else None
    return Runner(board, balance, loop, dog, stop, stop_flag, signals)


class Runner:
    """The loop of one run: `run(duration_s)` for a whole run, or `run_for(seconds)` in parts then
    `finish()`; `step(t_us)` is one period (what the fixed-rate loop calls). `request(req)` hands an arm,
    disarm or reset request to the loop (sbmb.core.arming)."""

    def __init__(self, board, balance, loop, watchdog, stop, stop_flag, signals):
        self.board = board
        self.balance = balance
        self.supervisor = balance.supervisor
        self.loop = loop
        self.period_us = loop.period_us
        self.watchdog = watchdog
        self.ends_at_fault = stop == FIRST_FAULT
        self.stop_flag = stop_flag
        self._signals = signals
        self._restore = None

    @property
    def stats(self):
        return self.loop.stats

    def request(self, req):
        return self.balance.request(req)

    def periods(self, seconds):
        """Loop periods in `seconds`."""
        return int(round(seconds * 1e6 / self.period_us))

    def step(self, t_us):
        flag = self.stop_flag
        if flag is not None and flag.reason:
            self.balance.stop(flag.reason)
            return False
        if self.watchdog is not None:
            self.watchdog.kick()
        going = self.balance.step(t_us)
        return going and not (self.ends_at_fault and self.supervisor.state == FAULT)

    def run(self, duration_s=None, step=None):
        """Runs the calibration hold and `duration_s` after the release, the last period at duration_s
        (None: until stopped), then `finish()`. `step(t_us)` replaces `self.step` (a caller that does
        more each period, then calls it). Returns the LoopStats."""
        steps = None if duration_s is None else self.periods(self.balance.calibration_s + duration_s) + 1
        try:
            self._run(step, steps)
        finally:
            self.finish(None if duration_s is None else "duration reached (%.1f s)" % duration_s)
        return self.loop.stats

    def run_for(self, seconds, step=None):
        """Runs `seconds` more of the loop's schedule and returns at the next period's start (a run in
        parts, something done between them, steps as one run would)."""
        self._run(step, self.loop.stats.iterations + self.periods(seconds))
        self.loop.clock.sleep_until_us(self.loop.next_deadline_us)

    def finish(self, reason=None):
        """Ends the run: stopped with `reason` unless it already was (or ended at its fault), watchdog
        closed, signal handlers restored, every motor off."""
        try:
            sup = self.supervisor
            if (reason is not None and sup.state != STOPPED
                and not (self.ends_at_fault and sup.state == FAULT)): self.balance.stop(reason)
        finally:
            if self.watchdog is not None:
                self.watchdog.close()
            if self._restore is not None:
                self._restore()
                self._restore = None
            self.board.wheel_motor.stop()
            if getattr(self.board, "drive_motor", None) is not None:
                self.board.drive_motor.stop()

    def _run(self, step, steps):
        if self._signals and self._restore is None:
            self._restore = self.stop_flag.install()
        self.loop.run(step if step is not None else self.step, steps)
