# Augmenting declarations for the compiled build (tools/build_fast.py): ImuMonitor and CaptureRegion become
# extension types, the attributes every __init__ sets slots instead of an instance dict. Each stays a Python
# object (no C type), so what is stored is what is read back (ints stay ints, None stays None); `__dict__`
# keeps every other attribute assignable, as on the class in the .py.

cdef class ImuMonitor:
    cdef dict __dict__
    cdef public object gyro_sat, acc_sat, gyro_jump, period_s, stuck_samples, max_age_us, acc_clip_samples
    cdef public object window
    cpdef _garbage(self, gyr, acc)
    cpdef _stuck(self, gyr, acc)
    cpdef _timing(self, now_us, t_us, stale, repeats=*)

cdef class CaptureRegion:
    cdef dict __dict__
    cdef public object rates, wheels, limits, margin_rad
    cpdef lean_limit_rad(self, lean_rad, rate_rad_s, wheel_rad_s)

