"""MPU-9250 driver at register level: accelerometer, gyroscope and (through bypass) the AK8963.

Handed its bus (MicroPython shape: `readfrom_mem_into`, `writeto_mem`) and a clock (`now_us`,
`sleep_until_us`). The shape follows PX4's invensense MPU9250 driver:
- `start()`: WHO_AM_I, H_RESET, then polls WHO_AM_I and PWR_MGMT_1 every millisecond until the chip is
  back (no blind wait; `reset_us` is how long it took, fault after 100 ms), writes the register table
  `registers` and reads every entry back, starts the FIFO and the AK8963;
- `read()`, `read = "fifo"`: the chip samples at `sample_rate_hz` into its FIFO (default 200 Hz behind
  the 184 Hz DLPF: `sbmb bench imu_read` measures the choices); each read takes every sample since the
  last read (FIFO_COUNT, then one burst of FIFO_R_W) and returns their mean in the body frame FRD, SI
  units, as an `ImuSample` (the loop's rate, whatever it is, gets all the data). `read = "newest"`:
  INT_STATUS (RAW_DATA_RDY clear: no new sample, stale), the AK8963, then one 14-byte burst of the
  output registers (ACCEL_XOUT_H ... GYRO_ZOUT_L), the newest sample, so that the least time passes between it
  and the PWM write; with `dlpf_hz = 250` the chip samples at 8 kHz (`sample_rate_hz = 8000`: SMPLRT_DIV has
  no effect, the FIFO is off);
- every read re-checks the full-scale registers (GYRO_CONFIG, ACCEL_CONFIG: one 2-byte burst, after
  the FIFO burst, so a changed scale discards the data read with it) and one more entry of the table
  in turn; any anomaly (empty, overflowing or misaligned FIFO, a failed transfer) checks the whole
  table at once. A register found changed (a brown-out resets the chip: ACCEL_CONFIG back to +-2 g)
  is repaired: the table is rewritten and verified, the FIFO emptied, the AK8963 restarted if it was
  reset too; no sample taken at a wrong scale is delivered. More than `repair_limit` repairs within a
  second, or a repair that does not hold, is a `SensorFault` (reason "register");
- a read without fresh data (empty FIFO, a repair, a transfer that failed after its retries, data
  that cannot be real) returns the previous sample with the STALE flag; more than `stale_limit` such
  reads in a row is a `SensorFault` naming the last cause (a hung bus, errno 110, faults at once);
- an axis at the 16-bit limit is clipped: the sample carries ACC_CLIPPED / GYR_CLIPPED (the
  accelerometer is then not gravity, the estimator must not use it); clipping on more than
  `accel_saturation_limit` / `gyro_saturation_limit` reads in a row is a `SensorFault` (reason
  "saturated") naming the configured full scale;
- `stuck_samples` bit-identical samples in a row (a live sensor's noise moves every axis) is reason
  "stuck"; a temperature outside -40..85 degC or jumping more than 5 degC between samples is data that
  cannot be real: the read is dropped (stale), reason "garbage" if it persists.
State: "new" -> "run", "fault" after a SensorFault (call `start()` again to recover). `counters` shows
every error, repair and dropped sample; `fault` is the last SensorFault (None while healthy);
`last_repair` says what the last repair found. MicroPython-safe.
"""

from array import array

from sbmb import checks
from sbmb.core.messages import STALE, ImuSample
from sbmb.errors import ABSENT, GARBAGE, IO, NOT_RUNNING, REGISTER, STALE as STALE_REASON
from sbmb.errors import STUCK, WRONG_PART, ConfigError, SensorFault
from sbmb.hal import alignment as axes
from sbmb.hal.ak8963 import AK8963
from sbmb.hal.i2c_device import ERRNO_TIMEOUT, BusError, I2CDevice, new_counters
from sbmb.hal.imu_frames import (
    ACCEL_LSB_PER_G,
    AK8963_TO_CHIP,
    COUNT_MAX,
    COUNT_MIN,
    GYRO_LSB_PER_DPS,
    TEMP_LSB_PER_DEGC,
    TEMP_OFFSET_DEGC,
    accel_m_s2_per_count,
    accel_range_code,
    accel_range_of,
    gyro_rad_s_per_count,
    gyro_range_code,
    gyro_range_of,
)
from sbmb.hal.saturation import ACCEL_LIMIT, GYRO_LIMIT, SaturationWatch

