"""The emulated MPU-9250 + AK8963 follows the register maps (it is the oracle of the driver tests)."""

import pytest

from imu_fixtures import MAG_AK, emulated

MPU, AK = 0x68, 0x0C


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
