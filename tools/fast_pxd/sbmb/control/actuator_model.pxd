# Augmenting declarations for the compiled build (tools/build_fast.py): PwmGenerator and L293DBridge become
# extension types, the attributes every __init__ sets slots instead of an instance dict. Each stays a Python
# object (no C type), so what is stored is what is read back (ints stay ints, None stays None); `__dict__`
# keeps every other attribute assignable, as on the class in the .py.
#
# chopper_mean_current with its floats as C doubles: the same operations in the same order (+ - * /
# round as CPython's; math.exp and math.log the C library's through pymath.pxd, with Python's errors);
# every value it returns is a float in the .py too (a true division or a float constant).
import cython
cimport pymath as math

cdef class PwmGenerator:
    cdef dict __dict__
    cdef public object kind, pwm_max, frequency_hz, period_s

cdef class L293DBridge:
    cdef dict __dict__
    cdef public object slope_ohm, high_side_v0, low_side_v0, diode_v0
    cpdef circuit(self, duty, supply_v, motor_resistance_ohm, decay)
    cpdef period_mean(self, duty, period_s, back_emf_v, supply_v, motor_resistance_ohm, inductance_h, decay)


@cython.locals(i_on=cython.double, i=cython.double, t_on=cython.double, t_off=cython.double,
               i_off=cython.double, tau_on=cython.double, tau_off=cython.double, a=cython.double,
               b=cython.double, peak=cython.double, t_zero=cython.double, on_q=cython.double,
               off_q=cython.double, i0=cython.double, i1=cython.double)
cpdef chopper_mean_current(double duty, double period_s, double back_emf_v, double on_v, double on_ohm,
                           double off_v, double off_ohm, double inductance_h)
