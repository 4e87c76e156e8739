"""`sbmb sim --imu emulated`: the simulated board reads its IMU through the real MPU-9250 driver.

The board's sensor error model supplies the chip-frame values (`ImuErrorModel.chip_values`), the
register-level emulated chip quantizes them at the configured full scale, and `sbmb.hal.mpu9250`
reads and converts them as on the Pi. The driver starts (reset, configure, fuse ROM) on a boot clock
before the ride, so simulated time 0 is still the start of the ride; then chip and driver move to the
board's clock.
"""

from sbmb.core.clock import VirtualClock
from sbmb.hal.mpu9250 import MPU9250
from sbmb.sim.emulated_mpu9250 import EmulatedMPU9250

# The error model's chip axes are the body axes (its misalignment aside): identity alignment.
SIM_ALIGNMENT = ("+x", "+y", "+z")


def use_emulated_imu(board, **driver_settings):
    """Replaces `board.imu` with the driver over an emulated chip; returns the chip (fault injection)."""
    model = board.imu_model

    def source(t_s):
        return model.chip_values(*board.true_imu_motion())

    boot = VirtualClock(board.clock.now_us())
    chip = EmulatedMPU9250(boot, source)
    settings = {"accel_range_g": model.accel_full_scale_g, "gyro_range_dps": model.gyro_full_scale_dps,
                "alignment": SIM_ALIGNMENT}
    settings.update(driver_settings)
    imu = MPU9250(chip, boot, **settings)
    imu.start()
    chip.move_to_clock(board.clock)
    imu.clock = board.clock
    if imu.magnetometer is not None:
        imu.magnetometer.clock = board.clock
    board.imu = imu
    return chip
