"""A register-level emulated MPU-9250 (accel + gyro at 0x68) with its AK8963 magnetometer (0x0C).

It behaves as the register maps say, so the real driver (`sbmb.hal.mpu9250`) runs against it:
- the chip samples its source on an internal clock: 1 kHz with the DLPF on (DLPF_CFG 1..6), 8 kHz
  with it off (DLPF_CFG 0 or 7); the output data rate is 1 kHz / (1 + SMPLRT_DIV) at 1 kHz, else 8 kHz;
- the DLPF (CONFIG DLPF_CFG for the gyro, ACCEL_CONFIG2 A_DLPF_CFG for the accelerometer) is modelled
  as a first-order low-pass at the datasheet's bandwidth plus a pure delay, so that the total delay
  at low frequency is the datasheet's (e.g. gyro 41 Hz: 5.9 ms; accel 44.8 Hz: 4.88 ms). This is our
  model of an undocumented filter: it reproduces the datasheet's bandwidth and delay, nothing more.
  `dlpf=False` passes the source through unfiltered (an ideal chip);
- GYRO_CONFIG / ACCEL_CONFIG set the full scale the outputs are quantized at, saturating at
  -32768 / 32767;
- the FIFO (512 bytes): FIFO_EN selects what each output sample writes (accel 6 B, temperature 2 B,
  gyro x/y/z 2 B each, in register order); USER_CTRL FIFO_EN starts it, FIFO_RST empties it;
  FIFO_COUNTH/L give its length; a burst read of FIFO_R_W pops bytes (an empty FIFO repeats the last
  byte read). When full, CONFIG FIFO_MODE = 1 drops new samples, 0 overwrites the oldest; either way
  INT_STATUS FIFO_OFLOW (bit 4) is set and `fifo_overflows` counts it;
- PWR_MGMT_1 H_RESET restores the power-on values and NACKs every transfer for `reset_time_us`;
- INT_STATUS bit 0 (RAW_DATA_RDY) latches on a new sample; reading INT_STATUS clears it (and FIFO_OFLOW);
- the AK8963 is on the bus only while INT_PIN_CFG BYPASS_EN is set and USER_CTRL I2C_MST_EN is clear;
  its fuse ROM (ASA) reads back only in fuse-ROM mode; a mode change other than to or from power-down
  is ignored (the datasheet asks for power-down in between); CNTL1 BIT selects 14/16-bit output;
  ST1 DRDY latches on a new measurement (8 Hz or 100 Hz), DOR when one was missed, and both clear when
  ST2 is read; ST2 HOFL flags magnetic overflow (|X|+|Y|+|Z| > 4912 uT).

Time comes from `clock.now_us()`; the chip catches up on its internal samples at every transfer and
when `advance(t0_us, t1_us)` is called (register it as a clock listener to sample a moving plant at
the chip's own rate). The sample source `source(t_s) -> (gyr, acc, mag)` gives noisy, unquantized
chip-frame values at the internal rate: gyr [rad/s], acc [m/s^2] specific force, mag [uT] in the
AK8963's own axes.

Fault injection, for the driver tests and the fault campaign (`sbmb faults`). PX4's failure kinds for
a sensor: `chip.inject(kind, **options)` starts one (replacing the previous), `chip.inject("ok")` ends
it; `chip.injected` names the active one.
  "off"           the chip is gone from the bus: every transfer fails with errno 121 (no acknowledge)
  "stuck"         the accel/gyro/temperature outputs freeze at the present sample (registers and FIFO)
  "garbage"       random bytes in every accel/gyro/temperature output (registers and FIFO); `seed`
  "wrong"         plausible but wrong: gyro + `gyro_offset_rad_s` (3 values, default 0.2 rad/s on x),
                  accel * `accel_scale` (default 0.5: as if the full scale had silently doubled)
  "slow"          one output sample in `factor` (default 10); DRDY and the FIFO only see those
  "delayed"       the outputs are `delay_s` old (default 0.05 s, at most 0.5 s)
  "intermittent"  each transfer fails with probability `probability` (default 0.3, errno 121); `seed`
Events: `brown_out()` (a supply dip: both dies restart at their power-on values, ACCEL_CONFIG back to
+-2 g, bypass off, FIFO off and empty, busy for `reset_time_us`); `corrupt_register(reg, value)` (one
register changed behind the driver's back). Lower-level switches (attributes, any time):
`stuck_drdy` (no new accel/gyro samples), `mag_stuck_drdy`, `mag_overflow_samples` (that many next mag
samples flag HOFL), `oserror_every` (every n-th transfer fails, errno 121), `hang_us` (every transfer
blocks that long on the clock, then fails with errno 110 as the Linux adapter times out).
Constructor: `who_am_i`, `ak8963_present`, `asa` (fuse-ROM bytes), `temperature_degc`, `dlpf`,
`reset_time_us`, `address` (0x68; 0x69 as with AD0 high). MicroPython-safe.
"""

