"""The MPU-9250 driver against the register-level emulated chip: scales, ASA, axes, reset, FIFO."""

import math

import pytest

from imu_fixtures import ACC_CHIP, GYR_CHIP, MAG_AK, constant_source, emulated, read_every
from sbmb.core.messages import STALE
from sbmb.errors import REGISTER, ConfigError, SensorFault
from sbmb.hal.imu_frames import asa_factor
from sbmb.hal.mpu9250 import MPU9250, RESET_TIMEOUT_US

G = 9.80665
THESIS_ALIGNMENT = ("-y", "-x", "-z")


def exact(**kw):
    """A noiseless chip and a driver that accepts its repeated samples."""
    clock, chip = emulated(constant_source(noise=False, **kw))
    return clock, chip


@pytest.mark.parametrize("accel_range_g", [2, 4, 8, 16])
@pytest.mark.parametrize("gyro_range_dps", [250, 500, 1000, 2000])
def test_every_full_scale_reads_the_chip_within_half_an_lsb(accel_range_g, gyro_range_dps):
    clock, chip = exact()
    imu = MPU9250(chip, clock, accel_range_g=accel_range_g, gyro_range_dps=gyro_range_dps,
                  alignment=THESIS_ALIGNMENT, stuck_samples=0, accel_saturation_limit=100)
    imu.start()
    sample = read_every(imu, clock, 3)[-1]
    # body x = -chip y, body y = -chip x, body z = -chip z
    acc_want = (-ACC_CHIP[1], -ACC_CHIP[0], -ACC_CHIP[2])
    gyr_want = (-GYR_CHIP[1], -GYR_CHIP[0], -GYR_CHIP[2])
    acc_lsb = G * accel_range_g / 32768.0
    gyr_lsb = math.radians(gyro_range_dps / 32768.0) * 1.001  # datasheet LSB/(deg/s) is rounded
    for got, want in zip(sample.acc, acc_want):
        if abs(want) < accel_range_g * G:
            assert abs(got - want) <= acc_lsb / 2 + 1e-9
        else:  # beyond full scale: the chip saturates at the range
            assert abs(got) == pytest.approx(accel_range_g * G, rel=1e-3)
    for got, want in zip(sample.gyr, gyr_want):
        assert abs(got - want) <= gyr_lsb / 2 + 1e-9


def test_the_full_scale_register_really_changes_the_scale():
    """3 g saturates at +-2 g but not at +-4 g: the chip quantizes at the configured scale."""
    acc = (3 * G, 0.0, -G)
    readings = {}
    for rng in (2, 4):
        clock, chip = exact(acc=acc)
        imu = MPU9250(chip, clock, accel_range_g=rng, mag=False, stuck_samples=0)
        imu.start()
        readings[rng] = read_every(imu, clock, 1)[0].acc[0]
    assert readings[2] == pytest.approx(2 * G, rel=1e-3)
    assert readings[4] == pytest.approx(3 * G, abs=G * 4 / 32768)


def test_magnetometer_applies_asa_and_maps_ak8963_axes_to_the_body():
    asa = (176, 100, 200)
    clock, chip = emulated(asa=asa)
    imu = MPU9250(chip, clock, alignment=THESIS_ALIGNMENT)
    imu.start()
    assert imu.magnetometer.asa == asa
    mags = [s.mag for s in read_every(imu, clock, 5) if s.mag is not None]
    assert mags, "no magnetometer sample in 50 ms at 100 Hz"
    # AK8963 -> chip: x = ak y, y = ak x, z = -ak z; chip -> body: x = -y, y = -x, z = -z.
    chip_frame = (MAG_AK[1], MAG_AK[0], -MAG_AK[2])
    want = (-chip_frame[1], -chip_frame[0], -chip_frame[2])  # = (-ak x, -ak y, +ak z)
    ak_axis_of_body = (0, 1, 2)
    for got, w, ak_axis in zip(mags[-1], want, ak_axis_of_body):
        lsb = 0.15 * asa_factor(asa[ak_axis])
        assert abs(got - w) <= lsb / 2 + 1e-9


def test_without_asa_the_field_would_be_wrong():
    """Guards the ASA test: the emulated sensor's raw counts differ from field / 0.15 when ASA != 128."""
    clock, chip = emulated(asa=(200, 200, 200))
    imu = MPU9250(chip, clock)
    imu.start()
    read_every(imu, clock, 3)
    raw_x = int.from_bytes(bytes(chip.ak[3:5]), "little", signed=True)
    assert abs(raw_x * 0.15 - MAG_AK[0]) > 1.0


def test_level_chip_face_up_reads_gravity_up_in_frd():
    """Default alignment (chip face up, x forward): specific force (0, 0, -g) at rest."""
    clock, chip = exact(gyr=(0.0, 0.0, 0.0), acc=(0.0, 0.0, G))
    imu = MPU9250(chip, clock, mag=False, stuck_samples=0)
    imu.start()
    acc = read_every(imu, clock, 1)[0].acc
    assert acc[0] == 0 and acc[1] == 0
    assert acc[2] == pytest.approx(-G, abs=G * 4 / 32768)


