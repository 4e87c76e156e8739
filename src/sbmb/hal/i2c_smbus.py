"""The MicroPython I2C bus shape (`readfrom_mem_into`, `writeto_mem`) over Linux smbus2.

smbus2 is imported only when no bus object is handed in (it is in the `pi` extra). A short kernel
adapter timeout (ioctl I2C_TIMEOUT, units of 10 ms) turns a hung bus into OSError errno 110 quickly
instead of the default second or more. SMBus block transfers carry at most 32 bytes; longer reads are
split.
"""

from sbmb.errors import ConfigError

I2C_TIMEOUT = 0x0702  # linux/i2c-dev.h
SMBUS_BLOCK_MAX = 32


class SMBusI2C:
    def __init__(self, bus_number=1, timeout_ms=20, smbus=None):
        if smbus is None:
            import fcntl

            try:
                from smbus2 import SMBus
            except ImportError:
                raise ConfigError("smbus2 is not installed: pip install 'sbmb[pi]'")
            try:
                smbus = SMBus(bus_number)
            except OSError as exc:
                raise ConfigError("I2C bus /dev/i2c-%d cannot be opened (%s): enable I2C and join the i2c "
                                  "group (tools/install-pi.sh), or fix [i2c] bus" % (bus_number, exc))
            if timeout_ms:
                fcntl.ioctl(smbus.fd, I2C_TIMEOUT, max(1, timeout_ms // 10))
        self.bus_number = bus_number
        self.smbus = smbus

    def readfrom_mem_into(self, address, reg, buf):
        n = len(buf)
        done = 0
        while done < n:
            size = min(SMBUS_BLOCK_MAX, n - done)
            data = self.smbus.read_i2c_block_data(address, reg + done, size)
            buf[done:done + size] = bytes(data)
            done += size

    def writeto_mem(self, address, reg, buf):
        self.smbus.write_i2c_block_data(address, reg, list(buf))

    def close(self):
        self.smbus.close()