import math

from sbmb.hal.imu_frames import (
    ACCEL_LSB_PER_G,
    COUNT_MAX,
    G_M_S2,
    GYRO_LSB_PER_DPS,
    MAG_MAX_COUNTS,
    MAG_OVERFLOW_UT,
    MAG_UT_PER_LSB_14BIT,
    MAG_UT_PER_LSB_16BIT,
    TEMP_LSB_PER_DEGC,
    TEMP_OFFSET_DEGC,
    accel_range_of,
    asa_factor,
    gyro_range_of,
)

MPU_ADDRESS = 0x68
AK8963_ADDRESS = 0x0C

SMPLRT_DIV = 0x19
CONFIG = 0x1A
GYRO_CONFIG = 0x1B
ACCEL_CONFIG = 0x1C
ACCEL_CONFIG2 = 0x1D
FIFO_EN = 0x23
INT_PIN_CFG = 0x37
INT_ENABLE = 0x38
INT_STATUS = 0x3A
ACCEL_XOUT_H = 0x3B
TEMP_OUT_H = 0x41
GYRO_XOUT_H = 0x43
SIGNAL_PATH_RESET = 0x68
USER_CTRL = 0x6A
PWR_MGMT_1 = 0x6B
PWR_MGMT_2 = 0x6C
FIFO_COUNTH = 0x72
FIFO_COUNTL = 0x73
FIFO_R_W = 0x74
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

FIFO_SIZE = 512
HISTORY_US = 500000  # "delayed" reaches back at most this far
RESET_TIME_US = 10000
RAD_TO_DEG = 180.0 / math.pi
INJECTIONS = ("ok", "off", "stuck", "garbage", "wrong", "slow", "delayed", "intermittent")

# Datasheet (PS-MPU-9250A-01 tables 4.6/4.8): DLPF_CFG -> (bandwidth [Hz], delay [s], internal rate [Hz]).
GYRO_DLPF = ((250.0, 0.00097, 8000.0), (184.0, 0.0029, 1000.0), (92.0, 0.0039, 1000.0),
             (41.0, 0.0059, 1000.0),
             (20.0, 0.0099, 1000.0), (10.0, 0.01785, 1000.0), (5.0, 0.03348, 1000.0),
             (3600.0, 0.00017, 8000.0))
ACCEL_DLPF = ((218.1, 0.00188), (218.1, 0.00188), (99.0, 0.00288), (44.8, 0.00488), (21.2, 0.00887),
              (10.2, 0.01683), (5.05, 0.03248), (420.0, 0.00138))


def _int16(value, limit=COUNT_MAX):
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


class _Rng:
    """xorshift32: the same sequence under CPython and MicroPython."""

    def __init__(self, seed):
        self.state = (seed * 2654435761 + 1) & 0xFFFFFFFF or 1

    def next(self):
        x = self.state
        x ^= (x << 13) & 0xFFFFFFFF
        x ^= x >> 17
        x ^= (x << 5) & 0xFFFFFFFF
        self.state = x
        return x

    def uniform(self):
        return self.next() / 4294967296.0


