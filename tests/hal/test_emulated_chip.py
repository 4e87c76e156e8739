"""The emulated MPU-9250 + AK8963 follows the register maps (it is the oracle of the driver tests)."""

import math

import pytest

from imu_fixtures import MAG_AK, constant_source
from imu_fixtures import emulated as noisy_chip
from sbmb.sim.emulated_mpu9250 import ACCEL_DLPF, GYRO_DLPF

MPU, AK = 0x68, 0x0C


def emulated(source=None, **kw):
    """The chip on an exact, noiseless source: register values can be predicted to the bit."""
    return noisy_chip(source or constant_source(noise=False), **kw)


def write(chip, address, reg, value):
    chip.writeto_mem(address, reg, bytes([value]))


def read(chip, address, reg, n=1):
    data = chip.readfrom_mem(address, reg, n)
    return data[0] if n == 1 else data


def test_reset_values_and_h_reset():
    clock, chip = emulated()
    assert read(chip, MPU, 0x75) == 0x71 and read(chip, MPU, 0x6B) == 0x01
    write(chip, MPU, 0x1B, 0x18)
    write(chip, MPU, 0x6B, 0x80)
    with pytest.raises(OSError) as err:
        read(chip, MPU, 0x75)  # busy resetting: no acknowledge
    assert err.value.args[0] == 121
    clock.advance_us(10000)
    assert read(chip, MPU, 0x1B) == 0 and read(chip, MPU, 0x6B) == 0x01


def test_ak8963_is_reachable_only_through_bypass_with_the_master_off():
    clock, chip = emulated()
    with pytest.raises(OSError):
        read(chip, AK, 0x00)
    write(chip, MPU, 0x37, 0x02)
    assert read(chip, AK, 0x00) == 0x48
    write(chip, MPU, 0x6A, 0x20)  # I2C_MST_EN takes the auxiliary bus over
    with pytest.raises(OSError):
        read(chip, AK, 0x00)


def bypassed(**kw):
    clock, chip = emulated(**kw)
    write(chip, MPU, 0x37, 0x02)
    return clock, chip


def test_fuse_rom_reads_only_in_fuse_rom_mode_and_mode_changes_need_power_down():
    clock, chip = bypassed(asa=(10, 20, 30))
    assert read(chip, AK, 0x10, 3) == bytes(3)
    write(chip, AK, 0x0A, 0x0F)
    assert read(chip, AK, 0x10, 3) == bytes([10, 20, 30])
    write(chip, AK, 0x0A, 0x16)  # from fuse ROM straight to continuous: ignored
    assert read(chip, AK, 0x0A) == 0x0F and chip.ignored_mode_changes == 1
    write(chip, AK, 0x0A, 0x00)
    write(chip, AK, 0x0A, 0x16)
    assert read(chip, AK, 0x0A) == 0x16


def test_drdy_latches_and_st2_read_clears_it_dor_flags_a_missed_sample():
    clock, chip = bypassed()
    write(chip, AK, 0x0A, 0x16)
    assert read(chip, AK, 0x02) == 0
    clock.advance_us(10000)
    assert read(chip, AK, 0x02) == 0x01
    assert read(chip, AK, 0x02) == 0x01  # reading ST1 alone does not clear it
    read(chip, AK, 0x09)
    assert read(chip, AK, 0x02) == 0
    clock.advance_us(25000)  # two measurements, the first never read
    assert read(chip, AK, 0x02) == 0x03


@pytest.mark.parametrize("cntl1, ut_per_lsb, st2", [(0x16, 0.15, 0x10), (0x06, 0.6, 0x00)])
def test_output_resolution_follows_cntl1_bit(cntl1, ut_per_lsb, st2):
    clock, chip = bypassed(asa=(128, 128, 128))
    write(chip, AK, 0x0A, cntl1)
    clock.advance_us(10000)
    data = read(chip, AK, 0x02, 8)
    x = int.from_bytes(data[1:3], "little", signed=True)
    assert x == round(MAG_AK[0] / ut_per_lsb) and data[7] == st2