SMPLRT_DIV = 0x19
CONFIG = 0x1A
GYRO_CONFIG = 0x1B
ACCEL_CONFIG = 0x1C
ACCEL_CONFIG2 = 0x1D
FIFO_EN = 0x23
INT_PIN_CFG = 0x37
USER_CTRL = 0x6A
PWR_MGMT_1 = 0x6B
PWR_MGMT_2 = 0x6C
FIFO_COUNTH = 0x72
FIFO_R_W = 0x74
INT_STATUS = 0x3A  # bit 0 RAW_DATA_RDY: a sample since the last read of it
ACCEL_XOUT_H = 0x3B  # the output registers: accel, temperature, gyro, as a FIFO sample
WHO_AM_I = 0x75

FIFO_SIZE = 512
FRAME_BYTES = 14  # per FIFO sample: accel x, y, z, temperature, gyro x, y, z (big-endian int16)
FIFO_MODE = 0x40  # CONFIG: a full FIFO keeps its data and drops new samples (no torn frames)
FIFO_EN_ALL = 0xF8  # FIFO_EN: temperature, gyro x/y/z, accel
USER_CTRL_FIFO_EN = 0x40
USER_CTRL_FIFO_RST = 0x04
DLPF_CODE = {250: 0, 184: 1, 92: 2, 41: 3, 20: 4, 10: 5, 5: 6}  # gyro bandwidth [Hz] -> DLPF_CFG / A_DLPF_CFG
UNDIVIDED_RATE_HZ = 8000  # the output data rate of DLPF_CFG 0 (250 Hz): SMPLRT_DIV does not apply
READS = ("fifo", "newest")
RESET_POLL_US = 1000
RESET_TIMEOUT_US = 100000  # the datasheet's longest start-up time
FIRST_SAMPLE_TIMEOUT_US = 50000
TEMP_RANGE_DEGC = (-40.0, 85.0)
TEMP_JUMP_DEGC = 5.0
REPAIR_WINDOW_US = 1000000

PARTS = {
    0x71: ("MPU-9250", True),
    0x73: ("MPU-9255", True),
    0x70: ("MPU-6500 (no magnetometer on this part)", False),
    0x75: ("MPU-6515-class part (no magnetometer on this part)", False),
    0x68: ("MPU-6050/MPU-9150 (older register map, not supported)", None),
}
REGISTER_NAMES = {SMPLRT_DIV: "SMPLRT_DIV", CONFIG: "CONFIG", GYRO_CONFIG: "GYRO_CONFIG",
                  ACCEL_CONFIG: "ACCEL_CONFIG", ACCEL_CONFIG2: "ACCEL_CONFIG2", FIFO_EN: "FIFO_EN",
                  INT_PIN_CFG: "INT_PIN_CFG", USER_CTRL: "USER_CTRL", PWR_MGMT_1: "PWR_MGMT_1",
                  PWR_MGMT_2: "PWR_MGMT_2"}

