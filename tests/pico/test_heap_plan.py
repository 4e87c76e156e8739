"""sbmb.pico.heap.HeapPlan: when the Pico's runtime measures and collects its heap, each in a period's
slack, and before the heap fills."""

from sbmb.pico.heap import (ALLOC_EVERY, GC_FREE_BYTES, GC_GUARD_US, GC_SLACK_FREE_BYTES, LATE_SAMPLES,
                            HeapPlan)

HEAP = 240000
LIVE = 160000
PERIOD = 40000
GC_US, WALK_US = 25000, 8000


def _plan():
    return HeapPlan(HEAP, LIVE, PERIOD, GC_US, WALK_US)


def test_the_first_period_is_measured_even_without_room_and_learns_the_growth():
    plan = HeapPlan(HEAP, LIVE, 10000, GC_US, WALK_US)
    assert plan.measure(0, 0)  # two walks do not fit 10 ms, but nothing is known yet
    assert plan.sampled(0, LIVE, LIVE + 3000) == 3000
    assert plan.growth == 3000 and plan.predicted(2) == LIVE + 3000 + 2 * 3000
    assert not plan.measure(1, 7000)  # due, no room: later
    assert plan.measure(1 + LATE_SAMPLES * ALLOC_EVERY, 7000)  # taken anyway once long late


def test_samples_come_1_2_4_8_periods_apart_then_every_alloc_every_and_only_with_room():
    plan = _plan()
    taken, used = [], LIVE
    for n in range(80):
        used += 100
        if plan.measure(n, 10000):
            taken.append(n)
            plan.sampled(n, used - 100, used)
    assert taken[:6] == [0, 1, 3, 7, 15, 31] and taken[6] == 31 + ALLOC_EVERY
    plan = _plan()
    plan.sampled(0, LIVE, LIVE + 1000)
    assert not plan.measure(1, PERIOD - 2 * WALK_US - GC_GUARD_US + 1)
    assert plan.measure(1, PERIOD - 2 * WALK_US - GC_GUARD_US)


def test_growth_is_the_most_per_period_between_known_uses_and_a_collection_inside_is_minus_one():
    plan = _plan()
    plan.sampled(0, LIVE, LIVE + 1000)
    plan.sampled(4, LIVE + 9000, LIVE + 9500)  # 8500 in 4 periods: 2125 a period, more than the step's own
    assert plan.growth == 2125
    plan.sampled(8, LIVE + 10000, LIVE + 10200)  # 700 in 4 periods: the most stays
    assert plan.growth == 2125
    assert plan.sampled(9, LIVE + 10200, LIVE + 100) == -1 and plan.growth == 2125
    assert plan.used_max == LIVE + 10200


def test_a_collection_waits_for_a_period_with_room_until_the_heap_must_be_collected():
    plan = _plan()
    plan.sampled(0, LIVE, LIVE + 1000)
    slack_n = (HEAP - GC_SLACK_FREE_BYTES - LIVE) // 1000  # the predicted use passes the slack margin
    room = PERIOD - GC_US - GC_GUARD_US
    assert not plan.collect(slack_n - 2, 0)
    assert plan.collect(slack_n, room) and not plan.collect(slack_n, room + 1)
    must_n = (HEAP - GC_FREE_BYTES - LIVE) // 1000
    assert not plan.collect(must_n - 2, PERIOD) and plan.collect(must_n, PERIOD)
    assert not plan.measure(slack_n, 0)  # a period that may collect does not also walk the heap twice
    plan.collected(slack_n, 24000)
    assert plan.used == LIVE and plan.at == slack_n and plan.gc_us == 24000
    assert plan.used_max == LIVE + 1000 * (slack_n + 1)  # the most it held, as predicted
