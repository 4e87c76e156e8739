# Augmenting declarations for the compiled build (tools/build_fast.py): SteerServo becomes an extension
# type, the attributes every __init__ sets slots instead of an instance dict, and the methods they call on
# themselves cpdef (an instance's or a subclass's own still wins). Each attribute stays a Python object (no
# C type), so what is stored is what is read back (ints stay ints, None stays None); `__dict__` keeps every
# other attribute assignable, as on the class in the .py.

cdef class SteerServo:
    cdef dict __dict__
    cdef public object centre_deg, min_deg, max_deg, linkage_ratio, min_rad, max_rad, time_constant_s
    cdef public object max_rate_rad_s

