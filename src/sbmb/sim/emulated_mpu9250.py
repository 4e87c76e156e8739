"""A register-level emulated MPU-9250 (accel + gyro at 0x68) with its AK8963 magnetometer (0x0C).

It behaves as the register maps say, so the real driver (`sbmb.hal.mpu9250`) runs against it:
- the full-scale registers (GYRO_CONFIG, ACCEL_CONFIG) set the scale the chip quantizes at; CONFIG and
  SMPLRT_DIV set the output data rate (1 kHz / (1 + SMPLRT_DIV) with the DLPF on, 8 kHz with it off);
  the DLPF itself is not modelled (the sample source supplies the signal, noise included);
- PWR_MGMT_1 H_RESET restores the reset values and NACKs every transfer for `RESET_TIME_US`;
- INT_STATUS bit 0 (RAW_DATA_RDY) latches on a new sample and clears when INT_STATUS is read;
- the AK8963 is on the bus only while INT_PIN_CFG BYPASS_EN is set and USER_CTRL I2C_MST_EN is clear;
  its fuse ROM (ASA) reads back only in fuse-ROM mode; a mode change other than to or from power-down
  is ignored (the datasheet asks for power-down in between); CNTL1 BIT selects 14/16-bit output;
  ST1 DRDY latches on a new measurement (8 Hz or 100 Hz), DOR when one was missed, and both clear when
  ST2 is read; ST2 HOFL flags magnetic overflow (|X|+|Y|+|Z| > 4912 uT).

Time comes from `clock.now_us()`. The sample source `source(t_s) -> (gyr, acc, mag)` gives noisy,
unquantized chip-frame values: gyr [rad/s], acc [m/s^2] specific force, mag [uT] in the AK8963's own
axes. It is called at most once per transfer, for the latest sample instant.

Fault injection (attributes, change them any time): `stuck_drdy` (no new accel/gyro samples),
`mag_stuck_drdy`, `mag_overflow_samples` (that many next mag samples flag HOFL), `oserror_every`
(every n-th transfer fails with errno 121), `hang_us` (every transfer blocks that long on the clock and
then fails with errno 110, as the Linux I2C adapter times out). Constructor: `who_am_i`,
`ak8963_present`, `asa` (fuse-ROM bytes).
"""

import math

MPU_ADDRESS = 0x68
AK8963_ADDRESS = 0x0C

SMPLRT_DIV = 0x19
CONFIG = 0x1A
GYRO_CONFIG = 0x1B
ACCEL_CONFIG = 0x1C
ACCEL_CONFIG2 = 0x1D
INT_PIN_CFG = 0x37
INT_ENABLE = 0x38
INT_STATUS = 0x3A
ACCEL_XOUT_H = 0x3B
USER_CTRL = 0x6A
PWR_MGMT_1 = 0x6B
PWR_MGMT_2 = 0x6C
WHO_AM_I = 0x75

AK_WIA = 0x00
AK_ST1 = 0x02
AK_HXL = 0x03
AK_ST2 = 0x09
AK_CNTL1 = 0x0A
AK_CNTL2 = 0x0B
AK_ASAX = 0x10

ERRNO_NACK = 121  # EREMOTEIO: what Linux reports when no device acknowledges
ERRNO_TIMEOUT = 110  # ETIMEDOUT: the adapter gave up on a hung bus

RESET_TIME_US = 10000
STANDARD_GRAVITY = 9.80665
ACCEL_LSB_PER_G = (16384.0, 8192.0, 4096.0, 2048.0)
GYRO_LSB_PER_DPS = (131.0, 65.5, 32.8, 16.4)
MAG_UT_PER_LSB_16BIT = 0.15
MAG_UT_PER_LSB_14BIT = 0.6
MAG_OVERFLOW_UT = 4912.0
TEMP_LSB_PER_DEGC = 333.87
TEMP_OFFSET_DEGC = 21.0
RAD_TO_DEG = 180.0 / math.pi


def _int16(value, limit=32767):
    n = int(round(value))
    if n > limit:
        return limit
    if n < -limit - 1:
        return -limit - 1
    return n


def _put_be(regs, reg, n):
    n &= 0xFFFF
    regs[reg] = n >> 8
    regs[reg + 1] = n & 0xFF


def _put_le(regs, reg, n):
    n &= 0xFFFF
    regs[reg] = n & 0xFF
    regs[reg + 1] = n >> 8


