"""The simulated bike's hardware as configured and its idealized twin, for figures side by side.

`ideal_actuator(params)`: a lossless H-bridge fed by a supply of [actuator] supply_voltage_v that never
sags (what the simulation assumed before the hardware was modelled). `ideal_timing(params, latency_s)`:
the IMU read and the computation take no time, the chip's samples are the truth of the instant they are
read, and the PWM reaches the pins `latency_s` after it is written (a pure delay, for latency studies).
`thesis_model(params)`: both, on the thesis's 3-state plant (the figures of DESIGN.md section 5).

`without_driver_model(params)` changes a belief, not a simulated bike: a controller that knows neither
its driver nor the motor's friction (the command is the terminal voltage, the wheel spins freely), as
every controller did before sbmb.control.driver_model; the benchmarks' `--no-driver-model` compares it.
"""

IDEAL_ACTUATOR = {"actuator__driver": "ideal", "battery__model": "ideal"}
NO_DRIVER_MODEL = {"actuator__driver": "ideal", "motor__viscous_friction_n_m_s": 0.0,
                   "motor__static_friction_n_m": 0.0}
IDEAL_TIMING = {"timing__i2c_clock_hz": 0.0, "timing__imu_dlpf_hz": 0, "timing__imu_sample_rate_hz": 0.0,
                "timing__compute_us": 0.0, "timing__bridge_baud": 0}


def ideal_actuator(params):
    return params.replace(**IDEAL_ACTUATOR)


def ideal_timing(params, latency_s=0.0):
    return params.replace(timing__actuation_delay_us=1e6 * latency_s, **IDEAL_TIMING)


def ideal_hardware(params):
    """Both: the simulation as it was before the hardware was modelled."""
    return ideal_timing(ideal_actuator(params))


def thesis_model(params):
    """The thesis's simulation: the 3-state plant (no inductance, no friction) on idealized hardware."""
    return ideal_hardware(params).replace(sim__plant="3state", motor__viscous_friction_n_m_s=0.0,
                                          motor__static_friction_n_m=0.0)  # believed as simulated


def without_driver_model(params):
    return params.replace(**NO_DRIVER_MODEL)
