# Augmenting declarations for the compiled build (tools/build_fast.py): BalanceLoop becomes an extension
# type, the attributes every __init__ sets slots instead of an instance dict. Each stays a Python object (no
# C type), so what is stored is what is read back (ints stay ints, None stays None); `__dict__` keeps every
# other attribute assignable, as on the class in the .py.

cdef class BalanceLoop:
    cdef dict __dict__
    cdef public object board, estimator, controller, supervisor, voltage_max_v, pwm_max, calibration_s
    cdef public object _calibration_us, calibration, sinks, ride, truth, timing
    cdef public object max_calibration_motion_rad_s, setpoint, measured, steer_cmd_rad, _posted, _changes
    cdef public object _requests, gyro_bias, _bias_sum, _bias_n, _rate_min, _rate_max, _t0_us, _last_us
    cdef public object lean_rad, lean_rate_rad_s, pwm, voltage_v, _raw, _sample, _stepped
    cdef public object _controller_armed_at_us, acc_lean_rad, _imu_failed_at_us, _calibration_ends_us
    cpdef _apply(self, voltage_v)
    cpdef _estimate(self, t_us, dt_s, sample)
    cpdef _publish(self, t_us, t_s)
    cpdef _rc_events(self, events)
    cpdef _read(self, t_us)
    cpdef _run_posted(self)
    cpdef _serve_requests(self, t_us)
    cpdef _supervise(self, t_us)

