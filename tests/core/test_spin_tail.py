"""The spin tail: a real-clock loop sleeps until shortly before each deadline, then spins to it."""

from sbmb.boards import open_board
from sbmb.commands.run import ride
from sbmb.control.controllers import make_controller
from sbmb.control.gains import gains_for_run
from sbmb.core.clock import MonotonicClock
from sbmb.fusion.registry import make_bike_estimator
from sbmb.params import load_params


def test_a_spin_tail_never_wakes_before_the_deadline():
    clock = MonotonicClock(spin_tail_us=2000)  # longer than each wait: all of it is spun
    for wait_us in (0, 500, 1500, 3000):
        deadline = clock.now_us() + wait_us
        clock.sleep_until_us(deadline)
        assert clock.now_us() >= deadline


def test_run_on_a_real_clock_uses_the_configured_spin_tail():
    params = load_params().replace(loop__spin_tail_us=123, loop__calibration_s=0.0)
    board = open_board("sim", params=params)
    clock = MonotonicClock()
    ride(board, params, make_bike_estimator("kalman2", params),
         make_controller("lqr-fast", params, gains_for_run(params)), duration_s=0.03, clock=clock)
    assert clock.spin_tail_us == 123
