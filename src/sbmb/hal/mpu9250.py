"""MPU-9250 driver at register level: accelerometer, gyroscope and (through bypass) the AK8963.

Handed its bus (MicroPython shape: `readfrom_mem_into`, `writeto_mem`) and a clock (`now_us`,
`sleep_until_us`). States: "new" -> `start()` runs reset -> configure -> "run"; a fault sets "fault"
(call `start()` again to recover). `read()` returns an `ImuSample` in the body frame FRD, SI units:
one 15-byte burst INT_STATUS..GYRO_ZOUT (reading INT_STATUS clears data-ready) and one 8-byte burst
from the AK8963. `counters` shows every error and dropped sample. MicroPython-safe.
"""

import math
import struct

from sbmb.core.messages import ImuSample
from sbmb.errors import ConfigError, SensorFault
from sbmb.hal import alignment as axes
from sbmb.hal.ak8963 import AK8963
from sbmb.hal.i2c_device import I2CDevice, new_counters

SMPLRT_DIV = 0x19
CONFIG = 0x1A
GYRO_CONFIG = 0x1B
ACCEL_CONFIG = 0x1C
ACCEL_CONFIG2 = 0x1D
INT_PIN_CFG = 0x37
INT_STATUS = 0x3A
USER_CTRL = 0x6A
PWR_MGMT_1 = 0x6B
PWR_MGMT_2 = 0x6C
WHO_AM_I = 0x75

STANDARD_GRAVITY = 9.80665
ACCEL_LSB_PER_G = {2: 16384.0, 4: 8192.0, 8: 4096.0, 16: 2048.0}
GYRO_LSB_PER_DPS = {250: 131.0, 500: 65.5, 1000: 32.8, 2000: 16.4}
FULL_SCALE_CODE = {2: 0, 4: 1, 8: 2, 16: 3, 250: 0, 500: 1, 1000: 2, 2000: 3}
DLPF_CODE = {184: 1, 92: 2, 41: 3, 20: 4, 10: 5, 5: 6}  # gyro bandwidth [Hz] -> DLPF_CFG / A_DLPF_CFG
TEMP_LSB_PER_DEGC = 333.87
RESET_WAIT_US = 100000

PARTS = {
    0x71: ("MPU-9250", True),
    0x73: ("MPU-9255", True),
    0x70: ("MPU-6500 (no magnetometer on this part)", False),
    0x75: ("MPU-6515-class part (no magnetometer on this part)", False),
    0x68: ("MPU-6050/MPU-9150 (older register map, not supported)", None),
}

# The AK8963's axes in the accel/gyro chip frame: x and y swapped, z inverted.
AK8963_TO_CHIP = ((1, 1), (0, 1), (2, -1))

