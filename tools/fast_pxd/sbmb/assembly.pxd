# Augmenting declarations for the compiled build (tools/build_fast.py): Runner becomes an extension type,
# the attributes every __init__ sets slots instead of an instance dict. Each stays a Python object (no C
# type), so what is stored is what is read back (ints stay ints, None stays None); `__dict__` keeps every
# other attribute assignable, as on the class in the .py.

cdef class Runner:
    cdef dict __dict__
    cdef public object board, balance, supervisor, loop, period_us, watchdog, ends_at_fault, stop_flag
    cdef public object _signals, _restore

