"""The MPU-9250 driver against the register-level emulated chip: scales, ASA, axes, state machine."""

import math

import pytest

from imu_fixtures import ACC_CHIP, GYR_CHIP, MAG_AK, constant_source, emulated, read_every
from sbmb.errors import ConfigError, SensorFault
from sbmb.hal.ak8963 import asa_factor
from sbmb.hal.mpu9250 import MPU9250

G = 9.80665
THESIS_ALIGNMENT = ("-y", "-x", "-z")


def expected_body(alignment_signs, v):
    return tuple(sign * v[i] for i, sign in alignment_signs)


@pytest.mark.parametrize("accel_range_g", [2, 4, 8, 16])
@pytest.mark.parametrize("gyro_range_dps", [250, 500, 1000, 2000])
def test_every_full_scale_reads_the_chip_within_half_an_lsb(accel_range_g, gyro_range_dps):
    clock, chip = emulated()
    imu = MPU9250(chip, clock, accel_range_g=accel_range_g, gyro_range_dps=gyro_range_dps,
                  alignment=THESIS_ALIGNMENT)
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
        clock, chip = emulated(constant_source(acc=acc))
        imu = MPU9250(chip, clock, accel_range_g=rng, mag=False)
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
    clock, chip = emulated(constant_source(gyr=(0.0, 0.0, 0.0), acc=(0.0, 0.0, G)))
    imu = MPU9250(chip, clock, mag=False)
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
    assert imu.part == "MPU-9250"


def test_sample_rate_and_dlpf_registers():
    clock, chip = emulated()
    imu = MPU9250(chip, clock, sample_rate_hz=200, dlpf_hz=20)
    imu.start()
    assert chip.output_rate_hz() == 200
    assert chip.regs[0x1A] == 4 and chip.regs[0x1D] == 4


def test_reading_faster_than_the_sample_rate_counts_stale_samples():
    clock, chip = emulated()
    imu = MPU9250(chip, clock, sample_rate_hz=100, mag=False)
    imu.start()
    read_every(imu, clock, 1)  # takes the sample latched during start-up
    read_every(imu, clock, 6, dt_us=5000)
    assert imu.counters["stale_samples"] == 3
    assert imu.counters["samples"] == 7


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
    ("alignment", ("+x", "+y", "-z"), "mirror"),
    ("alignment", ("+x", "+x", "+z"), "twice"),
    ("alignment", ("+x", "+q", "+z"), "+q"),
    ("colour", "red", "unknown setting"),
])
def test_bad_settings_name_the_key(key, value, words):
    clock, chip = emulated()
    with pytest.raises(ConfigError, match=words.replace("+", r"\+")):
        MPU9250(chip, clock, **{key: value})
