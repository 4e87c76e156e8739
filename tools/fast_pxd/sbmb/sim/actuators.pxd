# Augmenting declarations for the compiled build (tools/build_fast.py): the drivers become extension
# types, their attributes slots (Python objects: what is stored is what is read back) instead of an
# instance dict; `__dict__` keeps undeclared attributes assignable. The chip is an L293DBridge
# (sbmb.control.actuator_model's extension type): this module is loaded from the build only with that one.

from sbmb.control.actuator_model cimport L293DBridge


cdef class L293DChip(L293DBridge):
    cdef public object thermal_resistance_c_per_w, thermal_time_constant_s, shutdown_temp_c
    cdef public object recovery_temp_c, ambient_temp_c, quiescent_w, continuous_a, peak_a, temperature_c
    cdef public object max_temperature_c, shut_down, shutdowns, channels
    cpdef heat(self, channel, dt_s)


cdef class ScheduledOutput:
    cdef dict __dict__
    cdef public object t_s, _pending


cdef class IdealDriver(ScheduledOutput):
    cdef public object pwm_max, pwm, _pwm_out, applied_voltage_v, supply_current_a


cdef class L293DChannel(ScheduledOutput):
    cdef public L293DChip chip  # its chip's (L293DChip.channel makes every channel)
    cdef public object motor_resistance_ohm, motor_inductance_h, generator, dead_time_s, decay
    cdef public object pwm, direction, duty, _off_until_s, _source_v, _series_ohm, applied_voltage_v
    cdef public object current_a, supply_current_a, power_w, peak_current_a, overload_s

    cpdef _dissipation_w(self, duty, on_q, off_q, off_drop_v0)