"""Fault cases of the MPU-9250 driver over the emulated chip: each ends in counters, flagged samples or a
SensorFault with its reason; PX4's failure kinds injected into the chip, one by one."""

import pytest

from imu_fixtures import ACC_CHIP, GYR_CHIP, constant_source, emulated, read_every
from sbmb.core.messages import ACC_CLIPPED, GYR_CLIPPED, STALE
from sbmb.errors import (ABSENT, GARBAGE, IO, MAG, SATURATED, STALE as STALE_REASON, STUCK, WRONG_PART,
                         SensorFault)
from sbmb.hal.mpu9250 import MPU9250

G = 9.80665


def running(source=None, **driver_kw):
    clock, chip = emulated(source)
    imu = MPU9250(chip, clock, alignment=("+x", "+y", "+z"), **driver_kw)
    imu.start()
    return clock, chip, imu


def test_mpu9255_is_accepted():
    clock, chip = emulated(who_am_i=0x73)
    imu = MPU9250(chip, clock)
    imu.start()
    assert imu.part == "MPU-9255"


@pytest.mark.parametrize("who", [0x70, 0x75])
def test_parts_without_magnetometer_are_named(who):
    clock, chip = emulated(who_am_i=who)
    imu = MPU9250(chip, clock)
    with pytest.raises(SensorFault, match="0x%02X.*no magnetometer.*mag = false" % who) as err:
        imu.start()
    assert imu.state == "fault" and err.value.reason == WRONG_PART


def test_part_without_magnetometer_runs_with_mag_off():
    clock, chip = emulated(who_am_i=0x70, ak8963_present=False)
    imu = MPU9250(chip, clock, mag=False)
    imu.start()
    sample = read_every(imu, clock, 1)[0]
    assert sample.mag is None and sample.acc[2] != 0


@pytest.mark.parametrize("who, words", [(0x68, "MPU-6050"), (0x12, "unknown part")])
def test_wrong_who_am_i_names_value_and_meaning(who, words):
    clock, chip = emulated(who_am_i=who)
    with pytest.raises(SensorFault, match="WHO_AM_I \\(0x75\\) reads 0x%02X: %s.*expected 0x71"
                       % (who, words)):
        MPU9250(chip, clock).start()


def test_nothing_at_the_address():
    clock, chip = emulated()
    with pytest.raises(SensorFault, match="no MPU-9250 answers.*0x69") as err:
        MPU9250(chip, clock, address=0x69).start()
    assert err.value.reason == ABSENT


def test_ak8963_absent():
    clock, chip = emulated(ak8963_present=False)
    imu = MPU9250(chip, clock)
    with pytest.raises(SensorFault, match="no AK8963.*0x0C.*mag = false") as err:
        imu.start()
    assert imu.counters["io_errors"] == 4 and imu.counters["faults"] == 1 and err.value.reason == ABSENT


def test_stuck_drdy_holds_flagged_samples_then_faults_and_start_recovers():
    clock, chip, imu = running()
    read_every(imu, clock, 3)
    chip.stuck_drdy = True
    held = read_every(imu, clock, 5)  # stale_limit = 5: tolerated, flagged, counted
    assert all(s.flags & STALE for s in held) and imu.counters["stale_samples"] == 5
    with pytest.raises(SensorFault, match="no fresh data for 6 reads in a row \\(last: FIFO empty\\)") as err:
        read_every(imu, clock, 1)
    assert imu.state == "fault" and err.value.reason == STALE_REASON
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
    with pytest.raises(SensorFault, match="AK8963 data-ready") as err:
        read_every(imu, clock, 2)
    assert err.value.reason == MAG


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
    clock, chip, imu = running(constant_source(gyr=(0.0, 0.0, 0.0), acc=(0.0, 0.0, 9.8),
                                               mag=(4000.0, 1000.0, 0.0)))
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
    assert len(samples) == 200 and all(s.acc[2] != 0 and not s.flags for s in samples)
    assert imu.counters["io_errors"] >= 100 and imu.counters["io_recovered"] == imu.counters["io_errors"]
    assert imu.state == "run"


def test_a_chip_gone_from_the_bus_is_held_for_stale_limit_reads_then_faults_naming_errno_121():
    clock, chip, imu = running()
    read_every(imu, clock, 2)
    chip.oserror_every = 1
    held = read_every(imu, clock, 5)  # a brown-out's restart takes ~10 ms: ride through a few reads
    assert all(s.flags & STALE for s in held)
    with pytest.raises(SensorFault,
                       match="no fresh data for 6 reads .* failed after 4 tries \\(errno 121") as err:
        imu.read()
    assert imu.state == "fault" and err.value.reason == IO


def test_hanging_bus_faults_at_the_first_timeout_without_retrying():
    clock, chip, imu = running()
    chip.hang_us = 1000000  # the Linux adapter gives up after 1 s
    t0 = clock.now_us()
    with pytest.raises(SensorFault, match="errno 110: bus timed out"):
        imu.read()
    assert clock.now_us() - t0 == 1000000
    assert imu.counters["io_errors"] == 1


# --- saturation: tied to the configured full scale ---------------------------------------------------

class Motion:
    """A noisy constant motion that the test changes while the driver runs."""

    def __init__(self):
        self.gyr, self.acc = (0.0, 0.0, 0.0), (0.0, 0.0, G)
        self.noisy = constant_source()

    def __call__(self, t_s):
        gyr, acc, mag = self.noisy(t_s)
        return (tuple(a + b for a, b in zip(gyr, self.gyr)),
                tuple(a - b + c for a, b, c in zip(acc, ACC_CHIP, self.acc)), mag)