SETTINGS = {
    "address": (0x68, "I2C address: 0x68, or 0x69 with AD0 high"),
    "accel_range_g": (4, "g - accelerometer full scale: 2, 4, 8 or 16"),
    "gyro_range_dps": (500, "deg/s - gyroscope full scale: 250, 500, 1000 or 2000"),
    "dlpf_hz": (184, "Hz - digital low-pass bandwidth (gyro; accel alike): 250, 184, 92, 41, 20, 10 or 5"),
    "sample_rate_hz": (200,
                       "Hz - output data rate 1000 / (1 + SMPLRT_DIV), 4 ... 1000; 8000 with dlpf_hz 250"),
    "read": ("fifo",
             "fifo: the mean of the FIFO's samples since the last read; newest: the output registers"),
    "mag": (True, "use the AK8963 magnetometer"),
    "alignment": (("+x", "-y", "-z"), "chip axis along body x, y, z (FRD); chip face up, x forward"),
    "retries": (3, "retries of a failed I2C transfer"),
    "stale_limit": (5, "reads in a row without fresh data before a sensor fault"),
    "repair_limit": (3, "register repairs tolerated within one second"),
    "accel_saturation_limit": (ACCEL_LIMIT,
                               "reads in a row with a clipped accelerometer axis before a sensor fault"),
    "gyro_saturation_limit": (GYRO_LIMIT, "reads in a row with a clipped gyro axis before a sensor fault"),
    "stuck_samples": (50, "bit-identical FIFO samples in a row before a sensor fault (0: off)"),
    "mag_stale_limit": (50, "reads in a row without a magnetometer sample before a sensor fault"),
    "mag_overflow_limit": (100, "magnetometer overflows in a row before a sensor fault"),
}


def check_settings(settings):
    """Settings with defaults filled in; `ConfigError` names a bad key or value."""
    merged = {}
    for key in settings:
        if key not in SETTINGS:
            raise ConfigError("imu: unknown setting %r; known: %s" % (key, ", ".join(sorted(SETTINGS))))
    for key in SETTINGS:
        default = SETTINGS[key][0]
        merged[key] = (checks.typed_like(settings[key], default, "imu: %s" % key)
                       if key in settings else default)
    for key, table in (("accel_range_g", ACCEL_LSB_PER_G), ("gyro_range_dps", GYRO_LSB_PER_DPS),
                       ("dlpf_hz", DLPF_CODE)):
        if merged[key] not in table:
            raise ConfigError("imu: %s = %r is not one of %s" % (key, merged[key], sorted(table)))
    rate = merged["sample_rate_hz"]
    if merged["read"] not in READS:
        raise ConfigError("imu: read = %r is not one of %s" % (merged["read"], ", ".join(READS)))
    if merged["dlpf_hz"] == 250:
        if rate != UNDIVIDED_RATE_HZ:
            raise ConfigError("imu: sample_rate_hz = %r must be %d with dlpf_hz = 250 (the chip's undivided "
                              "rate)" % (rate, UNDIVIDED_RATE_HZ))
        if merged["read"] != "newest":
            raise ConfigError("imu: dlpf_hz = 250 needs read = \"newest\" (8 kHz samples overflow the FIFO "
                              "in 4.5 ms)")
    else:
        divider = 1000.0 / rate - 1 if rate else -1
        if divider != int(divider) or not 0 <= divider <= 255:
            raise ConfigError("imu: sample_rate_hz = %r must be 1000 / n for n = 1 ... 256" % rate)
    for key in ("retries", "stale_limit", "repair_limit", "accel_saturation_limit", "gyro_saturation_limit",
                "stuck_samples", "mag_stale_limit", "mag_overflow_limit"):
        checks.integer(merged[key], "imu: %s" % key, lo=0)
    merged["alignment"] = axes.parse_alignment(merged["alignment"], "imu.alignment")
    return merged