def test_int_status_clears_on_read_and_the_rate_follows_smplrt_div():
    clock, chip = emulated()
    write(chip, MPU, 0x1A, 0x03)
    write(chip, MPU, 0x19, 4)
    assert chip.output_rate_hz() == 200
    write(chip, MPU, 0x1A, 0x00)  # DLPF off: 8 kHz, divider ignored
    assert chip.output_rate_hz() == 8000
    write(chip, MPU, 0x1A, 0x03)
    clock.advance_us(5000)
    assert read(chip, MPU, 0x3A) == 0x01
    assert read(chip, MPU, 0x3A) == 0x00
    clock.advance_us(4000)
    assert read(chip, MPU, 0x3A) == 0x00  # next sample at 10 ms
    clock.advance_us(1000)
    assert read(chip, MPU, 0x3A) == 0x01


def test_data_registers_are_read_only_and_big_endian():
    clock, chip = emulated()
    write(chip, MPU, 0x1C, 0x00)  # +-2 g: 16384 LSB/g
    clock.advance_us(1000)
    data = read(chip, MPU, 0x3B, 6)
    write(chip, MPU, 0x3B, 0x55)
    assert read(chip, MPU, 0x3B, 6) == data
    assert int.from_bytes(data[4:6], "big", signed=True) == round(9.0 / 9.80665 * 16384)


def fifo_setup(chip, fifo_en=0xF8, config=0x41):
    write(chip, MPU, 0x1A, config)  # FIFO_MODE, DLPF 184 Hz: 1 kHz
    write(chip, MPU, 0x23, fifo_en)
    write(chip, MPU, 0x6A, 0x44)  # FIFO_EN | FIFO_RST


def test_fifo_queues_each_sample_in_register_order_and_counts_bytes():
    clock, chip = emulated()
    fifo_setup(chip)
    clock.advance_us(3000)
    count = read(chip, MPU, 0x72, 2)
    n = (count[0] << 8) | count[1]
    assert n == 3 * 14
    data = read(chip, MPU, 0x74, n)  # one burst of FIFO_R_W: the register pointer stays on the FIFO
    registers = read(chip, MPU, 0x3B, 14)
    assert data[-14:] == registers  # accel, temperature, gyro: the data registers' order
    assert read(chip, MPU, 0x72, 2) == bytes(2)
    assert read(chip, MPU, 0x74, 2) == bytes([data[-1]] * 2)  # an empty FIFO repeats its last byte


def test_fifo_en_selects_what_is_queued():
    clock, chip = emulated()
    fifo_setup(chip, fifo_en=0x08 | 0x40)  # accel and gyro x only
    clock.advance_us(2000)
    assert chip.fifo_count() == 2 * 8


@pytest.mark.parametrize("config, kept", [(0x41, "old"), (0x01, "new")])
def test_a_full_fifo_sets_the_overflow_flag_and_keeps_old_or_new_data_per_fifo_mode(config, kept):
    def source(t_s):
        return (0.0, 0.0, 0.0), (round(t_s * 1000) * 0.001, 0.0, 9.0), MAG_AK
    clock, chip = emulated(source)
    fifo_setup(chip, fifo_en=0x08, config=config)
    clock.advance_us(100000)  # 100 samples of 6 bytes into 512
    assert chip.fifo_count() == (510 if kept == "old" else 512)  # mode 0 tears the oldest sample
    assert read(chip, MPU, 0x3A) & 0x10 and chip.fifo_overflows > 0
    assert not read(chip, MPU, 0x3A) & 0x10  # cleared by reading INT_STATUS
    first_x = int.from_bytes(read(chip, MPU, 0x74, 2), "big", signed=True)
    if kept == "old":
        assert first_x < 10 * 0.001 * 16384 / 9.80665 * 4  # one of the first samples
    else:
        assert first_x > 10 * 0.001 * 16384 / 9.80665 * 4  # the oldest were overwritten


