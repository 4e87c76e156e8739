"""When the Pico's runtime measures its heap and collects it, each in a period's slack (MicroPython-safe).

On the RP2040 `gc.mem_alloc()` walks the whole heap (~8 ms) and a collection marks everything alive
(~25 ms, the runtime's bytecode included): either inside a period that has no room for it makes the
period overrun, which the supervisor counts against arming. So the heap is measured on a sample of
periods only, and predicted between them from the most it grew per period between two known uses (a
sample, or the use right after a collection: what was alive before the loop). The collection runs before
less than GC_FREE_BYTES can be left; from GC_SLACK_FREE_BYTES on, in the first period whose slack holds
it. A measured period collects only when it must.
"""

GC_FREE_BYTES = 16384  # more than a step and a status line allocate
GC_SLACK_FREE_BYTES = 32768
GC_GUARD_US = 1000  # kept free of the period when a collection or a measurement is fitted into it
ALLOC_EVERY = 16  # periods between samples once the growth is known (1, 2, 4, 8 ... periods apart before)
LATE_SAMPLES = 3  # a sample that never fits a period is taken anyway this many ALLOC_EVERY late


class HeapPlan:
    """`heap_bytes`: the heap's size; `used`: in use after the collection before the loop [bytes];
    `gc_us`, `walk_us`: what that collection and one gc.mem_alloc() took [us]."""

    def __init__(self, heap_bytes, used, period_us, gc_us, walk_us):
        self.collect_above = heap_bytes - GC_FREE_BYTES
        self.slack_above = heap_bytes - GC_SLACK_FREE_BYTES
        self.period_us, self.gc_us, self.walk_us = period_us, gc_us, walk_us
        self.live = used  # what a collection leaves
        self.used, self.at = used, 0  # the last known use [bytes] and the period it is from
        self.growth = 0  # the most the use grew per period between two known uses [bytes]
        self.next = 0  # the next period to measure
        self.used_max = used  # the most in use, measured or predicted [bytes]

    def predicted(self, n):
        """In use at the end of period n [bytes]."""
        return self.used + self.growth * (n - self.at)

    def measure(self, n, last_step_us):
        """Whether period n measures its step's allocation (gc.mem_alloc() before and after): once it is
        due, in a period that will not collect and has room for the last period's step and two walks."""
        if n < self.next:
            return False
        if not self.growth or n >= self.next + LATE_SAMPLES * ALLOC_EVERY:  # nothing known, or long late
            return True
        return (self.predicted(n + 1) <= self.slack_above
                and last_step_us + 2 * self.walk_us + GC_GUARD_US <= self.period_us)

    def sampled(self, n, before, after):
        """Period n's step began with `before` and ended with `after` bytes in use; returns its
        allocation, or -1 when a collection ran inside it."""
        if n > self.at and after >= self.used:  # the use grew since the last known one
            self.growth = max(self.growth, (after - self.used) // (n - self.at))
        elif not self.growth:  # the first sample: this step's own
            self.growth = max(0, after - before)
        self.used, self.at = after, n
        self.next = n + min(ALLOC_EVERY, n + 1)
        self.used_max = max(self.used_max, after)
        return after - before if after >= before else -1

    def collect(self, n, elapsed_us):
        """Whether to collect at the end of period n, elapsed_us into it."""
        used = self.predicted(n + 1)
        return used > self.collect_above or (
            used > self.slack_above and elapsed_us + self.gc_us + GC_GUARD_US <= self.period_us)

    def collected(self, n, took_us):
        """The collection at the end of period n took took_us."""
        self.used_max = max(self.used_max, self.predicted(n))
        self.used, self.at, self.gc_us = self.live, n, took_us
