# Augmenting declarations for the compiled build (tools/build_fast.py): SaturationWatch becomes an extension
# type, the attributes every __init__ sets slots instead of an instance dict. Each stays a Python object (no
# C type), so what is stored is what is read back (ints stay ints, None stays None); `__dict__` keeps every
# other attribute assignable, as on the class in the .py.

cdef class SaturationWatch:
    cdef dict __dict__
    cdef public object name, accel_range_g, gyro_range_dps, counters, accel_limit, gyro_limit, _reads

