"""sbmb.pico.heap.HeapPlan: when the Pico's runtime measures and collects its heap, each in a period's
slack, and before the heap fills."""

from sbmb.pico.heap import (ALLOC_EVERY, GC_FREE_BYTES, GC_GUARD_US, GC_SLACK_FREE_BYTES, LATE_PERIODS,
                            HeapPlan)

HEAP = 240000
LIVE = 160000
PERIOD = 40000
GC_US, WALK_US = 25000, 8000
ROOM = PERIOD - WALK_US - GC_GUARD_US  # the most of a period a measurement still fits after


def _plan(period_us=PERIOD):
    return HeapPlan(HEAP, LIVE, period_us, GC_US, WALK_US)


def test_the_first_period_is_measured_even_without_room_the_later_ones_only_with_room_or_late():
    plan = _plan(10000)
    assert plan.measure(0, 9000)  # a walk does not fit 10 ms, but nothing is known yet
    plan.sampled(0, LIVE + 3000)
    assert plan.growth == 3000 and plan.predicted(2) == LIVE + 3000 + 2 * 3000  # from the use before the loop
    assert not plan.measure(1, 9000)  # due, no room: later
    assert not plan.measure(LATE_PERIODS, 9000) and plan.measure(1 + LATE_PERIODS, 9000)  # late: anyway
    plan = _plan()
    plan.sampled(0, LIVE + 100)
    assert not plan.measure(1, ROOM + 1) and plan.measure(1, ROOM)


def test_samples_come_1_2_4_8_periods_apart_then_every_alloc_every_and_count_what_a_period_allocates():
    plan = _plan()
    taken, used = [], LIVE
    for n in range(80):
        used += 100
        if plan.measure(n, 10000):
            taken.append(n)
            plan.sampled(n, used)
    assert taken[:6] == [0, 1, 3, 7, 15, 31] and taken[6] == 31 + ALLOC_EVERY
    s = plan.summary()
    assert s["alloc_bytes_per_step"] == 100 and s["alloc_steps_measured"] == taken[-1]  # from period 0
    assert s["steps_with_gc"] == 0


def test_the_growth_is_the_most_per_period_between_known_uses_and_a_shrunk_heap_is_counted():
    plan = _plan()
    plan.sampled(0, LIVE + 1000)  # 1000 in the first period
    plan.sampled(2, LIVE + 6000)  # 2500 a period
    plan.sampled(2 + ALLOC_EVERY, LIVE + 6000 + 800 * ALLOC_EVERY)  # 800: the most stays
    assert plan.growth == 2500
    plan.sampled(3 + 2 * ALLOC_EVERY, LIVE + 100)  # shrank without the runtime's collection
    assert plan.summary()["steps_with_gc"] == 1 and plan.used_max == LIVE + 6000 + 800 * ALLOC_EVERY
    assert plan.growth == 2500


def test_a_collection_waits_for_a_period_with_room_until_the_heap_must_be_collected():
    plan = _plan()
    plan.sampled(0, LIVE + 1000)
    slack_n = (HEAP - GC_SLACK_FREE_BYTES - LIVE) // 1000  # the predicted use passes the slack margin
    room = PERIOD - GC_US - GC_GUARD_US
    assert not plan.collect(slack_n - 3, 0)
    assert plan.collect(slack_n, room) and not plan.collect(slack_n, room + 1)
    must_n = (HEAP - GC_FREE_BYTES - LIVE) // 1000
    assert not plan.collect(must_n - 3, PERIOD) and plan.collect(must_n, PERIOD)
    plan.next = slack_n - 3  # due, not late, with room for a walk: not in a period that may collect
    assert plan.measure(slack_n - 3, 0) and not plan.measure(slack_n, 0)
    plan.collected(slack_n, 24000)
    assert plan.used == LIVE and plan.at == slack_n and plan.gc_us == 24000
    assert plan.used_max == LIVE + 1000 * (slack_n + 1)  # the most it held, as predicted
    assert plan.summary()["alloc_steps_measured"] == 0  # the first period's use counts from before the loop
    plan.sampled(slack_n + 5, LIVE + 5000)  # counted from what the collection left
    assert plan.summary()["alloc_steps_measured"] == 5 and plan.summary()["alloc_bytes_per_step"] == 1000
    plan.collected(slack_n + 6, 24000)
    plan.sampled(slack_n + 7, LIVE - 500)  # below what the collection left (an estimate): not one inside
    assert plan.summary()["steps_with_gc"] == 0
