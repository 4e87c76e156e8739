"""A real balancing loop on the simulated board for the live tests: stepped in virtual time, or run in
real time in a thread (as `sbmb run --board sim --live` does)."""

import threading
import time

from sbmb.assembly import assemble
from sbmb.control.controllers import make_controller
from sbmb.control.gains import gains_for_run
from sbmb.control.ride import RideControl
from sbmb.core.arming import ARM, SIM_TEST_STAND, Request
from sbmb.core.clock import PacedClock
from sbmb.core.loop import FixedRateLoop
from sbmb.fusion.registry import make_bike_estimator
from sbmb.live.rc_input import with_rc_inputs
from sbmb.params import load_params
from sbmb.sim.board import SimBoard
from sbmb.sim.riding_plant import RidingPlant

PARAMS = load_params()
_GAINS = []


def gains():
    if not _GAINS:
        _GAINS.append(gains_for_run(PARAMS))
    return _GAINS[0]


def shipped_k():
    """(k_lean, k_rate, k_wheel) of lqr-fast in the shipped gains: what a run starts with."""
    return tuple(gains()["lqr_fast_discrete"])


class SimLoop:
    """BalanceLoop + SimBoard (upright, held for the calibration); `rows` records every telemetry row.
    `riding`: the riding plant (drive motor and steer servo, as `sbmb run --board sim`); `rc_sources`:
    ports the board's RC parser reads (sbmb.live.rc_input.with_rc_inputs), e.g. the page's."""

    def __init__(self, controller="lqr-fast", lean_deg=0.0, riding=False, rc_sources=None):
        p = PARAMS
        self.controller_name = controller
        plant = RidingPlant(p, p.sim.ride_physics_rate_hz) if riding else None
        self.board = SimBoard(p, lean_deg=lean_deg, hold_until_s=p.loop.calibration_s, plant=plant)
        if rc_sources is not None:
            with_rc_inputs(self.board, p, rc_sources)
        self.controller = make_controller(controller, p, gains())
        self.rows = []
        b = self.board
        rides = b.commands is not None or b.drive_motor is not None or b.steer_servo is not None
        # as sbmb run
        ride = RideControl(b, p, p.actuator.supply_voltage_v, p.actuator.pwm_max) if rides else None
        runner = assemble(p, b, self.controller, make_bike_estimator("kalman2", p), gains(), [self],
                          ride=ride, arming=SIM_TEST_STAND, watchdog=False)
        self.scripted_arm = runner.request(Request(ARM, "test stand", at_s=0.0))  # armed as it lets go
        self.balance, self.supervisor, self.period_us = runner.balance, runner.supervisor, runner.period_us
        self._thread = None
        self._stop = threading.Event()

    def write(self, row):
        self.rows.append(dict(row))

    def run(self, steps):
        """`steps` periods in virtual time (as fast as the CPU goes), resuming on the period's ticks (a
        simulated step takes time: the last one ended after its tick)."""
        clock = self.board.clock
        clock.sleep_until_us(-(-clock.now_us() // self.period_us) * self.period_us)
        FixedRateLoop(clock, self.period_us).run(self.balance.step, steps)

    def start_realtime(self):
        """Runs the loop in real time in a thread until stop()."""
        def step(t_us):
            return not self._stop.is_set() and self.balance.step(t_us)

        loop = FixedRateLoop(PacedClock(self.board.clock), self.period_us)
        self._thread = threading.Thread(target=loop.run, args=(step,), daemon=True)
        self._thread.start()
        return self

    def wait_periods(self, n, timeout_s=60.0):
        """Waits (wall clock) until the loop running in real time has recorded n more rows: what was
        posted or requested before the call has then been taken."""
        until = len(self.rows) + n
        deadline = time.monotonic() + timeout_s
        while len(self.rows) < until:
            assert time.monotonic() < deadline, "the loop ran no %d periods in %.0f s" % (n, timeout_s)
            time.sleep(0.005)

    def stop(self):
        self._stop.set()
        if self._thread is not None:
            self._thread.join(5.0)
