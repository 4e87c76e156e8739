"""The output watchdog: the motors go off `stall_s` after the loop's last check-in while a step is
stuck, in simulation (the runner `sbmb sim` builds) as on a real clock (a thread)."""

import threading

from sbmb.control.controllers import make_controller
from sbmb.control.gain_design import gains_for
from sbmb.core.clock import MonotonicClock, VirtualClock
from sbmb.core.watchdog import OutputWatchdog
from sbmb.fusion.registry import make_bike_estimator
from sbmb.params import load_params
from sbmb.sim.board import SimBoard
from sbmb.sim.scenario import experiment

PARAMS = load_params()
STALL_US = 500000  # longer than stall_s (0.2 s): only the watchdog can cut the motor inside it


class MotorLog:
    """The wheel motor, recording (t_us, pwm) of every command."""

    def __init__(self, motor, clock):
        self.motor, self.clock, self.calls = motor, clock, []

    @property
    def pwm(self):
        return self.motor.pwm

    def set_pwm(self, pwm):
        self.calls.append((self.clock.now_us(), pwm))
        self.motor.set_pwm(pwm)

    def stop(self):
        self.set_pwm(0)


class StallingImu:
    """The board's IMU; the read at `stall_at_us` hangs for STALL_US of simulated time (a bus stuck)."""

    def __init__(self, imu, clock, stall_at_us):
        self.imu, self.clock, self.stall_at_us = imu, clock, stall_at_us
        self.stalled_us = None

    def read(self):
        if self.stalled_us is None and self.clock.now_us() >= self.stall_at_us:
            self.stalled_us = self.clock.now_us()
            self.clock.advance_us(STALL_US)
        return self.imu.read()


def test_the_simulated_run_cuts_the_motor_stall_s_into_a_stuck_step():
    gains = gains_for(PARAMS)
    board = SimBoard(PARAMS, lean_deg=2.0, hold_until_s=PARAMS.loop.calibration_s)
    board.wheel_motor = motor = MotorLog(board.wheel_motor, board.clock)
    stall_at_us = int((PARAMS.loop.calibration_s + 1.0) * 1e6)  # balancing for 1 s, then stuck
    board.imu = imu = StallingImu(board.imu, board.clock, stall_at_us)
    runner = experiment(PARAMS, board, make_controller("lqr-fast", PARAMS, gains),
                        make_bike_estimator("kalman2", PARAMS), gains, [])
    assert runner.watchdog is not None
    runner.run(2.0)
    stall_s = runner.supervisor.settings["stall_s"]
    kicked_us = imu.stalled_us  # the stuck read is the step's first act: the runner kicked just before
    before = [pwm for t, pwm in motor.calls if t < kicked_us]
    inside = [(t, pwm) for t, pwm in motor.calls if kicked_us <= t < imu.stalled_us + STALL_US]
    assert any(before[-20:])  # balancing, the motor on, when the step got stuck
    assert inside and inside[0] == (kicked_us + int(stall_s * 1e6), 0)  # the watchdog, mid-stall
    assert runner.watchdog.trips == 1
    assert runner.supervisor.fault_code == "loop_stall"  # the step, once back, latched the stall


def test_kicks_keep_it_quiet_and_a_closed_watchdog_never_trips():
    clock = VirtualClock()
    trips = []
    dog = OutputWatchdog(clock, 0.2, lambda: trips.append(clock.now_us()))
    for _ in range(100):
        dog.kick()
        clock.advance_us(10000)
    assert trips == []
    clock.advance_us(300000)
    assert trips == [1190000]  # the last kick at 0.99 s, plus 0.2 s
    dog.kick()
    dog.close()
    clock.advance_us(1000000)
    assert trips == [1190000]


def test_on_a_real_clock_its_thread_trips_while_the_loop_is_blocked():
    tripped = threading.Event()
    dog = OutputWatchdog(MonotonicClock(), 0.05, tripped.set)
    try:
        dog.kick()
        returned_by_itself = not tripped.wait(5.0)  # a step stuck in a blocking call; only the trip ends it
        assert not returned_by_itself and dog.trips == 1
        tripped.clear()
        kicked_us = dog.clock.now_us()
        dog.kick()  # kicked again after the trip: it trips again, never before the new deadline
        assert tripped.wait(5.0) and dog.trips == 2 and dog.tripped_at_us >= kicked_us + dog.timeout_us
    finally:
        dog.close()
