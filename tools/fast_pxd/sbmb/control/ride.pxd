# Augmenting declarations for the compiled build (tools/build_fast.py): RideControl becomes an extension
# type, the attributes every __init__ sets slots instead of an instance dict, and the methods they call on
# themselves cpdef (an instance's or a subclass's own still wins). Each attribute stays a Python object (no
# C type), so what is stored is what is read back (ints stay ints, None stays None); `__dict__` keeps every
# other attribute assignable, as on the class in the .py.

cdef class RideControl:
    cdef dict __dict__
    cdef public object board, drive, servo, driver, speed, speed_check, top_speed_m_s, accel_m_s2
    cdef public object steer_rate_rad_s, kp_v_s_m, ki_v_m, voltage_max_v, pwm_max, max_drive_pwm
    cdef public object target_speed_m_s, target_steer_rad, drive_pwm, drive_voltage_v, servo_command_rad
    cdef public object _setpoint, _accel_m_s2, _integral_v, _dt_s, events, on_line
    cpdef _set_drive(self, pwm)