def test_brown_out_restores_power_on_values_and_stops_the_fifo():
    clock, chip = emulated()
    write(chip, MPU, 0x1C, 0x08)
    fifo_setup(chip)
    clock.advance_us(2000)
    chip.brown_out()
    with pytest.raises(OSError):
        read(chip, MPU, 0x75)  # restarting
    clock.advance_us(10000)
    assert read(chip, MPU, 0x1C) == 0x00 and read(chip, MPU, 0x6A) == 0x00 and chip.fifo_count() == 0
    assert read(chip, MPU, 0x37) == 0x00  # bypass off: the AK8963 is off the bus, and powered down
    assert chip.ak[0x0A] == 0x00


@pytest.mark.parametrize("cfg", [1, 3, 6])
def test_dlpf_model_has_the_datasheet_delay_and_bandwidth(cfg):
    """A slow ramp lags by the datasheet's delay; a sine at the bandwidth comes out at -3 dB."""
    bandwidth, delay_s, _ = GYRO_DLPF[cfg]
    slope = 5.0  # rad/s per s: one LSB at +-2000 deg/s is 0.2 ms of lag

    def ramp(t_s):
        return (slope * t_s, 0.0, 0.0), (0.0, 0.0, 9.0), MAG_AK
    clock, chip = emulated(ramp)
    write(chip, MPU, 0x1A, cfg)
    write(chip, MPU, 0x1B, 0x18)  # +-2000 deg/s
    clock.advance_us(400000)
    x = int.from_bytes(read(chip, MPU, 0x43, 2), "big", signed=True) / (16.4 * 180 / math.pi)
    lag_s = (slope * chip.last_sample_us / 1e6 - x) / slope
    assert lag_s == pytest.approx(delay_s, abs=0.0006)

    def sine(t_s):
        return (math.sin(2 * math.pi * bandwidth * t_s), 0.0, 0.0), (0.0, 0.0, 9.0), MAG_AK
    clock, chip = emulated(sine)
    write(chip, MPU, 0x1A, cfg)
    write(chip, MPU, 0x1B, 0x18)
    peak = 0.0
    for _ in range(2000):
        clock.advance_us(1000)
        peak = max(peak,
                   int.from_bytes(read(chip, MPU, 0x43, 2), "big", signed=True) / (16.4 * 180 / math.pi))
    # sampled at 1 kHz: the peak may be missed a little
    assert peak == pytest.approx(math.sqrt(0.5), rel=0.08)


def test_dlpf_off_passes_the_source_through():
    def ramp(t_s):
        return (0.5 * t_s, 0.0, 0.0), (0.0, 0.0, 9.0), MAG_AK
    clock, chip = emulated(ramp, dlpf=False)
    write(chip, MPU, 0x1A, 3)
    write(chip, MPU, 0x1B, 0x18)
    clock.advance_us(400000)
    x = int.from_bytes(read(chip, MPU, 0x43, 2), "big", signed=True) / (16.4 * 180 / math.pi)
    assert x == pytest.approx(0.2, abs=0.0011)  # no lag beyond one LSB


def test_accelerometer_dlpf_follows_accel_config2():
    assert ACCEL_DLPF[3] == (44.8, 0.00488)

    def ramp(t_s):
        return (0.0, 0.0, 0.0), (20.0 * t_s, 0.0, 9.0), MAG_AK  # one LSB at +-16 g: 0.24 ms of lag
    clock, chip = emulated(ramp)
    write(chip, MPU, 0x1A, 1)
    write(chip, MPU, 0x1D, 3)
    write(chip, MPU, 0x1C, 0x18)  # +-16 g
    clock.advance_us(400000)
    x = int.from_bytes(read(chip, MPU, 0x3B, 2), "big", signed=True) * 9.80665 / 2048
    assert (20.0 * chip.last_sample_us / 1e6 - x) / 20.0 == pytest.approx(0.00488, abs=0.0006)
