"""The emulated Raspberry Pi Pico, driven from Python (development and tests; never on the bike).

`PicoHarness` runs firmware/pico/harness.js in node: MicroPython v1.28.0 (the shipped RPI_PICO build)
in the rp2040js RP2040 emulator, booting a littlefs image of a bundle (`make_image`). It is held in
lockstep: the emulated RP2040 only runs when `step(us)` asks, and its clock (125 MHz cycles, what
`time.ticks_us` counts on it) is the only time. While it runs, every I2C address phase, written byte
and read byte is answered here by the devices on its buses (an `EmulatedMPU9250`: the same registers as
`sbmb sim --imu emulated`), what it writes to its USB serial is collected as lines, and after each step
the watched pins come back: `("pwm", duty, period_us)` for a pin on a PWM slice, 1 / 0 for a driven
output, None for an input (the RP2040 pads reset with their pull-downs on). A watchdog reset holds the
chip in reset from then on (`wdt_us`): every pin is an input again.
"""

import json
import os
import shutil
import subprocess

from sbmb.errors import UserError

PICO_DIR = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", "..", "..", "firmware", "pico"))
FIRMWARE = "micropython-1.28.0-rp2-RPI_PICO.bin"
BOOTROM = "rp2040-bootrom-b1.bin"
# MicroPython's RPI_PICO filesystem: littlefs2, 352 blocks of 4096 B at flash offset 0xa0000
FS_BLOCK_SIZE = 4096
FS_BLOCK_COUNT = 352
EVENT_PREFIX = "@sbmb "


def pico_dir():
    """firmware/pico of the source checkout, with rp2040js installed; UserError saying what is missing."""
    if not os.path.isfile(os.path.join(PICO_DIR, "harness.js")):
        raise UserError("the Pico emulation is not at %s: it needs a source checkout of sbmb (git clone, "
                        "then pip install -e '.[pico]')" % PICO_DIR)
    if shutil.which("node") is None:
        raise UserError("node is not installed: the emulated Pico runs in node (Debian: apt install nodejs "
                        "npm)")
    if not os.path.isdir(os.path.join(PICO_DIR, "node_modules", "rp2040js")):
        raise UserError("rp2040js is not installed: npm ci --prefix %s (tools/test.sh does it)" % PICO_DIR)
    return PICO_DIR


def default_firmware():
    return os.path.join(PICO_DIR, FIRMWARE)


def make_image(folder, image_path):
    """A littlefs2 image of `folder` as the Pico's filesystem (its main.py runs at boot); returns the
    number of files."""
    try:
        from littlefs import LittleFS
    except ImportError:
        raise UserError("littlefs-python is not installed: pip install 'sbmb[pico]'")
    fs = LittleFS(block_size=FS_BLOCK_SIZE, block_count=FS_BLOCK_COUNT, read_size=32, prog_size=32,
                  lookahead_size=32, name_max=255)
    n = 0
    for d, _dirs, files in sorted(os.walk(folder)):
        rel = os.path.relpath(d, folder).replace(os.sep, "/")
        if rel != ".":
            fs.mkdir(rel)
        for name in sorted(files):
            with fs.open(name if rel == "." else rel + "/" + name, "wb") as out:
                with open(os.path.join(d, name), "rb") as f:
                    out.write(f.read())
            n += 1
    with open(image_path, "wb") as f:
        f.write(fs.context.buffer)
    return n


class PicoHarness:
    """One emulated Pico. `devices`: {i2c bus: device with i2c_connect / i2c_write / i2c_read};
    `watch`: GPIO numbers whose state `step` returns; `on_time(t_us)`: called with the emulated time
    before each I2C transfer is answered (a chip catches up on its samples to then)."""

    def __init__(self, firmware, image, devices=None, watch=(), on_time=None):
        self.proc = subprocess.Popen(["node", os.path.join(pico_dir(), "harness.js"), firmware, image,
                                      os.path.join(PICO_DIR, BOOTROM)],
                                     stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True, bufsize=1)
        self.devices = devices or {}
        self.on_time = on_time
        self.t_us = 0.0
        self.cycles = 0
        self.wdt_us = None
        self.events = []  # (t_us, event dict) of the @sbmb lines
        self.console = []  # every other line the Pico printed
        self.uart_tx = {}  # uart number -> bytearray the Pico sent
        self._usb = ""
        self._send("watch " + " ".join(str(p) for p in watch))
        self._expect("ok")
        self.watch = tuple(watch)

    def _send(self, line):
        self.proc.stdin.write(line + "\n")
        self.proc.stdin.flush()

    def _expect(self, word):
        line = self._serve()
        if line.split()[0] != word:
            raise RuntimeError("pico harness: expected %r, got %r" % (word, line))
        return line

    def _serve(self):
        """Answers the emulator's requests until a line that is not one; returns it."""
        while True:
            line = self.proc.stdout.readline()
            if not line:
                raise RuntimeError("the pico harness (node) exited")
            w = line.split()
            kind = w[0]
            if kind == "usb":
                self.t_us = float(w[2])
                self._take_usb(bytes.fromhex(w[1]).decode("latin-1"))
            elif kind in ("c", "w", "r"):
                self._i2c(kind, w)
            elif kind == "uart":
                self.uart_tx.setdefault(int(w[1]), bytearray()).append(int(w[2], 16))
            elif kind == "wdt":
                self.wdt_us = float(w[1])
            elif kind == "error":
                raise RuntimeError("pico harness: %s" % line.strip())
            else:
                return line

    def _i2c(self, kind, w):
        bus, address, t_us = int(w[1]), int(w[2]), float(w[-1])
        self.t_us = t_us
        if self.on_time is not None:
            self.on_time(t_us)
        device = self.devices.get(bus)
        if kind == "c":
            self._send("1" if device is not None and device.i2c_connect(address) else "0")
        elif kind == "w":
            if device is not None:
                device.i2c_write(address, bytes.fromhex(w[3]))
        else:
            self._send(str(device.i2c_read(address) if device is not None else 0xFF))

    def _take_usb(self, text):
        self._usb += text
        while "\n" in self._usb:
            line, self._usb = self._usb.split("\n", 1)
            line = line.rstrip("\r")
            if line.startswith(EVENT_PREFIX):
                try:
                    self.events.append((self.t_us, json.loads(line[len(EVENT_PREFIX):])))
                    continue
                except ValueError:
                    pass
            self.console.append(line)

    def step(self, us):
        """Runs the RP2040 for `us` of its clock; returns {pin: state} of the watched pins."""
        self._send("step %.3f" % us)
        w = self._expect("at").split()
        self.t_us, self.cycles = float(w[1]), int(w[2])
        pins = {}
        for item in w[3:]:
            parts = item.split(":")
            kind = parts[1]
            pins[int(parts[0])] = (("pwm", float(parts[2]), float(parts[3])) if kind == "p"
                                   else 1 if kind == "h" else 0 if kind == "l" else None)
        return pins

    def uart(self, n, data):
        """Bytes into UARTn's RX pin (what the HC-05 sends)."""
        self._send("uart %d %s" % (n, bytes(data).hex()))
        self._expect("ok")

    def scratch(self, n, value):
        """WATCHDOG SCRATCHn := value: the emulated test stand's request to the runtime (a real Pico's
        scratch registers power up zero)."""
        self._send("scratch %d %d" % (n, value))
        self._expect("ok")

    def close(self):
        if self.proc.poll() is None:
            try:
                self._send("quit")
                self.proc.wait(timeout=5)
            except (OSError, subprocess.TimeoutExpired):
                self.proc.kill()
                self.proc.wait()
