# Augmenting declarations for the compiled build (tools/build_fast.py): SpeedEstimator becomes an extension
# type, the attributes every __init__ sets slots instead of an instance dict, and the methods they call on
# themselves cpdef (an instance's or a subclass's own still wins). Each attribute stays a Python object (no
# C type), so what is stored is what is read back (ints stay ints, None stays None); `__dict__` keeps every
# other attribute assignable, as on the class in the .py.

cdef class SpeedEstimator:
    cdef dict __dict__
    cdef public object drive, driver, sensor, sensor_tau_s, pulse_distance_m, max_resist_n, _rest_holds
    cdef public object speed_m_s, _since_reading_s, _pulses, _moving_s, _moving_m, resist_n

    cpdef _bound(self, v, moving_s)
    cpdef _correct(self, v, command_v, dt_s)
    cpdef _learn(self, predicted, corrected, over_s)
    cpdef reset(self, speed_m_s=*)
