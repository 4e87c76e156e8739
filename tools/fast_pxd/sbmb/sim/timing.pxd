# Augmenting declarations for the compiled build (tools/build_fast.py): Timing becomes an extension type,
# the attributes every __init__ sets slots instead of an instance dict. Each stays a Python object (no C
# type), so what is stored is what is read back (ints stay ints, None stays None); `__dict__` keeps every
# other attribute assignable, as on the class in the .py.

cdef class Timing:
    cdef dict __dict__
    cdef public object compute_us, sample_period_s, newest, gyro_band_hz, accel_band_hz, _clock_hz
    cdef public object _overhead_us, actuation_delay_s, _pi_reads, gyro_delay_s, accel_delay_s, _before_us
    cdef public object _read_us