class EmulatedMPU9250:
    """The emulated chip pair, exposed as an I2C bus (`readfrom_mem_into`, `writeto_mem`)."""

    def __init__(self, clock, source, who_am_i=0x71, ak8963_present=True, asa=(176, 177, 165),
                 temperature_degc=25.0):
        self.clock = clock
        self.source = source
        self.who_am_i = who_am_i
        self.ak8963_present = ak8963_present
        self.asa = tuple(asa)
        self.temperature_degc = temperature_degc
        self.stuck_drdy = False
        self.mag_stuck_drdy = False
        self.mag_overflow_samples = 0
        self.oserror_every = 0
        self.hang_us = 0
        self.transfers = 0
        self.ignored_mode_changes = 0
        self.regs = bytearray(128)
        self.ak = bytearray(0x13)
        self._reset_mpu()
        self._reset_ak()
        self._busy_until_us = 0  # powered up long ago: only H_RESET makes it busy

    def move_to_clock(self, clock):
        """Continue on another clock (e.g. after starting up on a boot clock), keeping every deadline."""
        shift = clock.now_us() - self.clock.now_us()
        self._busy_until_us += shift
        self._next_sample_us += shift
        if self._mag_next_us is not None:
            self._mag_next_us += shift
        self.clock = clock

    # --- reset values -------------------------------------------------------------------------
    def _reset_mpu(self):
        for i in range(len(self.regs)):
            self.regs[i] = 0
        self.regs[PWR_MGMT_1] = 0x01
        self.regs[WHO_AM_I] = self.who_am_i
        self._busy_until_us = self.clock.now_us() + RESET_TIME_US
        self._next_sample_us = self.clock.now_us()

    def _reset_ak(self):
        for i in range(len(self.ak)):
            self.ak[i] = 0
        self.ak[AK_WIA] = 0x48
        self.ak[0x01] = 0x9A  # INFO
        self._mag_next_us = None

    # --- the bus --------------------------------------------------------------------------------
    def readfrom_mem_into(self, address, reg, buf):
        device = self._begin(address)
        for i in range(len(buf)):
            buf[i] = device(reg + i)

    def readfrom_mem(self, address, reg, n):
        buf = bytearray(n)
        self.readfrom_mem_into(address, reg, buf)
        return bytes(buf)

    def writeto_mem(self, address, reg, buf):
        self._begin(address, writing=True)
        write = self._write_mpu if address == MPU_ADDRESS else self._write_ak
        for i in range(len(buf)):
            write(reg + i, buf[i])

    def _begin(self, address, writing=False):
        """One transfer: fault injection, address decode, sample latching. Returns the register reader."""
        self.transfers += 1
        if self.hang_us:
            self.clock.sleep_until_us(self.clock.now_us() + self.hang_us)
            raise OSError(ERRNO_TIMEOUT, "I2C transfer timed out")
        if self.oserror_every and self.transfers % self.oserror_every == 0:
            raise OSError(ERRNO_NACK, "Remote I/O error")
        now = self.clock.now_us()
        if address == MPU_ADDRESS and now >= self._busy_until_us:
            if not writing:
                self._latch_accel_gyro(now)
            return self._read_mpu
        if address == AK8963_ADDRESS and self._ak_on_bus() and now >= self._busy_until_us:
            if not writing:
                self._latch_mag(now)
            return self._read_ak
        raise OSError(ERRNO_NACK, "Remote I/O error")

    def _ak_on_bus(self):
        bypass = self.regs[INT_PIN_CFG] & 0x02
        master = self.regs[USER_CTRL] & 0x20
        return self.ak8963_present and bypass and not master

    # --- MPU-9250 registers ---------------------------------------------------------------------
    def output_rate_hz(self):
        dlpf_cfg = self.regs[CONFIG] & 0x07
        fchoice_b = self.regs[GYRO_CONFIG] & 0x03
        if fchoice_b or dlpf_cfg in (0, 7):
            return 8000.0 if not fchoice_b else 32000.0
        return 1000.0 / (1 + self.regs[SMPLRT_DIV])

    def _read_mpu(self, reg):
        if reg > 0x7F:
            return 0
        value = self.regs[reg]
        if reg == INT_STATUS:
            self.regs[INT_STATUS] = 0
        return value

    def _write_mpu(self, reg, value):
        if reg > 0x7F or reg == WHO_AM_I or ACCEL_XOUT_H <= reg <= 0x48 or reg == INT_STATUS:
            return  # read-only
        if reg == PWR_MGMT_1 and value & 0x80:
            self._reset_mpu()
            return
        self.regs[reg] = value

    def _latch_accel_gyro(self, now_us):
        if self.stuck_drdy or now_us < self._next_sample_us:
            return
        period_us = 1e6 / self.output_rate_hz()
        n = int((now_us - self._next_sample_us) // period_us)
        t_sample_us = self._next_sample_us + n * period_us
        self._next_sample_us = t_sample_us + period_us
        gyr, acc, _mag = self.source(t_sample_us / 1e6)
        sleeping = self.regs[PWR_MGMT_1] & 0x40
        if sleeping:
            return
        a_lsb = ACCEL_LSB_PER_G[(self.regs[ACCEL_CONFIG] >> 3) & 3] / STANDARD_GRAVITY
        g_lsb = GYRO_LSB_PER_DPS[(self.regs[GYRO_CONFIG] >> 3) & 3] * RAD_TO_DEG
        for i in range(3):
            _put_be(self.regs, ACCEL_XOUT_H + 2 * i, _int16(acc[i] * a_lsb))
            _put_be(self.regs, 0x43 + 2 * i, _int16(gyr[i] * g_lsb))
        temp = (self.temperature_degc - TEMP_OFFSET_DEGC) * TEMP_LSB_PER_DEGC
        _put_be(self.regs, 0x41, _int16(temp))
        self.regs[INT_STATUS] |= 0x01

    # --- AK8963 registers -----------------------------------------------------------------------
    def _mode(self):
        return self.ak[AK_CNTL1] & 0x0F

    def _read_ak(self, reg):
        if reg >= len(self.ak):
            return 0
        if AK_ASAX <= reg <= AK_ASAX + 2:
            return self.asa[reg - AK_ASAX] if self._mode() == 0x0F else 0
        value = self.ak[reg]
        if reg == AK_ST2:
            self.ak[AK_ST1] = 0  # reading ST2 ends the read: DRDY and DOR clear
        return value

    def _write_ak(self, reg, value):
        if reg == AK_CNTL2:
            if value & 0x01:
                self._reset_ak()
            return
        if reg != AK_CNTL1:
            return  # other registers are read-only or unused here
        old_mode, new_mode = self._mode(), value & 0x0F
        if old_mode != 0 and new_mode != 0 and new_mode != old_mode:
            self.ignored_mode_changes += 1
            return
        self.ak[AK_CNTL1] = value & 0x1F
        if new_mode in (0x02, 0x06):
            self._mag_next_us = self.clock.now_us() + self._mag_period_us()
        else:
            self._mag_next_us = None

    def _mag_period_us(self):
        return 10000 if self._mode() == 0x06 else 125000

    def _latch_mag(self, now_us):
        if self._mag_next_us is None or now_us < self._mag_next_us or self.mag_stuck_drdy:
            return
        period = self._mag_period_us()
        missed = (now_us - self._mag_next_us) // period
        t_sample_us = self._mag_next_us + missed * period
        self._mag_next_us = t_sample_us + period
        _gyr, _acc, mag = self.source(t_sample_us / 1e6)
        st1 = self.ak[AK_ST1]
        if st1 & 0x01 or missed:
            st1 |= 0x02  # DOR: a measurement was skipped
        sixteen_bit = self.ak[AK_CNTL1] & 0x10
        ut_per_lsb = MAG_UT_PER_LSB_16BIT if sixteen_bit else MAG_UT_PER_LSB_14BIT
        limit = 32760 if sixteen_bit else 8190
        overflow = abs(mag[0]) + abs(mag[1]) + abs(mag[2]) > MAG_OVERFLOW_UT
        if self.mag_overflow_samples > 0:
            self.mag_overflow_samples -= 1
            overflow = True
        for i in range(3):
            # The sensor's own sensitivity differs per axis; the ASA fuse ROM corrects it.
            factor = (self.asa[i] - 128) / 256.0 + 1.0
            _put_le(self.ak, AK_HXL + 2 * i, _int16(mag[i] / (ut_per_lsb * factor), limit))
        self.ak[AK_ST2] = (0x10 if sixteen_bit else 0) | (0x08 if overflow else 0)
        self.ak[AK_ST1] = st1 | 0x01
