# Augmenting declarations for the compiled build (tools/build_fast.py): TurnLean, the riding controllers and
# GainSchedule become extension types, the attributes every __init__ sets slots instead of an instance dict,
# and the methods they call on themselves cpdef (an instance's or a subclass's own still wins). Each
# attribute stays a Python object (no C type), so what is stored is what is read back (ints stay ints, None
# stays None); `__dict__` keeps every other attribute assignable, as on the class in the .py.

cdef class TurnLean:
    cdef dict __dict__
    cdef public object static, per_v2, max_lean_rad

cdef class _Riding:
    cdef dict __dict__
    cdef public object voltage_max_v, estimator, wheel_speed_rad_s
    cpdef reset(self)

cdef class RidingWheel(_Riding):
    cdef public object k_lean, k_rate, k_wheel, turn_lean

cdef class GainSchedule:
    cdef dict __dict__
    cdef public object speeds, gains, _between

cdef class RidingLQR(_Riding):
    cdef public object schedule, turn_lean, servo, turn_time_constant_s, steer_command_rad, steer_rad
    cdef public object _turn_lag_rad, turn_steer_rad
    cpdef reset(self)
    cpdef _turn_command(self, steer_rad, dt_s)
