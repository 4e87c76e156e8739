# Augmenting declarations for the compiled build (tools/build_fast.py): IdealDriverModel and
# L293DDriverModel become extension types, the attributes every __init__ sets slots instead of an instance
# dict. Each stays a Python object (no C type), so what is stored is what is read back (ints stay ints, None
# stays None); `__dict__` keeps every other attribute assignable, as on the class in the .py.

cdef class IdealDriverModel:
    cdef dict __dict__
    cdef public object voltage_max_v

cdef class L293DDriverModel:
    cdef dict __dict__
    cdef public object bridge, generator, decay, supply_v, voltage_max_v, pwm_max, resistance_ohm
    cdef public object inductance_h, k_e_v_s, _duties, _last_step, _slope, _kept_duty, _kept_emf
    cdef public object _kept_mean, _mean, _command, _d, _duty, _circuit
    cpdef _step_current(self, step, d, back_emf_v)

