# Augmenting declarations for the compiled build (tools/build_fast.py): the simulated board's classes
# become extension types, their attributes slots (Python objects: what is stored is what is read back)
# instead of an instance dict; `__dict__` keeps every other attribute assignable (a board's
# scripted_arm_s, a test's replacement of its imu or motors, `simulated` over the class's).

cdef class SimImu:
    cdef dict __dict__
    cdef public object board, model, counters, saturation


cdef class SimMotor:
    cdef dict __dict__
    cdef public object board, driver, pwm_max, pwm, measures_latency, sign
    cpdef set_pwm(self, pwm)


cdef class SimBoard:
    cdef dict __dict__
    cdef public object params, wiring, setup, plant, _imu_motion_4state, clock, imu_model, imu, timing
    cdef public object compute_due, supply, wheel_driver, drive_driver, wheel_motor, drive_motor, _drivers
    cdef public object _k_e_v_s, _supply_current_a, _history, _gyro_sample_s, _last_read_s, latency_s
    cdef public object has_drive, has_steer, _servo, steer_servo, hand_motion, _servo_angle_deg
    cdef public object wheel_encoder, speed_sensor, commands, wheel_angle_rad, hold_until_s, _pushes
    cdef public object _step_by_step, _driven_at_s, _driver_hold_s, waits
    cpdef _advance(self, t0_us, t1_us)
    cpdef _advance_sampling(self, t_s, dt_s, instants)
    cpdef _drive_actuators(self)
    cpdef _drivers_due(self, t_s)
    cpdef _imu_motion(self)
    cpdef _motion_at(self, t_s, parts)
    cpdef _remember_motion(self, t_s=*)
    cpdef _snapshot_times(self, t0_s, t1_s)
    cpdef catch_up(self)
    cpdef true_imu_motion(self)

cdef class SimServo:
    cdef dict __dict__
    cdef public object centre_deg, min_deg, max_deg, reverse, true_centre_deg, true_reversed, angle_deg
    cdef public object horn_deg

cdef class SimEncoder:
    cdef dict __dict__
    cdef public object board, _last_counts, _last_t_us

