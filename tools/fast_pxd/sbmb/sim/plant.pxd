# Augmenting declarations for the compiled build (tools/build_fast.py): Plant becomes an extension type,
# its attributes slots instead of an instance dict. Every attribute stays a Python object (no C type),
# so what is stored is what is read back: ints stay ints, None stays None, exceptions are Python's.
# `__dict__` keeps undeclared attributes assignable (a test's or a caller's own, as on the class in .py).

cdef class Plant:
    cdef dict __dict__
    cdef public object c, n_states, _f, max_dt_s, _rk4, _k, x, source_v, series_ohm, held, wheel_locked
    cdef public object _push_torque_n_m, push_until_s, t_s

    cpdef _derivatives(self, x)
    cpdef lean_acceleration(self)
    cpdef set_wheel_drive(self, source_v, series_ohm)