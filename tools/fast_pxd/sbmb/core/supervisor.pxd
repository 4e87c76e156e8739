# Augmenting declarations for the compiled build (tools/build_fast.py): Supervisor becomes an extension
# type, the attributes every __init__ sets slots instead of an instance dict. Each stays a Python object (no
# C type), so what is stored is what is read back (ints stay ints, None stays None); `__dict__` keeps every
# other attribute assignable, as on the class in the .py.

cdef class Supervisor:
    cdef dict __dict__
    cdef public object settings, arming, arm_max_lean_rad, arm_max_rate_rad_s, arm_agree_rad
    cdef public object fall_lean_rad, period_s, _stall_us, _overrun_us, _healthy_us, _still_us
    cdef public object _battery_cutoff_us, wheel_limit_rad_s, capture, imu, _calibrated_gyr_max
    cdef public object _calibrated_acc_max, state, calibrated, fault, fault_code, reason, armed_at_us
    cdef public object failsafes, events, t_us, _problem, _last_problem_us, _still_since_us
    cdef public object _low_battery_since_us, lean_rad, target_rad, acc_lean_rad, battery_v, link_ok