def test_accelerometer_beyond_4g_is_flagged_clipped_then_saturated():
    """At +-4 g a 5 g reading is clipped: flagged (the estimator leaves it out), then a fault that says
    saturated (the old driver had no flag, and fusion's fixed 16 g limit passed 4 g readings as gravity)."""
    motion = Motion()
    clock, chip, imu = running(motion, mag=False)
    motion.acc = (5 * G, 0.0, G)
    flagged = read_every(imu, clock, 10)
    assert all(s.flags & ACC_CLIPPED and not s.flags & GYR_CLIPPED for s in flagged)
    with pytest.raises(SensorFault,
                       match="accelerometer saturated at its \\+-4 g full scale \\(11 reads in a row") as err:
        read_every(imu, clock, 1)
    assert err.value.reason == SATURATED and imu.counters["accel_clipped"] == 11


def test_the_same_motion_is_measured_at_16g():
    motion = Motion()
    clock, chip, imu = running(motion, mag=False, accel_range_g=16)
    motion.acc = (5 * G, 0.0, G)
    sample = read_every(imu, clock, 20)[-1]
    assert sample.flags == 0 and sample.acc[0] == pytest.approx(5 * G, abs=0.02)


def test_gyroscope_beyond_its_range_faults_at_once_as_saturated():
    motion = Motion()
    clock, chip, imu = running(motion, mag=False)
    read_every(imu, clock, 2)
    motion.gyr = (10.0, 0.0, 0.0)  # 573 deg/s at +-500
    with pytest.raises(SensorFault, match="gyroscope saturated at its \\+-500 deg/s full scale") as err:
        read_every(imu, clock, 1)
    assert err.value.reason == SATURATED


# --- PX4's failure kinds, injected into the chip ------------------------------------------------------

def test_injected_off_is_an_io_fault_after_the_ride_through():
    clock, chip, imu = running()
    chip.inject("off")
    with pytest.raises(SensorFault, match="errno 121") as err:
        read_every(imu, clock, 6)
    assert err.value.reason == IO


def test_injected_stuck_output_is_found_by_its_bit_identical_samples():
    clock, chip, imu = running(sample_rate_hz=1000)
    read_every(imu, clock, 2)
    chip.inject("stuck")
    with pytest.raises(SensorFault, match="output stuck: 51 samples in a row are bit-identical") as err:
        read_every(imu, clock, 6)  # 50 samples at 1 kHz
    assert err.value.reason == STUCK


def test_injected_garbage_is_dropped_as_implausible_then_faults():
    clock, chip, imu = running()
    good = read_every(imu, clock, 2)[-1]
    chip.inject("garbage", seed=3)
    held = read_every(imu, clock, 5)
    assert all(s.flags & STALE and s.acc == good.acc for s in held)  # not one garbage value delivered
    with pytest.raises(SensorFault, match="implausible data: temperature") as err:
        read_every(imu, clock, 1)
    assert err.value.reason == GARBAGE and imu.counters["garbage_samples"] > 0


def test_injected_intermittent_transfers_are_retried():
    clock, chip, imu = running()
    chip.inject("intermittent", probability=0.2, seed=2)
    samples = read_every(imu, clock, 100)
    assert imu.state == "run" and imu.counters["io_recovered"] > 20
    assert sum(not s.flags & STALE for s in samples) > 90


def test_injected_slow_output_still_reads_but_fewer_samples():
    clock, chip, imu = running(sample_rate_hz=1000)
    before = imu.counters["fifo_samples"]
    chip.inject("slow", factor=10)  # 100 Hz instead of 1 kHz
    samples = read_every(imu, clock, 20)
    assert imu.counters["fifo_samples"] - before <= 22 and imu.state == "run"
    assert samples[-1].acc[2] == pytest.approx(ACC_CHIP[2], abs=0.01)


def test_injected_slow_beyond_the_loop_rate_faults_as_stale():
    clock, chip, imu = running(sample_rate_hz=1000)
    chip.inject("slow", factor=100)  # 10 Hz: most 10 ms reads find the FIFO empty
    with pytest.raises(SensorFault, match="no fresh data") as err:
        read_every(imu, clock, 30)
    assert err.value.reason == STALE_REASON


@pytest.mark.parametrize("kind, options",
                         [("wrong", {"gyro_offset_rad_s": (0.2, 0.0, 0.0), "accel_scale": 0.5}),
                          ("delayed", {"delay_s": 0.05})])
def test_injected_plausible_faults_pass_the_driver(kind, options):
    """Wrong and delayed data look like real data: only the estimators and the supervisor can tell."""
    step_at_s = 0.1
    noisy = constant_source(gyr=(0.0, 0.0, 0.0))

    def step(t_s):
        gyr, acc, mag = noisy(t_s)
        return (gyr[0] + (GYR_CHIP[0] if t_s >= step_at_s else 0.0), gyr[1], gyr[2]), acc, mag

    clock, chip, imu = running(step)
    chip.inject(kind, **options)
    samples = read_every(imu, clock, 30)
    assert imu.state == "run" and not any(s.flags for s in samples)
    if kind == "wrong":
        assert samples[-1].acc[2] == pytest.approx(ACC_CHIP[2] / 2, abs=0.01)
        assert samples[-1].gyr[0] == pytest.approx(GYR_CHIP[0] + 0.2, abs=0.01)
    else:
        t_seen = [s.t for s in samples if s.gyr[0] > GYR_CHIP[0] / 2][0]
        assert t_seen == pytest.approx(step_at_s + 0.05, abs=0.015)


def test_unknown_injection_is_refused():
    clock, chip = emulated()
    with pytest.raises(ValueError, match="unknown failure 'broken'; known: ok, off, stuck"):
        chip.inject("broken")
