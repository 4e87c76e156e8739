"""`sbmb sim --imu emulated`: the simulated board reads its IMU through the real MPU-9250 driver.

The board's sensor error model supplies the chip-frame values (`ImuErrorModel.chip_values`, its noise
set for the chip's internal rate: 1 kHz, 8 kHz at DLPF 250 Hz), the register-level emulated chip
samples them as the plant moves (a clock listener; the board clock hands time over in 1 ms pieces),
filters them with its DLPF model, quantizes them at the configured full scale and queues them in its
FIFO, and `sbmb.hal.mpu9250` reads and converts them as on the Pi, with the chip settings of the
configuration's [timing] (the shipped Pi board's [imu]: `chip_settings`). The driver starts
(reset, configure, fuse ROM) on a boot clock before the ride, so simulated time 0 is still the start
of the ride; then chip and driver move to the board's clock. The chip is returned for fault injection
(`chip.inject(...)`, `chip.brown_out()`: sbmb.sim.emulated_mpu9250).
"""

from sbmb.core.clock import VirtualClock
from sbmb.hal.alignment import format_alignment
from sbmb.hal.mpu9250 import MPU9250, SETTINGS, UNDIVIDED_RATE_HZ
from sbmb.sim.emulated_mpu9250 import EmulatedMPU9250

# The error model's chip axes are the body axes (its misalignment aside) unless its mounting says otherwise:
# then the driver is told the board file's alignment, as on the Pi.
SIM_ALIGNMENT = ("+x", "+y", "+z")
CHIP_RATE_HZ = 1000.0  # the chip's internal sampling with the DLPF on
STEP_US = 1000


def chip_settings(params):
    """The driver's dlpf_hz, sample_rate_hz and read as the configuration's [timing] has them (the shipped
    Pi board's [imu]); none where the timing is idealized (no filter or no sample rate)."""
    t = params.timing
    if not (t.imu_dlpf_hz and t.imu_sample_rate_hz):
        return {}
    return {"dlpf_hz": t.imu_dlpf_hz, "sample_rate_hz": int(t.imu_sample_rate_hz), "read": t.imu_read}


def use_emulated_imu(board, dlpf=True, **driver_settings):
    """Replaces `board.imu` with the driver over an emulated chip; returns the chip (fault injection).
    dlpf=False: an ideal chip (no filter model); driver_settings go to the MPU9250 driver."""
    model = board.imu_model
    chip_and_driver = chip_settings(board.params)
    chip_and_driver.update(driver_settings)
    model.set_rate_hz(UNDIVIDED_RATE_HZ if chip_and_driver.get("dlpf_hz") == 250 else CHIP_RATE_HZ)

    def source(t_s):
        return model.chip_values(*board.true_imu_motion())

    boot = VirtualClock(board.clock.now_us())
    chip = EmulatedMPU9250(boot, source, dlpf=dlpf)
    noiseless = model.gyro_noise_rad_s == 0.0 and model.accel_noise_m_s2 == 0.0
    settings = {"accel_range_g": model.accel_full_scale_g, "gyro_range_dps": model.gyro_full_scale_dps,
                "alignment": SIM_ALIGNMENT if model.alignment is None else format_alignment(model.alignment),
                # an ideal sensor repeats itself
                "stuck_samples": 0 if noiseless else SETTINGS["stuck_samples"][0]}
    settings.update(chip_and_driver)
    imu = MPU9250(chip, boot, **settings)
    imu.start()
    chip.move_to_clock(board.clock)
    imu.clock = board.clock
    if imu.magnetometer is not None:
        imu.magnetometer.clock = board.clock
    board.clock.max_step_us = STEP_US
    board.clock.add_listener(chip.advance)
    board.imu = imu
    return chip