def register_table(settings):
    """The configured registers in write order: ((register, value), ...); every read re-checks them."""
    dlpf = DLPF_CODE[settings["dlpf_hz"]]
    fifo = settings["read"] == "fifo"
    divider = int(1000 // settings["sample_rate_hz"]) - 1 if settings["dlpf_hz"] != 250 else 0
    return (
        (PWR_MGMT_1, 0x01),  # awake, clock from the gyro PLL
        (PWR_MGMT_2, 0x00),  # every axis on
        (CONFIG, FIFO_MODE | dlpf),
        (SMPLRT_DIV, divider),
        (GYRO_CONFIG, gyro_range_code(settings["gyro_range_dps"])),  # FCHOICE_B = 0: DLPF in use
        (ACCEL_CONFIG, accel_range_code(settings["accel_range_g"])),
        (ACCEL_CONFIG2, dlpf),
        (FIFO_EN, FIFO_EN_ALL if fifo else 0x00),
        (INT_PIN_CFG, 0x02),  # bypass on: the AK8963 appears on our bus ...
        (USER_CTRL, USER_CTRL_FIFO_EN if fifo else 0x00),  # ... with the internal I2C master off; the FIFO
    )


class MPU9250:
    def __init__(self, bus, clock, **settings):
        s = check_settings(settings)
        self.settings = s
        self.clock = clock
        self.counters = new_counters(("samples", "fifo_samples", "stale_samples", "fifo_overflows",
                                      "fifo_resets", "register_checks", "register_repairs", "garbage_samples",
                                      "mag_samples", "mag_overruns", "mag_overflows", "faults"))
        self.device = I2CDevice(bus, s["address"], "MPU-9250", self.counters, s["retries"])
        self.magnetometer = AK8963(bus, clock, self.counters, s["retries"], s["mag_stale_limit"],
                                   s["mag_overflow_limit"]) if s["mag"] else None
        self.registers = register_table(s)
        self.saturation = SaturationWatch("MPU-9250", s["accel_range_g"], s["gyro_range_dps"], self.counters,
                                          s["accel_saturation_limit"], s["gyro_saturation_limit"])
        self.state = "new"
        self.part = None
        self.fault = None
        self.last_repair = None
        self.reset_us = None  # how long the last H_RESET took
        self.temperature_degc = None
        self._acc_scale = accel_m_s2_per_count(s["accel_range_g"])
        self._gyr_scale = gyro_rad_s_per_count(s["gyro_range_dps"])
        self._scales = (self.registers[4][1], self.registers[5][1])  # GYRO_CONFIG, ACCEL_CONFIG
        align = s["alignment"]
        self._align = align
        self._mag_map = axes.compose(align, AK8963_TO_CHIP)
        self._count_buf = bytearray(2)
        self._scale_buf = bytearray(2)
        self._fifo_buf = bytearray(FIFO_SIZE)
        self._newest = s["read"] == "newest"
        self._status_buf = bytearray(1)
        self._next_check = 0
        self._repairs_us = []
        self._held = None
        self._bad_reads = 0
        self._suspect = False
        self._same = 0
        self._sums = array("i", [0] * 7)  # per read: the words' sums over its samples
        self._words = array("i", [0] * 7)  # one sample's words
        self._motion = array("i", [0] * 6)  # the last sample's accel and gyro words (the stuck check)
        self._have_motion = False
        self._last_temp = None

    # --- start-up -----------------------------------------------------------------------------
    def start(self):
        """Reset -> configure -> run. Raises `SensorFault` with what was read and what it means."""
        try:
            self.state = "reset"
            self._identify()
            self._reset()
            self.state = "configure"
            self._configure()
            if self.magnetometer is not None:
                self.magnetometer.start()
            self._prime()
            self.fault = None
            self.state = "run"
        except SensorFault as exc:
            self._fault(exc)
            raise

    def _identify(self):
        try:
            who = self.device.read_byte(WHO_AM_I)
        except SensorFault as exc:
            raise SensorFault("no MPU-9250 answers (%s); check wiring, I2C bus number and address "
                              "(0x68, or 0x69 with AD0 high)" % exc, ABSENT)
        name, has_mag = PARTS.get(who, ("unknown part", None))
        self.part = name
        self._who = who
        if has_mag is None:
            raise SensorFault("WHO_AM_I (0x75) reads 0x%02X: %s; expected 0x71 (MPU-9250) or 0x73 (MPU-9255)"
                              % (who, name), WRONG_PART)
        if not has_mag and self.magnetometer is not None:
            raise SensorFault("WHO_AM_I (0x75) reads 0x%02X: %s; set mag = false in the board file to run "
                              "without one" % (who, name), WRONG_PART)

    def _reset(self):
        """H_RESET, then poll until WHO_AM_I and PWR_MGMT_1 read their reset values (0x01)."""
        self.device.write_byte(PWR_MGMT_1, 0x80)
        t0 = self.clock.now_us()
        seen = "no answer"
        while True:
            self.clock.sleep_until_us(self.clock.now_us() + RESET_POLL_US)
            who, power = self.device.probe_byte(WHO_AM_I), self.device.probe_byte(PWR_MGMT_1)
            if who == self._who and power == 0x01:
                self.reset_us = self.clock.now_us() - t0
                return
            if who is not None:
                seen = "WHO_AM_I 0x%02X, PWR_MGMT_1 0x%02X" % (who, power if power is not None else 0)
            if self.clock.now_us() - t0 >= RESET_TIMEOUT_US:
                raise SensorFault("MPU-9250 did not come back from its reset (H_RESET) within %d ms (%s)"
                                  % (RESET_TIMEOUT_US // 1000, seen), REGISTER)

    def _configure(self):
        for reg, value in self.registers:
            self.device.write_byte(reg, value)
        for reg, value in self.registers:
            got = self.device.read_byte(reg)
            if got != value:
                raise SensorFault("MPU-9250 %s (0x%02X) reads 0x%02X after writing 0x%02X"
                                  % (REGISTER_NAMES[reg], reg, got, value), REGISTER)
        self._fifo_reset()

    def _prime(self):
        """Waits for the first FIFO sample so that every read has a sample to return."""
        t0 = self.clock.now_us()
        self._held = None
        self._bad_reads = 0
        while self._held is None:
            self.clock.sleep_until_us(self.clock.now_us() + RESET_POLL_US)
            self._held, cause = self._read_data(self.clock.now_us())
            if self._held is None and self.clock.now_us() - t0 > FIRST_SAMPLE_TIMEOUT_US:
                raise SensorFault("MPU-9250 produced no sample within %d ms of its configuration (%s)"
                                  % (FIRST_SAMPLE_TIMEOUT_US // 1000, cause), STALE_REASON)

    # --- running ------------------------------------------------------------------------------
    def read(self):
        """The mean of the samples since the last read, in the body frame: gyr [rad/s], acc [m/s^2],
        mag [uT] or None; flags ACC_CLIPPED / GYR_CLIPPED / STALE."""
        if self.state != "run":
            raise SensorFault("MPU-9250 is not running (state %r): call start() first" % self.state,
                              NOT_RUNNING)
        try:
            return self._read()
        except SensorFault as exc:
            self._fault(exc)
            raise

    def _read(self):
        t = self.clock.now_us()  # integer microseconds: the sample's time stamp (t_us)
        try:
            checked = self._suspect  # the chip did not answer: it may have restarted
            if checked:
                self._check_all()
                self._suspect = False
            sample, cause = self._read_data(t)
            if sample is not None and not self._scales_hold():
                sample, cause = None, "the full-scale registers changed: %s" % self.last_repair
            elif sample is None and not checked:
                self._check_all()
            elif sample is not None:
                self._check_next()
        except BusError as exc:
            if exc.code == ERRNO_TIMEOUT:
                raise
            self._suspect = True
            sample, cause, reason = None, str(exc), IO
        else:
            reason = GARBAGE if cause and cause.startswith("implausible") else STALE_REASON
        if sample is not None:
            self._bad_reads = 0
            self._held = sample
            self.counters["samples"] += 1
            return sample
        return self._stale(t, cause, reason)

    def _stale(self, t, cause, reason):
        self._bad_reads += 1
        self.counters["stale_samples"] += 1
        if self._bad_reads > self.settings["stale_limit"]:
            raise SensorFault("MPU-9250: no fresh data for %d reads in a row (last: %s)"
                              % (self._bad_reads, cause), reason)
        held = self._held
        if held is None:
            return None
        return ImuSample(None, held.gyr, held.acc, None, held.flags | STALE, t)

    def _read_data(self, t):
        """(sample, None) as `read` says, or (None, why) when there is no usable data."""
        if not self._newest:
            return self._read_fifo(t)
        dev = self.device
        dev.read_into(INT_STATUS, self._status_buf)
        if not self._status_buf[0] & 0x01:
            return None, "no new sample since the last read (INT_STATUS RAW_DATA_RDY clear)"
        mag = self._read_mag()  # before the output registers: its bus time is not the sample's latency
        buf = memoryview(self._fifo_buf)[:FRAME_BYTES]
        dev.read_into(ACCEL_XOUT_H, buf)
        return self._average(t, buf, 1, mag)

    def _read_fifo(self, t):
        """(sample, None) from the FIFO's samples, or (None, why) when there is no usable data."""
        dev = self.device
        dev.read_into(FIFO_COUNTH, self._count_buf)
        count = ((self._count_buf[0] & 0x1F) << 8) | self._count_buf[1]
        if count > FIFO_SIZE - FRAME_BYTES:
            self.counters["fifo_overflows"] += 1
            self._fifo_reset()
            return None, "FIFO overflow (%d bytes): reads came too late" % count
        if count % FRAME_BYTES:
            self._fifo_reset()
            return None, "FIFO holds %d bytes, not whole %d-byte samples" % (count, FRAME_BYTES)
        n = count // FRAME_BYTES
        if n == 0:
            return None, "FIFO empty"
        buf = memoryview(self._fifo_buf)[:count]
        dev.read_into(FIFO_R_W, buf)
        return self._average(t, buf, n)

    def _average(self, t, buf, n, mag=False):
        """The mean of n samples in buf; mag: the magnetometer's reading (False: read it after them).
        The words are decoded into preallocated arrays (no tuple per sample: on MicroPython every
        object of more than one heap block costs a search of the heap)."""
        sums, w, last = self._sums, self._words, self._motion
        for i in range(7):
            sums[i] = 0
        acc_clip = gyr_clip = False
        limit = self.settings["stuck_samples"]
        last_temp = self._last_temp
        for k in range(n):
            o = k * FRAME_BYTES
            for i in range(7):  # big-endian int16
                v = (buf[o] << 8) | buf[o + 1]
                w[i] = v - 65536 if v & 0x8000 else v
                o += 2
            temp = w[3] / TEMP_LSB_PER_DEGC + TEMP_OFFSET_DEGC
            if (not TEMP_RANGE_DEGC[0] <= temp <= TEMP_RANGE_DEGC[1]
                    or (last_temp is not None and abs(temp - last_temp) > TEMP_JUMP_DEGC)):
                self.counters["garbage_samples"] += n
                self._last_temp = None
                self._fifo_reset()
                return None, "implausible data: temperature %.1f degC after %s" % (
                    temp, "%.1f degC" % last_temp if last_temp is not None else "none")
            last_temp = temp
            for i in range(7):
                sums[i] += w[i]
            if w[0] >= COUNT_MAX or w[0] <= COUNT_MIN or w[1] >= COUNT_MAX or w[1] <= COUNT_MIN \
                    or w[2] >= COUNT_MAX or w[2] <= COUNT_MIN:
                acc_clip = True
            if w[4] >= COUNT_MAX or w[4] <= COUNT_MIN or w[5] >= COUNT_MAX or w[5] <= COUNT_MIN \
                    or w[6] >= COUNT_MAX or w[6] <= COUNT_MIN:
                gyr_clip = True
            same = self._have_motion and w[0] == last[0] and w[1] == last[1] and w[2] == last[2] \
                and w[4] == last[3] and w[5] == last[4] and w[6] == last[5]
            self._same = self._same + 1 if same else 0
            last[0], last[1], last[2], last[3], last[4], last[5] = w[0], w[1], w[2], w[4], w[5], w[6]
            self._have_motion = True
            if limit and self._same >= limit:
                raise SensorFault("MPU-9250 output stuck: %d samples in a row are bit-identical %r"
                                  % (self._same + 1, tuple(last)), STUCK)
        self._last_temp = last_temp
        self.counters["fifo_samples"] += n
        self.temperature_degc = sums[3] / n / TEMP_LSB_PER_DEGC + TEMP_OFFSET_DEGC
        flags = self.saturation.check(acc_clip, gyr_clip)
        ka, kg, a = self._acc_scale / n, self._gyr_scale / n, self._align
        acc = (a[0][1] * ka * sums[a[0][0]], a[1][1] * ka * sums[a[1][0]], a[2][1] * ka * sums[a[2][0]])
        gyr = (a[0][1] * kg * sums[4 + a[0][0]], a[1][1] * kg * sums[4 + a[1][0]],
               a[2][1] * kg * sums[4 + a[2][0]])
        return ImuSample(None, gyr, acc, self._read_mag() if mag is False else mag, flags, t), None

    def _read_mag(self):
        if self.magnetometer is None:
            return None
        raw = self.magnetometer.read_ut()
        if raw is None:
            return None
        mm = self._mag_map
        self.counters["mag_samples"] += 1
        return (raw[mm[0][0]] * mm[0][1], raw[mm[1][0]] * mm[1][1], raw[mm[2][0]] * mm[2][1])

    # --- the register table -------------------------------------------------------------------
    def _scales_hold(self):
        """Reads GYRO_CONFIG and ACCEL_CONFIG in one burst; repairs the table if either changed."""
        self.device.read_into(GYRO_CONFIG, self._scale_buf)
        if (self._scale_buf[0], self._scale_buf[1]) == self._scales:
            return True
        self._repair(GYRO_CONFIG if self._scale_buf[0] != self._scales[0] else ACCEL_CONFIG,
                     self._scale_buf[0] if self._scale_buf[0] != self._scales[0] else self._scale_buf[1])
        return False

    def _check_next(self):
        reg, value = self.registers[self._next_check]
        self._next_check = (self._next_check + 1) % len(self.registers)
        self.counters["register_checks"] += 1
        got = self.device.read_byte(reg)
        if got != value:
            self._repair(reg, got)

    def _check_all(self):
        for reg, value in self.registers:
            self.counters["register_checks"] += 1
            got = self.device.read_byte(reg)
            if got != value:
                self._repair(reg, got)
                return

    def _repair(self, reg, got):
        want = dict(self.registers)[reg]
        what = "%s (0x%02X) read 0x%02X, expected 0x%02X" % (REGISTER_NAMES[reg], reg, got, want)
        if reg == ACCEL_CONFIG:
            what += " (+-%d g instead of +-%d g)" % (accel_range_of(got), accel_range_of(want))
        elif reg == GYRO_CONFIG:
            what += " (+-%d deg/s instead of +-%d deg/s)" % (gyro_range_of(got), gyro_range_of(want))
        now = self.clock.now_us()
        self._repairs_us = [t for t in self._repairs_us if now - t < REPAIR_WINDOW_US] + [now]
        self.counters["register_repairs"] += 1
        self.last_repair = what
        if len(self._repairs_us) > self.settings["repair_limit"]:
            raise SensorFault("MPU-9250 keeps losing its configuration: %d repairs within 1 s (last: %s)"
                              % (len(self._repairs_us), what), REGISTER)
        self._configure()
        self._same = 0
        self._last_temp = None
        if self.magnetometer is not None and not self.magnetometer.running():
            self.magnetometer.start()

    def _fifo_reset(self):
        if self._newest:
            return  # the FIFO is off
        self.counters["fifo_resets"] += 1
        self.device.write_byte(USER_CTRL, USER_CTRL_FIFO_EN | USER_CTRL_FIFO_RST)

    def _fault(self, exc):
        self.state = "fault"
        self.fault = exc
        self.counters["faults"] += 1
