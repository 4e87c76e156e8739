# Augmenting declarations for the compiled build (tools/build_fast.py): OutputWatchdog becomes an extension
# type, the attributes every __init__ sets slots instead of an instance dict. Each stays a Python object (no
# C type), so what is stored is what is read back (ints stay ints, None stays None); `__dict__` keeps every
# other attribute assignable, as on the class in the .py.

cdef class OutputWatchdog:
    cdef dict __dict__
    cdef public object clock, timeout_us, trip, trips, tripped_at_us, _deadline_us, _alarm, _thread

