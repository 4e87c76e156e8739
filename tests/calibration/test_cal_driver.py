"""Calibration through the real MPU-9250 driver on the register-level emulated chip, mounted as on the
Pi board (chip axes swapped and inverted): the fit in the body frame recovers the chip's distortion
carried into the body frame."""

import numpy as np

from sbmb.calibration.collect import AccelCollector, MagCollector, collect
from sbmb.sim.calibration_motion import DEMO_DISTORTION, SCRIPTS
from sbmb.core.clock import VirtualClock
from sbmb.hal.mpu9250 import MPU9250
from sbmb.params import load_params
from sbmb.sim.emulated_mpu9250 import EmulatedMPU9250
from sbmb.sim.imu_model import ImuErrorModel

PARAMS = load_params().replace(**DEMO_DISTORTION)
ALIGNMENT = ("-y", "-x", "-z")                          # pi.toml: chip axis along body x, y, z
CHIP_TO_BODY = np.array([[0, -1, 0], [-1, 0, 0], [0, 0, -1]], float)


def driver_through_script(sensor):
    """(driver, clock, duration) with the chip carried through the sensor's motion script."""
    script = SCRIPTS[sensor]()
    model = ImuErrorModel(PARAMS, 1000.0, seed=4)
    gravity = np.array([0.0, 0.0, -PARAMS.bike.g_m_s2])
    field = np.array(PARAMS.sensor_model.mag_field_ut)

    def source(t_s):  # the script moves the chip's own frame
        rotation, rate = script.at(t_s)
        return model.chip_values(tuple(rate), tuple(rotation.T @ gravity), tuple(rotation.T @ field))

    clock = VirtualClock()
    driver = MPU9250(EmulatedMPU9250(clock, source), clock, alignment=ALIGNMENT)
    driver.start()
    return driver, clock, script.duration_s


def test_magnetometer_calibration_through_the_driver():
    driver, clock, duration_s = driver_through_script("mag")
    cal = collect(driver, clock, MagCollector(kind="full"), 100.0, duration_s + 1.0).fit()
    soft = np.array(DEMO_DISTORTION["sensor_model__mag_soft_iron"])
    b_true = CHIP_TO_BODY @ DEMO_DISTORTION["sensor_model__mag_hard_iron_ut"]
    a_true = CHIP_TO_BODY @ np.linalg.inv(soft) @ CHIP_TO_BODY.T * np.cbrt(np.linalg.det(soft))
    assert np.abs(cal.hard_iron - b_true).max() < 0.1
    assert np.abs(cal.soft_iron - a_true).max() < 0.003
    assert cal.quality["norm_spread_after_pct"] <= 1.0


def test_accelerometer_calibration_through_the_driver():
    driver, clock, duration_s = driver_through_script("accel")
    cal = collect(driver, clock, AccelCollector(), 100.0, duration_s + 1.0).fit()
    b_true = CHIP_TO_BODY @ DEMO_DISTORTION["sensor_model__accel_bias_m_s2"]
    m_true = (CHIP_TO_BODY @ np.diag(1.0 / np.array(DEMO_DISTORTION["sensor_model__accel_scale"]))
              @ CHIP_TO_BODY.T)
    assert np.abs(cal.bias - b_true).max() < 0.01
    assert np.abs(cal.matrix - m_true).max() < 0.002
    assert cal.quality["norm_spread_after_pct"] <= 0.5