def test_start_follows_the_datasheet_sequence():
    clock, chip = emulated()
    imu = MPU9250(chip, clock)
    assert imu.state == "new"
    with pytest.raises(SensorFault, match="not running"):
        imu.read()
    imu.start()
    assert imu.state == "run"
    assert chip.ignored_mode_changes == 0  # powered down before every AK8963 mode change
    assert chip.regs[0x37] == 0x02 and chip.ak[0x0A] == 0x16
    assert chip.regs[0x6A] == 0x40 and chip.regs[0x23] == 0xF8  # FIFO on: temperature, gyro, accel
    assert imu.part == "MPU-9250"


@pytest.mark.parametrize("reset_time_us", [3000, 37000])
def test_reset_is_confirmed_by_polling_not_by_a_blind_wait(reset_time_us):
    """The driver goes on as soon as WHO_AM_I and PWR_MGMT_1 read their reset values again."""
    clock, chip = emulated(reset_time_us=reset_time_us)
    imu = MPU9250(chip, clock)
    imu.start()
    assert reset_time_us <= imu.reset_us <= reset_time_us + 1000  # polled every millisecond
    assert clock.now_us() < reset_time_us + 20000  # configuration, AK8963 and the first sample included


def test_a_chip_that_never_comes_back_from_reset_is_a_fault():
    clock, chip = emulated(reset_time_us=10 ** 9)
    imu = MPU9250(chip, clock)
    with pytest.raises(SensorFault, match="did not come back from its reset .* within 100 ms") as err:
        imu.start()
    assert err.value.reason == REGISTER and imu.state == "fault"
    assert RESET_TIMEOUT_US <= clock.now_us() <= RESET_TIMEOUT_US + 2000


def test_sample_rate_and_dlpf_registers():
    clock, chip = emulated()
    imu = MPU9250(chip, clock, sample_rate_hz=200, dlpf_hz=20)
    imu.start()
    assert chip.output_rate_hz() == 200
    assert chip.regs[0x1A] == 0x40 | 4 and chip.regs[0x1D] == 4  # FIFO_MODE | DLPF_CFG, A_DLPF_CFG


def test_every_sample_since_the_last_read_is_averaged():
    """At 1 kHz each 10 ms read takes ten FIFO samples; a gyro alternating +-1 rad/s averages to 0."""
    def alternating(t_s):
        return (1.0 if round(t_s * 1000) % 2 else -1.0, 0.0, 0.0), ACC_CHIP, MAG_AK

    clock, chip = emulated(alternating)
    imu = MPU9250(chip, clock, alignment=("+x", "+y", "+z"), stuck_samples=0, sample_rate_hz=1000,
                  dlpf_hz=184)
    imu.start()
    before = imu.counters["fifo_samples"]
    samples = read_every(imu, clock, 5)
    assert imu.counters["fifo_samples"] - before == 50
    assert all(abs(s.gyr[0]) < 0.01 for s in samples[1:])  # one sample of the ten would read +-1 rad/s


def test_reading_faster_than_the_sample_rate_holds_and_flags_the_last_sample():
    clock, chip = emulated()
    imu = MPU9250(chip, clock, sample_rate_hz=100, mag=False)
    imu.start()
    samples = read_every(imu, clock, 6, dt_us=5000)
    stale = [bool(s.flags & STALE) for s in samples]
    assert stale.count(True) == 3 and stale.count(False) == 3
    for before, held in zip(samples, samples[1:]):
        if held.flags & STALE:
            assert held.acc == before.acc and held.gyr == before.gyr
    assert imu.counters["stale_samples"] == 3


def test_temperature_is_converted():
    clock, chip = emulated(temperature_degc=31.5)
    imu = MPU9250(chip, clock)
    imu.start()
    read_every(imu, clock, 1)
    assert imu.temperature_degc == pytest.approx(31.5, abs=0.01)


@pytest.mark.parametrize("key, value, words", [
    ("accel_range_g", 3, "2, 4, 8, 16"),
    ("gyro_range_dps", 300, "250, 500, 1000, 2000"),
    ("dlpf_hz", 50, "dlpf_hz"),
    ("sample_rate_hz", 300, "1000 / n"),
    ("stale_limit", -1, "stale_limit = -1 is out of range: expected at least 0"),
    ("retries", 2.5, "retries: expected an integer, got 2.5"),
    ("sample_rate_hz", "fast", "sample_rate_hz: expected an integer, got 'fast'"),  # was a TypeError
    ("mag", "yes", "mag = 'yes': expected true or false"),
    ("alignment", ("+x", "+y", "-z"), "mirror"),
    ("alignment", ("+x", "+x", "+z"), "twice"),
    ("alignment", ("+x", "+q", "+z"), "+q"),
    ("colour", "red", "unknown setting"),
])
def test_bad_settings_name_the_key(key, value, words):
    clock, chip = emulated()
    with pytest.raises(ConfigError, match=words.replace("+", r"\+")):
        MPU9250(chip, clock, **{key: value})
