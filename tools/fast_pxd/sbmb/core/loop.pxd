# Augmenting declarations for the compiled build (tools/build_fast.py): LoopStats and FixedRateLoop become
# extension types, the attributes every __init__ sets slots instead of an instance dict. Each stays a Python
# object (no C type), so what is stored is what is read back (ints stay ints, None stays None); `__dict__`
# keeps every other attribute assignable, as on the class in the .py.

cdef class LoopStats:
    cdef dict __dict__
    cdef public object lateness_log, iterations, overruns, skipped_periods, lateness_max_us
    cdef public object last_lateness_us, last_step_us, _lateness_sum, _lateness_sq_sum

cdef class FixedRateLoop:
    cdef dict __dict__
    cdef public object clock, period_us, stats, next_deadline_us

