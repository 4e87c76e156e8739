# Augmenting declarations for the compiled build (tools/build_fast.py): the two-state Kalman filter's
# classes become extension types, the attributes every __init__ sets (or its reset()) slots instead of an
# instance dict. Each stays a Python object (no C type), so what is stored is what is read back; `__dict__`
# keeps every other attribute assignable. Kalman2's axis filters are AngleBiasKalmans (its __init__ makes
# them), so it calls their predict, correct and reset directly.

cdef class AngleBiasKalman:
    cdef dict __dict__
    cdef public object q_angle, q_bias, r_angle, p0_angle, p0_bias, angle, bias, p00, p01, p11
    cpdef reset(self, angle=*, bias=*)
    cpdef predict(self, rate, dt)
    cpdef correct(self, measured_angle, innovation=*)


cdef class Kalman2:
    cdef dict __dict__
    cdef public object settings, yaw, _started
    cdef public AngleBiasKalman roll_filter, pitch_filter
