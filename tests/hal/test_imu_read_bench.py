"""The imu_read benchmark runs and measures what it says (no timing asserts)."""

import argparse

from sbmb.bench import imu_read


def test_benchmark_prints_every_row(capsys):
    assert imu_read.run(argparse.Namespace(reads=40)) == 0
    out = capsys.readouterr().out
    for words in ("driver + emulated chip", "driver alone", "wire time at 400 kHz", "loop budget"):
        assert words in out


def test_recorded_bus_gives_the_same_sample_as_the_chip():
    """The driver-alone figure converts real register contents, not zeros."""
    from sbmb.core.clock import VirtualClock
    from sbmb.hal.mpu9250 import MPU9250
    from sbmb.sim.emulated_mpu9250 import EmulatedMPU9250

    clock = VirtualClock()
    chip = EmulatedMPU9250(clock, imu_read._source)
    imu = MPU9250(chip, clock)
    imu.start()
    clock.advance_us(20000)
    live = imu.read()
    chip.regs[0x3A], chip.ak[0x02] = 0x01, 0x01
    imu.device.bus = imu.magnetometer.device.bus = imu_read.RecordedBus(chip)
    recorded = imu.read()
    assert recorded.acc == live.acc and recorded.gyr == live.gyr and recorded.mag == live.mag
    assert live.mag is not None and abs(live.acc[2]) > 9
