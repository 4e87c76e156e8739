# Augmenting declarations for the compiled build (tools/build_fast.py): the drivers become extension
# types, their attributes slots (Python objects: what is stored is what is read back) instead of an
# instance dict; `__dict__` keeps undeclared attributes assignable.

cdef class ScheduledOutput:
    cdef dict __dict__
    cdef public object t_s, _pending


cdef class IdealDriver(ScheduledOutput):
    cdef public object pwm_max, pwm, _pwm_out, applied_voltage_v, supply_current_a


cdef class L293DChannel(ScheduledOutput):
    cdef public object chip, motor_resistance_ohm, motor_inductance_h, generator, dead_time_s, decay
    cdef public object pwm, direction, duty, _off_until_s, _source_v, _series_ohm, applied_voltage_v
    cdef public object current_a, supply_current_a, power_w, peak_current_a, overload_s

    cpdef _dissipation_w(self, duty, on_q, off_q, off_drop_v0)