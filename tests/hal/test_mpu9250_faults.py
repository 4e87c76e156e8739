"""Fault cases of the MPU-9250 driver over the emulated chip: each ends in counters or a SensorFault."""

import pytest

from imu_fixtures import emulated, read_every
from sbmb.errors import SensorFault
from sbmb.hal.mpu9250 import MPU9250


def running(**chip_kw):
    clock, chip = emulated(**chip_kw)
    imu = MPU9250(chip, clock)
    imu.start()
    return clock, chip, imu


def test_mpu9255_is_accepted():
    _, _, imu = running(who_am_i=0x73)
    assert imu.part == "MPU-9255"


@pytest.mark.parametrize("who", [0x70, 0x75])
def test_parts_without_magnetometer_are_named(who):
    clock, chip = emulated(who_am_i=who)
    imu = MPU9250(chip, clock)
    with pytest.raises(SensorFault, match="0x%02X.*no magnetometer.*mag = false" % who):
        imu.start()
    assert imu.state == "fault"


def test_part_without_magnetometer_runs_with_mag_off():
    clock, chip = emulated(who_am_i=0x70, ak8963_present=False)
    imu = MPU9250(chip, clock, mag=False)
    imu.start()
    sample = read_every(imu, clock, 1)[0]
    assert sample.mag is None and sample.acc[2] != 0


@pytest.mark.parametrize("who, words", [(0x68, "MPU-6050"), (0x12, "unknown part")])
def test_wrong_who_am_i_names_value_and_meaning(who, words):
    clock, chip = emulated(who_am_i=who)
    with pytest.raises(SensorFault, match="WHO_AM_I \\(0x75\\) reads 0x%02X: %s.*expected 0x71" % (who, words)):
        MPU9250(chip, clock).start()


def test_nothing_at_the_address():
    clock, chip = emulated()
    with pytest.raises(SensorFault, match="no MPU-9250 answers.*0x69"):
        MPU9250(chip, clock, address=0x69).start()


def test_ak8963_absent():
    clock, chip = emulated(ak8963_present=False)
    imu = MPU9250(chip, clock)
    with pytest.raises(SensorFault, match="no AK8963.*0x0C.*mag = false"):
        imu.start()
    assert imu.counters["io_errors"] == 4 and imu.counters["faults"] == 1


def test_stuck_drdy_counts_stale_samples_then_faults_and_start_recovers():
    clock, chip, imu = running()
    read_every(imu, clock, 3)
    chip.stuck_drdy = True
    read_every(imu, clock, 5)  # stale_limit = 5: tolerated, counted
    assert imu.counters["stale_samples"] == 5
    with pytest.raises(SensorFault, match="data-ready.*6 reads"):
        read_every(imu, clock, 1)
    assert imu.state == "fault"
    with pytest.raises(SensorFault, match="not running"):
        imu.read()
    chip.stuck_drdy = False
    imu.start()
    assert read_every(imu, clock, 1)[0].acc[2] != 0 and imu.state == "run"


def test_magnetometer_stuck_drdy_gives_no_mag_then_faults():
    clock, chip, imu = running()
    read_every(imu, clock, 3)
    chip.mag_stuck_drdy = True
    samples = read_every(imu, clock, 50)
    assert all(s.mag is None for s in samples[1:])
    with pytest.raises(SensorFault, match="AK8963 data-ready"):
        read_every(imu, clock, 2)


def test_overflow_burst_drops_those_samples_only():
    clock, chip, imu = running()
    read_every(imu, clock, 3)
    chip.mag_overflow_samples = 7
    burst = read_every(imu, clock, 7)
    after = read_every(imu, clock, 3)
    assert all(s.mag is None for s in burst)
    assert all(s.mag is not None for s in after[1:])
    assert imu.counters["mag_overflows"] == 7


def test_persistent_overflow_faults():
    clock, chip, imu = running()
    chip.mag_overflow_samples = 10**6
    with pytest.raises(SensorFault, match="overflow.*101 samples"):
        read_every(imu, clock, 200)


def test_a_real_overflow_from_a_strong_field():
    clock, chip = emulated(source=lambda t: ((0.0, 0.0, 0.0), (0.0, 0.0, 9.8), (4000.0, 1000.0, 0.0)))
    imu = MPU9250(chip, clock)
    imu.start()
    assert all(s.mag is None for s in read_every(imu, clock, 5))
    assert imu.counters["mag_overflows"] >= 4


def test_slow_reads_count_magnetometer_overruns():
    clock, chip, imu = running()
    read_every(imu, clock, 5, dt_us=25000)
    assert imu.counters["mag_overruns"] >= 4


def test_intermittent_oserror_is_retried_and_counted():
    clock, chip, imu = running()
    chip.oserror_every = 3  # errno 121 on every third transfer
    samples = read_every(imu, clock, 200)
    assert len(samples) == 200 and all(s.acc[2] != 0 for s in samples)
    assert imu.counters["io_errors"] >= 100 and imu.counters["io_recovered"] == imu.counters["io_errors"]
    assert imu.state == "run"


def test_persistent_oserror_faults_naming_errno_121():
    clock, chip, imu = running()
    chip.oserror_every = 1
    with pytest.raises(SensorFault, match="0x3A failed after 4 tries \\(errno 121"):
        imu.read()
    assert imu.state == "fault"


def test_hanging_bus_faults_at_the_first_timeout_without_retrying():
    clock, chip, imu = running()
    chip.hang_us = 1000000  # the Linux adapter gives up after 1 s
    t0 = clock.now_us()
    with pytest.raises(SensorFault, match="errno 110: bus timed out"):
        imu.read()
    assert clock.now_us() - t0 == 1000000
    assert imu.counters["io_errors"] == 1
