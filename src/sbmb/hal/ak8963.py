"""AK8963 magnetometer (inside the MPU-9250), reached through the MPU-9250's I2C bypass at 0x0C.

`start()`: WIA check, soft reset, fuse-ROM read of the sensitivity adjustment (ASA), then 16-bit
continuous mode 2 (100 Hz), with power-down before each mode change as the datasheet asks.
`read_ut()`: one burst ST1..ST2; returns (x, y, z) [uT] in the AK8963's own axes with ASA applied, or
None when there is no new sample (ST1 DRDY clear) or the sample overflowed (ST2 HOFL: dropped).
Persistent silence or overflow raises `SensorFault`. MicroPython-safe.
"""

import struct

from sbmb.errors import ABSENT, MAG, WRONG_PART, SensorFault
from sbmb.hal.i2c_device import I2CDevice
from sbmb.hal.imu_frames import MAG_UT_PER_LSB_16BIT, asa_factor

ADDRESS = 0x0C
WIA = 0x00
WIA_VALUE = 0x48
ST1 = 0x02
ST2 = 0x09
CNTL1 = 0x0A
CNTL2 = 0x0B
ASAX = 0x10
MODE_POWER_DOWN = 0x00
MODE_FUSE_ROM = 0x0F
MODE_CONTINUOUS_100HZ_16BIT = 0x16


class AK8963:
    def __init__(self, bus, clock, counters, retries=3, stale_limit=50, overflow_limit=100):
        self.device = I2CDevice(bus, ADDRESS, "AK8963 magnetometer", counters, retries)
        self.clock = clock
        self.counters = counters
        self.stale_limit = stale_limit
        self.overflow_limit = overflow_limit
        self.asa = None
        self.scale_ut = (MAG_UT_PER_LSB_16BIT, MAG_UT_PER_LSB_16BIT, MAG_UT_PER_LSB_16BIT)
        self._buf = bytearray(8)
        self._stale = 0
        self._overflowing = 0

    def start(self):
        try:
            wia = self.device.read_byte(WIA)
        except SensorFault as exc:
            raise SensorFault("no AK8963 magnetometer answers at 0x0C through the MPU-9250 bypass (%s); "
                              "if this part has none, set mag = false in the board file" % exc, ABSENT)
        if wia != WIA_VALUE:
            raise SensorFault("AK8963 WIA (0x00) reads 0x%02X, expected 0x48: not an AK8963" % wia,
                              WRONG_PART)
        self.device.write_byte(CNTL2, 0x01)  # soft reset
        self._pause_us(1000)
        self._set_mode(MODE_FUSE_ROM)
        asa = bytearray(3)
        self.device.read_into(ASAX, asa)
        self.asa = tuple(asa)
        self.scale_ut = tuple(MAG_UT_PER_LSB_16BIT * asa_factor(a) for a in self.asa)
        self._set_mode(MODE_CONTINUOUS_100HZ_16BIT)
        mode = self.device.read_byte(CNTL1)
        if mode != MODE_CONTINUOUS_100HZ_16BIT:
            raise SensorFault("AK8963 CNTL1 (0x0A) reads 0x%02X after writing 0x16 (16-bit, 100 Hz)" % mode,
                              MAG)
        self._stale = 0
        self._overflowing = 0

    def read_ut(self):
        buf = self._buf
        self.device.read_into(ST1, buf)  # ST1, HXL..HZH, ST2: reading ST2 releases the data registers
        if not buf[0] & 0x01:
            self._stale += 1
            if self._stale > self.stale_limit:
                raise SensorFault("AK8963 data-ready (ST1 bit 0) has stayed clear for %d reads" % self._stale,
                                  MAG)
            return None
        self._stale = 0
        if buf[0] & 0x02:
            self.counters["mag_overruns"] += 1
        if buf[7] & 0x08:
            self.counters["mag_overflows"] += 1
            self._overflowing += 1
            if self._overflowing > self.overflow_limit:
                raise SensorFault("AK8963 magnetic overflow (ST2 bit 3) on %d samples in a row: "
                                  "a magnet or motor too close?" % self._overflowing, MAG)
            return None
        self._overflowing = 0
        x, y, z = struct.unpack_from("<hhh", buf, 1)
        s = self.scale_ut
        return (x * s[0], y * s[1], z * s[2])

    def running(self):
        """True if the AK8963 is still in 16-bit continuous mode (a brown-out powers it down)."""
        return self.device.probe_byte(CNTL1) == MODE_CONTINUOUS_100HZ_16BIT

    def _set_mode(self, mode):
        self.device.write_byte(CNTL1, MODE_POWER_DOWN)
        self._pause_us(100)
        self.device.write_byte(CNTL1, mode)
        self._pause_us(100)

    def _pause_us(self, us):
        self.clock.sleep_until_us(self.clock.now_us() + us)
