"""The imu_read benchmark runs and measures what it says (no timing asserts)."""

import argparse

from sbmb.bench import imu_read


def test_benchmark_prints_every_row(capsys):
    assert imu_read.run(argparse.Namespace(reads=40)) == 0
    out = capsys.readouterr().out
    for words in ("ours, CPython, driver + emulated chip", "peer micropython-mpu9250", "driver alone",
                  "I2C wire, ours at 400 kHz", "loop budget"):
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


def test_the_peer_reads_the_same_chip_correctly():
    """The peer's figure is for a working read: its values match the chip's (chip frame, its own units)."""
    import pytest

    from sbmb.core.clock import VirtualClock
    from sbmb.sim.emulated_mpu9250 import EmulatedMPU9250

    clock = VirtualClock()
    chip = EmulatedMPU9250(clock, imu_read._source)
    peer = imu_read.open_peer(clock, chip)
    if peer is None:
        pytest.skip("micropython-mpu9250 (bench extra) not installed")
    clock.advance_us(130000)  # its magnetometer mode is 8 Hz (and it does not look at DRDY)
    gyr, acc, mag = imu_read._source(0.0)
    assert peer.acceleration == pytest.approx(acc, abs=2 * 9.80665 / 16384)  # its default: +-2 g
    assert peer.gyro == pytest.approx(gyr, abs=0.001)
    assert peer.magnetic == pytest.approx(mag, abs=0.2)  # 8 Hz mode, ASA applied, AK8963 axes
    import sys
    assert "machine" not in sys.modules  # the MicroPython shims were removed again
