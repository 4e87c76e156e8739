# Augmenting declarations for the compiled build (tools/build_fast.py): PwmGenerator and L293DBridge become
# extension types, the attributes every __init__ sets slots instead of an instance dict. Each stays a Python
# object (no C type), so what is stored is what is read back (ints stay ints, None stays None); `__dict__`
# keeps every other attribute assignable, as on the class in the .py.

cdef class PwmGenerator:
    cdef dict __dict__
    cdef public object kind, pwm_max, frequency_hz, period_s

cdef class L293DBridge:
    cdef dict __dict__
    cdef public object slope_ohm, high_side_v0, low_side_v0, diode_v0

