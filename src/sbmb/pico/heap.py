"""When the Pico's runtime measures its heap and collects it, each in a period's slack (MicroPython-safe).

On the RP2040 `gc.mem_alloc()` walks the whole heap (~8 ms) and a collection marks everything alive
(~25 ms, the runtime's bytecode included): either in a period that has no room for it makes the period
overrun, which the supervisor counts against arming. So the heap is measured after the step of a sample
of periods only, when the period has room for the walk, and predicted between from the most it grew per
period between two known uses (a sample, or the use right after a collection: what was alive before the
loop). The collection runs before less than GC_FREE_BYTES can be left; from GC_SLACK_FREE_BYTES on, in the
first period whose slack holds it.
"""

GC_FREE_BYTES = 16384  # more than a period and a status line allocate
GC_SLACK_FREE_BYTES = 49152
GC_GUARD_US = 2000  # kept free of the period when a collection or a walk is fitted into it: the rest
# of the period's work after it and the variation of its time
ALLOC_EVERY = 16  # periods between samples once the growth is known (1, 2, 4, 8 ... periods apart before)
LATE_PERIODS = 8  # a sample that finds no period with room is taken anyway this many periods late


class HeapPlan:
    """`heap_bytes`: the heap's size; `used`: in use after the collection before the loop [bytes];
    `gc_us`, `walk_us`: what that collection and one gc.mem_alloc() took [us]."""

    def __init__(self, heap_bytes, used, period_us, gc_us, walk_us):
        self.collect_above = heap_bytes - GC_FREE_BYTES
        self.slack_above = heap_bytes - GC_SLACK_FREE_BYTES
        self.period_us, self.gc_us, self.walk_us = period_us, gc_us, walk_us
        self.live = used  # what a collection leaves
        self.used, self.at = used, -1  # the last known use [bytes] and the period it ends (-1: before)
        self.sample = None  # (use, period) of the last sample since the last collection, if any
        self.growth = 0  # the most the use grew per period between two known uses [bytes]
        self.alloc_bytes = self.alloc_periods = 0  # allocated in the periods up to each sample
        self.collected_inside = 0  # times the heap shrank between samples without the runtime collecting
        self.next = 0  # the next period to measure
        self.used_max = used  # the most in use, measured or predicted [bytes]

    def predicted(self, n):
        """In use at the end of period n [bytes]."""
        return self.used + self.growth * (n - self.at)

    def measure(self, n, elapsed_us):
        """Whether period n, elapsed_us into it, measures the heap (one walk): once due, in a period with
        room for it that need not collect (else later, at most LATE_PERIODS), always until the growth is
        known."""
        if n < self.next:
            return False
        if not self.growth or n >= self.next + LATE_PERIODS:
            return True
        return (self.predicted(n + 1) <= self.slack_above  # not where a collection is to be fitted
                and elapsed_us + self.walk_us + GC_GUARD_US <= self.period_us)

    def sampled(self, n, used):
        """`used` bytes in use at the end of period n."""
        if used >= self.used and self.at >= 0:  # since the last known use (a collection's: what it leaves)
            self.alloc_bytes += used - self.used
            self.alloc_periods += n - self.at
        elif used < self.used and self.sample is not None:  # a collection ran inside a step
            self.collected_inside += 1
        if used >= self.used:
            self.growth = max(self.growth, (used - self.used) // (n - self.at))
        self.used, self.at, self.sample = used, n, (used, n)
        self.next = n + min(ALLOC_EVERY, n + 1)
        self.used_max = max(self.used_max, used)

    def summary(self):
        """The allocation per period up to the samples (from the last sample or collection) [bytes], the
        periods it is from, and how often a collection ran inside a step."""
        return {"alloc_bytes_per_step": self.alloc_bytes / self.alloc_periods if self.alloc_periods else None,
                "alloc_steps_measured": self.alloc_periods, "steps_with_gc": self.collected_inside}

    def collect(self, n, elapsed_us):
        """Whether to collect at the end of period n, elapsed_us into it."""
        used = self.predicted(n + 1)
        return used > self.collect_above or (
            used > self.slack_above and elapsed_us + self.gc_us + GC_GUARD_US <= self.period_us)

    def collected(self, n, took_us):
        """The collection at the end of period n took took_us."""
        self.used_max = max(self.used_max, self.predicted(n))
        self.used, self.at, self.sample, self.gc_us = self.live, n, None, took_us