SETTINGS = {
    "address": (0x68, "I2C address: 0x68, or 0x69 with AD0 high"),
    "accel_range_g": (4, "g - accelerometer full scale: 2, 4, 8 or 16"),
    "gyro_range_dps": (500, "deg/s - gyroscope full scale: 250, 500, 1000 or 2000"),
    "dlpf_hz": (41, "Hz - digital low-pass bandwidth: 184, 92, 41, 20, 10 or 5"),
    "sample_rate_hz": (1000, "Hz - output data rate 1000 / (1 + SMPLRT_DIV), 4 ... 1000"),
    "mag": (True, "use the AK8963 magnetometer"),
    "alignment": (("+x", "-y", "-z"), "chip axis along body x, y, z (FRD); chip face up, x forward"),
    "retries": (3, "retries of a failed I2C transfer before a sensor fault"),
    "stale_limit": (5, "reads in a row without new accel/gyro data before a sensor fault"),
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
        merged[key] = settings.get(key, SETTINGS[key][0])
    for key, table in (("accel_range_g", ACCEL_LSB_PER_G), ("gyro_range_dps", GYRO_LSB_PER_DPS),
                       ("dlpf_hz", DLPF_CODE)):
        if merged[key] not in table:
            raise ConfigError("imu: %s = %r is not one of %s" % (key, merged[key], sorted(table)))
    rate = merged["sample_rate_hz"]
    divider = 1000.0 / rate - 1 if rate else -1
    if divider != int(divider) or not 0 <= divider <= 255:
        raise ConfigError("imu: sample_rate_hz = %r must be 1000 / n for n = 1 ... 256" % rate)
    merged["alignment"] = axes.parse_alignment(merged["alignment"], "imu.alignment")
    return merged


class MPU9250:
    def __init__(self, bus, clock, **settings):
        s = check_settings(settings)
        self.settings = s
        self.clock = clock
        self.counters = new_counters(("samples", "stale_samples", "mag_samples", "mag_overruns",
                                      "mag_overflows", "faults"))
        self.device = I2CDevice(bus, s["address"], "MPU-9250", self.counters, s["retries"])
        self.magnetometer = AK8963(bus, clock, self.counters, s["retries"], s["mag_stale_limit"],
                                   s["mag_overflow_limit"]) if s["mag"] else None
        self.state = "new"
        self.part = None
        self.temperature_degc = None
        a_scale = STANDARD_GRAVITY / ACCEL_LSB_PER_G[s["accel_range_g"]]
        g_scale = math.pi / 180.0 / GYRO_LSB_PER_DPS[s["gyro_range_dps"]]
        align = s["alignment"]
        # Per body axis: (index into the 7 big-endian words acc x,y,z, temp, gyr x,y,z; signed scale).
        self._acc_map = tuple((i, sign * a_scale) for i, sign in align)
        self._gyr_map = tuple((4 + i, sign * g_scale) for i, sign in align)
        self._mag_map = axes.compose(align, AK8963_TO_CHIP)
        self._buf = bytearray(15)
        self._stale = 0

    def start(self):
        """Reset -> configure -> run. Raises `SensorFault` with what was read and what it means."""
        try:
            self.state = "reset"
            self._identify()
            self.device.write_byte(PWR_MGMT_1, 0x80)  # H_RESET
            self._pause_us(RESET_WAIT_US)
            self.state = "configure"
            self._configure()
            if self.magnetometer is not None:
                self.magnetometer.start()
            self._stale = 0
            self.state = "run"
        except SensorFault:
            self._fault()
            raise

    def read(self):
        """One sample in the body frame: gyr [rad/s], acc [m/s^2], mag [uT] or None."""
        if self.state != "run":
            raise SensorFault("MPU-9250 is not running (state %r): call start() first" % self.state)
        try:
            return self._read()
        except SensorFault:
            self._fault()
            raise

    def _read(self):
        buf = self._buf
        self.device.read_into(INT_STATUS, buf)
        t = self.clock.now_us() / 1e6
        if buf[0] & 0x01:
            self._stale = 0
        else:
            self.counters["stale_samples"] += 1
            self._stale += 1
            if self._stale > self.settings["stale_limit"]:
                raise SensorFault("MPU-9250 data-ready (INT_STATUS bit 0) has stayed clear for %d reads: "
                                  "the chip stopped sampling" % self._stale)
        words = struct.unpack_from(">hhhhhhh", buf, 1)
        am, gm = self._acc_map, self._gyr_map
        acc = (words[am[0][0]] * am[0][1], words[am[1][0]] * am[1][1], words[am[2][0]] * am[2][1])
        gyr = (words[gm[0][0]] * gm[0][1], words[gm[1][0]] * gm[1][1], words[gm[2][0]] * gm[2][1])
        self.temperature_degc = words[3] / TEMP_LSB_PER_DEGC + 21.0
        mag = None
        if self.magnetometer is not None:
            raw = self.magnetometer.read_ut()
            if raw is not None:
                mm = self._mag_map
                mag = (raw[mm[0][0]] * mm[0][1], raw[mm[1][0]] * mm[1][1], raw[mm[2][0]] * mm[2][1])
                self.counters["mag_samples"] += 1
        self.counters["samples"] += 1
        return ImuSample(t, gyr, acc, mag)

    def _identify(self):
        try:
            who = self.device.read_byte(WHO_AM_I)
        except SensorFault as exc:
            raise SensorFault("no MPU-9250 answers (%s); check wiring, I2C bus number and address "
                              "(0x68, or 0x69 with AD0 high)" % exc)
        name, has_mag = PARTS.get(who, ("unknown part", None))
        self.part = name
        if has_mag is None:
            raise SensorFault("WHO_AM_I (0x75) reads 0x%02X: %s; expected 0x71 (MPU-9250) or 0x73 (MPU-9255)"
                              % (who, name))
        if not has_mag and self.magnetometer is not None:
            raise SensorFault("WHO_AM_I (0x75) reads 0x%02X: %s; set mag = false in the board file to run "
                              "without one" % (who, name))

    def _configure(self):
        s = self.settings
        dlpf = DLPF_CODE[s["dlpf_hz"]]
        registers = (
            (PWR_MGMT_1, 0x01),  # awake, clock from the gyro PLL
            (PWR_MGMT_2, 0x00),  # every axis on
            (CONFIG, dlpf),
            (SMPLRT_DIV, int(1000 // s["sample_rate_hz"]) - 1),
            (GYRO_CONFIG, FULL_SCALE_CODE[s["gyro_range_dps"]] << 3),  # FCHOICE_B = 0: DLPF in use
            (ACCEL_CONFIG, FULL_SCALE_CODE[s["accel_range_g"]] << 3),
            (ACCEL_CONFIG2, dlpf),
            (USER_CTRL, 0x00),  # internal I2C master off ...
            (INT_PIN_CFG, 0x02),  # ... and bypass on: the AK8963 appears on our bus
        )
        for reg, value in registers:
            self.device.write_byte(reg, value)
        for reg, value in registers:
            got = self.device.read_byte(reg)
            if got != value:
                raise SensorFault("MPU-9250 register 0x%02X reads 0x%02X after writing 0x%02X" % (reg, got, value))

    def _fault(self):
        self.state = "fault"
        self.counters["faults"] += 1

    def _pause_us(self, us):
        self.clock.sleep_until_us(self.clock.now_us() + us)
