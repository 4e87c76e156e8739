# Augmenting declarations for the compiled build (tools/build_fast.py): VirtualClock becomes an extension
# type, its attributes slots (Python objects) instead of an instance dict; `__dict__` keeps undeclared
# attributes assignable.

cdef class VirtualClock:
    cdef dict __dict__
    cdef public object _t_us, _listeners, _alarms, max_step_us

    cpdef sleep_until_us(self, t_us)