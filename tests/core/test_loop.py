import pytest

from sbmb.core.clock import MonotonicClock, VirtualClock
from sbmb.core.loop import FixedRateLoop


class Steps:
    """A step that takes a scripted time on the virtual clock and records its start times."""

    def __init__(self, clock, durations_us):
        self.clock = clock
        self.durations = list(durations_us)
        self.starts = []

    def __call__(self, t_us):
        self.starts.append(t_us)
        self.clock.advance_us(self.durations.pop(0) if self.durations else 0)
        return True


def test_absolute_deadlines_do_not_accumulate_step_time():
    clock = VirtualClock(start_us=1000)
    steps = Steps(clock, [3000] * 10)
    stats = FixedRateLoop(clock, 10000).run(steps, max_steps=10)
    assert steps.starts == [1000 + 10000 * i for i in range(10)]
    assert stats.overruns == 0 and stats.lateness_max_us == 0


def test_overrun_is_counted_and_not_caught_up_in_a_burst():
    clock = VirtualClock()
    steps = Steps(clock, [100, 25000, 100, 100, 100])
    stats = FixedRateLoop(clock, 10000).run(steps, max_steps=5)
    # The 25 ms step misses the deadlines at 20 ms and 30 ms (not 10 ms: it started at 10 ms); the
    # next start is the next deadline in the future, 40 ms, then the grid continues.
    assert steps.starts == [0, 10000, 40000, 50000, 60000]
    assert stats.overruns == 1 and stats.skipped_periods == 2


def test_step_ending_exactly_on_the_deadline_is_not_an_overrun():
    clock = VirtualClock()
    steps = Steps(clock, [10000, 10000, 0])
    stats = FixedRateLoop(clock, 10000).run(steps, max_steps=3)
    assert steps.starts == [0, 10000, 20000] and stats.overruns == 0


class LateClock(VirtualClock):
    """Wakes up a scripted time after each deadline (an OS scheduler's latency)."""

    def __init__(self, latencies_us):
        super().__init__()
        self.latencies = list(latencies_us)

    def sleep_until_us(self, t_us):
        super().sleep_until_us(t_us + self.latencies.pop(0))


def test_jitter_statistics_are_start_lateness():
    clock = LateClock([0, 300, 100, 800])
    stats = FixedRateLoop(clock, 10000).run(lambda t: True, max_steps=4)
    assert stats.lateness_max_us == 800
    assert stats.lateness_mean_us == pytest.approx(300.0)
    assert stats.lateness_rms_us == pytest.approx(((0 + 300**2 + 100**2 + 800**2) / 4) ** 0.5)
    assert stats.overruns == 0


def test_step_returning_false_stops_the_loop():
    clock = VirtualClock()
    calls = []
    stats = FixedRateLoop(clock, 1000).run(lambda t: calls.append(t) or len(calls) < 3)
    assert len(calls) == 3 and stats.iterations == 3


def test_virtual_clock_advances_listeners_over_each_interval():
    clock = VirtualClock()
    seen = []
    clock.add_listener(lambda t0, t1: seen.append((t0, t1)))
    clock.sleep_until_us(500)
    clock.sleep_until_us(400)  # in the past: nothing happens
    clock.advance_us(250)
    assert seen == [(0, 500), (500, 750)] and clock.now_us() == 750


def test_monotonic_clock_sleeps_until_the_deadline():
    clock = MonotonicClock()
    t0 = clock.now_us()
    clock.sleep_until_us(t0 + 2000)
    assert clock.now_us() >= t0 + 2000


def test_bad_period_is_refused():
    with pytest.raises(ValueError, match="period"):
        FixedRateLoop(VirtualClock(), 0)
