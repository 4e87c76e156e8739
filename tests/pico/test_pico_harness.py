"""The emulated RP2040's I2C bus and pads behave as the chip's do where the runtime depends on it: a
register read from a device that NACKs fails at once with EIO (MicroPython ends it with a bit-banged
zero-length write, whose released SCL must read high through the pull-up), and a pulled pin reads its
pull. Times are the Pico's own ticks_us, in emulated cycles."""

from sbmb.hal.pico_board import i2c_timeout_us
from sbmb.sim.pico_harness import EVENT_PREFIX, PicoHarness, default_firmware, make_image

FREQ = 400000
MAIN = """import machine, time
i2c = machine.I2C(0, sda=machine.Pin(4), scl=machine.Pin(5), freq=%d, timeout=%d)
buf = bytearray(2)
def read(address):
    t0 = time.ticks_us()
    try:
        i2c.readfrom_mem_into(address, 0x75, buf)
        r = list(buf)
    except OSError as e:
        r = e.args[0]
    return [r, time.ticks_diff(time.ticks_us(), t0)]
up = machine.Pin(2, machine.Pin.IN, machine.Pin.PULL_UP)
down = machine.Pin(3, machine.Pin.IN, machine.Pin.PULL_DOWN)
print('%s' + repr({'off': read(0x69), 'off_again': read(0x69), 'on': read(0x68),
                   'up': up.value(), 'down': down.value()}).replace("'", '"'))
"""

class OneChip:
    """Answers at 0x68 only (every read byte 0x71); every other address is NACKed."""

    def __init__(self):
        self.connects = []

    def i2c_connect(self, address):
        self.connects.append(address)
        return address == 0x68

    def i2c_write(self, address, data):
        pass

    def i2c_read(self, address):
        return 0x71


def _boot(tmp_path, timeout_us):
    folder = tmp_path / "fs"
    folder.mkdir()
    (folder / "main.py").write_text(MAIN % (FREQ, timeout_us, EVENT_PREFIX))
    make_image(str(folder), str(tmp_path / "fs.img"))
    chip = OneChip()
    pico = PicoHarness(default_firmware(), str(tmp_path / "fs.img"), devices={0: chip})
    try:
        for _ in range(3000):  # 3 s of emulated time at most; it is done after ~30 ms
            pico.step(1000)
            if pico.events:
                break
    finally:
        pico.close()
    assert pico.events, "main.py printed nothing: %s" % pico.console[-5:]
    return pico.events[0][1], chip


def test_a_nacked_register_read_fails_with_eio_long_before_the_i2c_timeout(tmp_path):
    timeout_us = i2c_timeout_us(FREQ)  # the pico board's, 13.5 ms at 400 kHz
    got, chip = _boot(tmp_path, timeout_us)
    for key in ("off", "off_again"):
        errno, took_us = got[key]
        assert errno == 5  # EIO: the address was not acknowledged; not ETIMEDOUT (110)
        assert 0 < took_us < timeout_us / 10  # the STOP after the NACK does not wait the timeout out
    assert got["on"][0] == [0x71, 0x71]  # the chip that answers is read as before
    assert chip.connects.count(0x69) == 2  # one address phase each; the STOP is bit-banged on the pins


def test_a_pin_with_its_pull_up_on_reads_high_and_with_its_pull_down_reads_low(tmp_path):
    got, _chip = _boot(tmp_path, i2c_timeout_us(FREQ))
    assert (got["up"], got["down"]) == (1, 0)
