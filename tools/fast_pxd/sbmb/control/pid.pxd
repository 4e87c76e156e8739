# Augmenting declarations for the compiled build (tools/build_fast.py): ThesisPID becomes an extension type,
# the attributes every __init__ sets slots instead of an instance dict, and the methods they call on
# themselves cpdef (an instance's or a subclass's own still wins). Each attribute stays a Python object (no
# C type), so what is stored is what is read back (ints stay ints, None stays None); `__dict__` keeps every
# other attribute assignable, as on the class in the .py.

cdef class ThesisPID:
    cdef dict __dict__
    cdef public object kp, ki, kd, pwm_max, volts_per_pwm, integral_deg_s, pwm, terms