class _Dlpf:
    """First-order low-pass + pure delay per axis, at the internal rate; total delay as the datasheet's."""

    def __init__(self, bandwidth_hz, delay_s, rate_hz):
        self.alpha = 1.0 - math.exp(-2.0 * math.pi * bandwidth_hz / rate_hz)
        lag = (1.0 - self.alpha) / self.alpha  # the low-pass's own delay [samples] at low frequency
        pure = max(0.0, delay_s * rate_hz - lag)
        self.whole = int(pure)
        self.frac = pure - self.whole
        self.state = None
        self.history = []

    def update(self, v):
        s = self.state
        if s is None:
            s = list(v)
            self.history = [tuple(s)] * (self.whole + 2)
        a = self.alpha
        s[0] += a * (v[0] - s[0])
        s[1] += a * (v[1] - s[1])
        s[2] += a * (v[2] - s[2])
        self.state = s
        h = self.history
        h.insert(0, (s[0], s[1], s[2]))
        h.pop()
        x0, x1, f = h[self.whole], h[self.whole + 1], self.frac
        return (x0[0] + f * (x1[0] - x0[0]), x0[1] + f * (x1[1] - x0[1]), x0[2] + f * (x1[2] - x0[2]))


class EmulatedMPU9250:
    """The emulated chip pair, exposed as an I2C bus (`readfrom_mem_into`, `writeto_mem`)."""

    def __init__(self, clock, source, who_am_i=0x71, ak8963_present=True, asa=(176, 177, 165),
                 temperature_degc=25.0, dlpf=True, reset_time_us=RESET_TIME_US, address=MPU_ADDRESS):
        self.clock = clock
        self.address = address  # 0x68, or 0x69 with AD0 high
        self.source = source
        self.who_am_i = who_am_i
        self.ak8963_present = ak8963_present
        self.asa = tuple(asa)
        self.temperature_degc = temperature_degc
        self.dlpf = dlpf
        self.reset_time_us = reset_time_us
        self.stuck_drdy = False
        self.mag_stuck_drdy = False
        self.mag_overflow_samples = 0
        self.oserror_every = 0
        self.hang_us = 0
        self.transfers = 0
        self.ignored_mode_changes = 0
        self.fifo_overflows = 0
        self.samples = 0  # output samples produced
        self.last_sample_us = None  # when the newest one was taken
        self.resets = 0
        self.inject("ok")
        self._pointer = {}  # address -> register of the next byte (byte-level transfers)
        self.regs = bytearray(128)
        self.ak = bytearray(0x13)
        self._fifo_last = 0
        self._history = []  # (t_us, output words) of the last HISTORY_US, for "delayed"
        self._reset_mpu()
        self._reset_ak()
        self.resets = 0
        self._busy_until_us = self.clock.now_us()  # powered up long ago: only a reset makes it busy
        self._next_tick_us = float(self._busy_until_us)

    # --- fault injection ------------------------------------------------------------------------
    def inject(self, kind, **options):
        """Starts a PX4-style sensor failure (see the module docstring); "ok" ends it."""
        if kind not in INJECTIONS:
            raise ValueError("unknown failure %r; known: %s" % (kind, ", ".join(INJECTIONS)))
        self.injected = kind
        self._options = options
        self._rng = _Rng(options.get("seed", 0))
        self._frozen = None
        self._slow_count = 0

    def brown_out(self):
        """A supply dip: both dies restart at their power-on register values (busy for reset_time_us)."""
        self._reset_mpu()
        self._reset_ak()

    def corrupt_register(self, reg, value):
        """One register changed behind the driver's back (a glitch on the bus, a bit flip)."""
        self.regs[reg] = value

    def move_to_clock(self, clock):
        """Continue on another clock (e.g. after starting up on a boot clock), keeping every deadline."""
        shift = clock.now_us() - self.clock.now_us()
        self._busy_until_us += shift
        self._next_tick_us += shift
        if self._mag_next_us is not None:
            self._mag_next_us += shift
        self.clock = clock

    # --- reset values -------------------------------------------------------------------------
    def _reset_mpu(self):
        for i in range(len(self.regs)):
            self.regs[i] = 0
        self.regs[PWR_MGMT_1] = 0x01
        self.regs[WHO_AM_I] = self.who_am_i
        self._busy_until_us = self.clock.now_us() + self.reset_time_us
        self._next_tick_us = float(self._busy_until_us)  # sampling restarts when the chip is back
        self._tick_count = 0
        self._fifo = bytearray()
        self._filters = None
        self.resets += 1

    def _reset_ak(self):
        for i in range(len(self.ak)):
            self.ak[i] = 0
        self.ak[AK_WIA] = 0x48
        self.ak[0x01] = 0x9A  # INFO
        self._mag_next_us = None

    # --- the bus --------------------------------------------------------------------------------
    def readfrom_mem_into(self, address, reg, buf):
        device = self._begin(address)
        if device == self._read_mpu and reg == FIFO_R_W:
            self._pop_fifo(buf)
            return
        for i in range(len(buf)):
            buf[i] = device(reg + i)

    def readfrom_mem(self, address, reg, n):
        buf = bytearray(n)
        self.readfrom_mem_into(address, reg, buf)
        return bytes(buf)

    def writeto_mem(self, address, reg, buf):
        self._begin(address)
        write = self._write_mpu if address == self.address else self._write_ak
        for i in range(len(buf)):
            write(reg + i, buf[i])

    # --- byte level: a bus controller that shows each byte (the emulated Pico's I2C) ----------------
    def i2c_connect(self, address):
        """An address phase: True when a device at `address` acknowledges (the transfer faults apply)."""
        try:
            self._begin(address)
        except OSError:
            return False
        return True

    def i2c_write(self, address, data):
        """A write transfer's bytes after the address: the register, then the values written from it on."""
        write = self._write_mpu if address == MPU_ADDRESS else self._write_ak
        self._pointer[address] = data[0]
        for i in range(1, len(data)):
            write(data[0] + i - 1, data[i])

    def i2c_read(self, address):
        """One byte of a read transfer at the register pointer, which moves on (FIFO_R_W pops instead)."""
        reg = self._pointer.get(address, 0)
        if address == MPU_ADDRESS:
            if reg != FIFO_R_W:
                self._pointer[address] = reg + 1
            return self._read_mpu(reg)
        self._pointer[address] = reg + 1
        return self._read_ak(reg)

    def advance(self, t0_us, t1_us):
        """Clock listener: produces the internal samples up to t1_us (the source is read as time passes)."""
        self._catch_up(t1_us)

    def _begin(self, address):
        """One transfer: fault injection, address decode, catching up. Returns the register reader."""
        self.transfers += 1
        if self.hang_us:
            self.clock.sleep_until_us(self.clock.now_us() + self.hang_us)
            raise OSError(ERRNO_TIMEOUT, "I2C transfer timed out")
        if self.oserror_every and self.transfers % self.oserror_every == 0:
            raise OSError(ERRNO_NACK, "Remote I/O error")
        if self.injected == "off" or (self.injected == "intermittent"
                                      and self._rng.uniform() < self._options.get("probability", 0.3)):
            raise OSError(ERRNO_NACK, "Remote I/O error")
        now = self.clock.now_us()
        if now >= self._busy_until_us:
            self._catch_up(now)
            if address == self.address:
                return self._read_mpu
            if address == AK8963_ADDRESS and self._ak_on_bus():
                self._latch_mag(now)
                return self._read_ak
        raise OSError(ERRNO_NACK, "Remote I/O error")

    def _ak_on_bus(self):
        bypass = self.regs[INT_PIN_CFG] & 0x02
        master = self.regs[USER_CTRL] & 0x20
        return self.ak8963_present and bypass and not master

    # --- MPU-9250 registers ---------------------------------------------------------------------
    def _internal_rate_hz(self):
        if self.regs[GYRO_CONFIG] & 0x03:
            return 32000.0  # FCHOICE_B set: DLPF bypassed
        return GYRO_DLPF[self.regs[CONFIG] & 0x07][2]

    def output_rate_hz(self):
        rate = self._internal_rate_hz()
        return rate / (1 + self.regs[SMPLRT_DIV]) if rate == 1000.0 else rate

    def peek_fifo(self):
        """The FIFO's bytes, left in place (for tests and benchmarks)."""
        self._catch_up(self.clock.now_us())
        return bytes(self._fifo)

    def fifo_count(self):
        """Bytes in the FIFO now (for tests; the driver reads FIFO_COUNTH/L)."""
        self._catch_up(self.clock.now_us())
        return len(self._fifo)

    def _read_mpu(self, reg):
        if reg > 0x7F:
            return 0
        if reg == FIFO_COUNTH:
            return (len(self._fifo) >> 8) & 0x1F
        if reg == FIFO_COUNTL:
            return len(self._fifo) & 0xFF
        if reg == FIFO_R_W:
            one = bytearray(1)
            self._pop_fifo(one)
            return one[0]
        value = self.regs[reg]
        if reg == INT_STATUS:
            self.regs[INT_STATUS] = 0
        return value

    def _write_mpu(self, reg, value):
        if (reg > 0x7F or reg == WHO_AM_I or ACCEL_XOUT_H <= reg <= 0x48 or reg == INT_STATUS
                or reg in (FIFO_COUNTH, FIFO_COUNTL)):
            return  # read-only
        if reg == PWR_MGMT_1 and value & 0x80:
            self._reset_mpu()
            return
        if reg == USER_CTRL:
            if value & 0x04:  # FIFO_RST
                self._fifo = bytearray()
            if value & 0x01:  # SIG_COND_RST
                self._filters = None
            value &= ~0x05 & 0xFF  # both bits clear themselves
        if reg == SIGNAL_PATH_RESET:
            self._filters = None
            value = 0
        if reg in (CONFIG, ACCEL_CONFIG2):
            self._filters = None  # the filter follows its new configuration
        if reg == FIFO_R_W:
            return
        self.regs[reg] = value

    def _pop_fifo(self, buf):
        fifo = self._fifo
        n = min(len(buf), len(fifo))
        buf[:n] = fifo[:n]
        if n:
            self._fifo_last = fifo[n - 1]
            self._fifo = fifo[n:]
        for i in range(n, len(buf)):
            buf[i] = self._fifo_last

    # --- sampling -------------------------------------------------------------------------------
    def _catch_up(self, now_us):
        if now_us < self._busy_until_us:
            return
        period = 1e6 / self._internal_rate_hz()
        if now_us - self._next_tick_us > 1e6:  # a long gap: restart a second before now
            self._next_tick_us = now_us - 1e6 + (now_us - self._next_tick_us) % period
            self._filters = None
        while self._next_tick_us <= now_us:
            self._tick(self._next_tick_us)
            self._next_tick_us += period

    def _tick(self, t_us):
        if self.regs[PWR_MGMT_1] & 0x40 or self.stuck_drdy:  # asleep, or a chip that stopped sampling
            return
        rate = self._internal_rate_hz()
        gyr, acc, _mag = self.source(t_us / 1e6)
        if self.dlpf and rate != 32000.0:
            if self._filters is None:
                g_bw, g_delay, _ = GYRO_DLPF[self.regs[CONFIG] & 0x07]
                a_bw, a_delay = ACCEL_DLPF[self.regs[ACCEL_CONFIG2] & 0x07]
                if self.regs[ACCEL_CONFIG2] & 0x08:  # ACCEL_FCHOICE_B: 1.13 kHz, 0.75 ms
                    a_bw, a_delay = 1130.0, 0.00075
                self._filters = (_Dlpf(g_bw, g_delay, rate), _Dlpf(a_bw, a_delay, rate))
            gyr = self._filters[0].update(gyr)
            acc = self._filters[1].update(acc)
        divider = 1 + self.regs[SMPLRT_DIV] if rate == 1000.0 else 1
        self._tick_count += 1
        if (self._tick_count - 1) % divider:
            return
        self._output(t_us, gyr, acc)

    def _output(self, t_us, gyr, acc):
        kind, opts = self.injected, self._options
        if kind == "slow":
            self._slow_count += 1
            if (self._slow_count - 1) % opts.get("factor", 10):
                return
        if kind == "wrong":
            off = opts.get("gyro_offset_rad_s", (0.2, 0.0, 0.0))
            k = opts.get("accel_scale", 0.5)
            gyr = (gyr[0] + off[0], gyr[1] + off[1], gyr[2] + off[2])
            acc = (acc[0] * k, acc[1] * k, acc[2] * k)
        a_lsb = ACCEL_LSB_PER_G[accel_range_of(self.regs[ACCEL_CONFIG])] / G_M_S2
        g_lsb = GYRO_LSB_PER_DPS[gyro_range_of(self.regs[GYRO_CONFIG])] * RAD_TO_DEG
        temp = _int16((self.temperature_degc - TEMP_OFFSET_DEGC) * TEMP_LSB_PER_DEGC)
        words = (_int16(acc[0] * a_lsb), _int16(acc[1] * a_lsb), _int16(acc[2] * a_lsb), temp,
                 _int16(gyr[0] * g_lsb), _int16(gyr[1] * g_lsb), _int16(gyr[2] * g_lsb))
        if kind == "stuck":
            if self._frozen is None:
                self._frozen = words
            words = self._frozen
        elif kind == "garbage":
            words = tuple((self._rng.next() & 0xFFFF) - 0x8000 for _ in range(7))
        history = self._history
        history.append((t_us, words))
        while history[0][0] < t_us - HISTORY_US:
            history.pop(0)
        if kind == "delayed":
            delay_us = min(opts.get("delay_s", 0.05) * 1e6, HISTORY_US)
            for t_old, old in history:
                if t_old > t_us - delay_us:
                    break
                words = old
        for i in range(7):
            _put_be(self.regs, ACCEL_XOUT_H + 2 * i, words[i])
        self.regs[INT_STATUS] |= 0x01
        self.samples += 1
        self.last_sample_us = t_us
        self._push_fifo(words)

    def _push_fifo(self, words):
        if not self.regs[USER_CTRL] & 0x40:
            return
        enabled = self.regs[FIFO_EN]
        data = bytearray()
        for index, bit in ((0, 0x08), (1, 0x08), (2, 0x08), (3, 0x80), (4, 0x40), (5, 0x20), (6, 0x10)):
            if enabled & bit:
                n = words[index] & 0xFFFF
                data.append(n >> 8)
                data.append(n & 0xFF)
        if not data:
            return
        if len(self._fifo) + len(data) > FIFO_SIZE:
            self.fifo_overflows += 1
            self.regs[INT_STATUS] |= 0x10
            if self.regs[CONFIG] & 0x40:  # FIFO_MODE: keep the old data, drop the new sample
                return
            self._fifo = self._fifo[len(self._fifo) + len(data) - FIFO_SIZE:]
        self._fifo.extend(data)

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
        limit = MAG_MAX_COUNTS if sixteen_bit else 8190
        overflow = abs(mag[0]) + abs(mag[1]) + abs(mag[2]) > MAG_OVERFLOW_UT
        if self.mag_overflow_samples > 0:
            self.mag_overflow_samples -= 1
            overflow = True
        for i in range(3):
            # The sensor's own sensitivity differs per axis; the ASA fuse ROM corrects it.
            _put_le(self.ak, AK_HXL + 2 * i, _int16(mag[i] / (ut_per_lsb * asa_factor(self.asa[i])), limit))
        self.ak[AK_ST2] = (0x10 if sixteen_bit else 0) | (0x08 if overflow else 0)
        self.ak[AK_ST1] = st1 | 0x01
