"""`sbmb bench imu_read`: cost of one MPU-9250 read + conversion (accel, gyro, temperature, AK8963).

Three figures per sample: the driver over the register-level emulated chip, the driver alone over a bus
that only copies stored register bytes (no chip logic), and the same under MicroPython when its binary
is installed. Beside them: the time the two bursts take on the wire (the physical floor of an I2C read)
and the 10 ms budget of a 100 Hz loop.
"""

import os
import shutil
import subprocess
import sys
import time

from sbmb.core.clock import VirtualClock
from sbmb.hal.mpu9250 import MPU9250
from sbmb.sim.emulated_mpu9250 import EmulatedMPU9250

NAME = "imu_read"
HELP = "microseconds per MPU-9250 read + conversion over the emulated bus, beside the I2C wire time"

LOOP_BUDGET_US = 10000.0
# Bits on the wire per read: start/address/register/restart/address, the data bytes, ACK bits (9 per byte).
MPU_BURST_BYTES = 3 + 15
AK_BURST_BYTES = 3 + 8


def _source(t_s):
    return (0.01, -0.02, 0.03), (0.1, -0.2, -9.8), (20.0, -5.0, 40.0)


class RecordedBus:
    """Returns register bytes captured from the emulated chip: costs only the copy."""

    def __init__(self, chip):
        self.memory = {0x68: bytes(chip.regs), 0x0C: bytes(chip.ak)}

    def readfrom_mem_into(self, address, reg, buf):
        buf[:] = self.memory[address][reg:reg + len(buf)]

    def writeto_mem(self, address, reg, buf):
        pass


def _time_reads(imu, clock, reads):
    t0 = time.perf_counter_ns()
    for _ in range(reads):
        clock.advance_us(1000)
        imu.read()
    return (time.perf_counter_ns() - t0) / 1000.0 / reads


def measure_cpython(reads):
    clock = VirtualClock()
    chip = EmulatedMPU9250(clock, _source)
    imu = MPU9250(chip, clock, alignment=("-y", "-x", "-z"))
    imu.start()
    emulated_us = _time_reads(imu, clock, reads)
    clock.advance_us(1000)
    imu.read()  # leave DRDY-set bytes in place for the recording
    chip.regs[0x3A] = 0x01
    chip.ak[0x02] = 0x01
    imu.device.bus = imu.magnetometer.device.bus = RecordedBus(chip)
    driver_us = _time_reads(imu, clock, reads)
    return emulated_us, driver_us


MICROPYTHON_SCRIPT = """
import time
from sbmb.core.clock import VirtualClock
from sbmb.hal.mpu9250 import MPU9250
from sbmb.sim.emulated_mpu9250 import EmulatedMPU9250
def source(t):
    return (0.01, -0.02, 0.03), (0.1, -0.2, -9.8), (20.0, -5.0, 40.0)
clock = VirtualClock()
chip = EmulatedMPU9250(clock, source)
imu = MPU9250(chip, clock, alignment=("-y", "-x", "-z"))
imu.start()
t0 = time.ticks_us()
for i in range(%d):
    clock.advance_us(1000)
    imu.read()
print(time.ticks_diff(time.ticks_us(), t0) / %d)
"""


def measure_micropython(reads):
    binary = os.path.join(os.path.dirname(sys.executable), "micropython")
    if not os.path.exists(binary):
        binary = shutil.which("micropython")
    if binary is None:
        return None
    src = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
    script = "import sys\nsys.path.insert(0, %r)\n" % src + MICROPYTHON_SCRIPT % (reads, reads)
    out = subprocess.run([binary, "-X", "heapsize=256K", "-c", script], capture_output=True, text=True, timeout=300)
    if out.returncode != 0:
        raise RuntimeError("micropython failed: %s" % out.stderr)
    return float(out.stdout.strip())


def wire_time_us(clock_hz):
    return (MPU_BURST_BYTES + AK_BURST_BYTES) * 9 / clock_hz * 1e6


def add_arguments(parser):
    parser.add_argument("--reads", type=int, default=20000, help="reads to time (default 20000)")


def run(args):
    emulated_us, driver_us = measure_cpython(args.reads)
    mp_us = measure_micropython(max(1, args.reads // 4))
    rows = [("CPython, driver + emulated chip", emulated_us), ("CPython, driver alone (recorded bytes)", driver_us)]
    if mp_us is not None:
        rows.append(("MicroPython unix (256 kB heap), driver + chip", mp_us))
    references = [("I2C wire time at 400 kHz (2 bursts, 261 bits)", wire_time_us(400e3)),
                  ("I2C wire time at 100 kHz (Pi default)", wire_time_us(100e3)),
                  ("loop budget at 100 Hz", LOOP_BUDGET_US)]
    print("MPU-9250 read + conversion: 15-byte accel/temp/gyro burst + 8-byte AK8963 burst, %d reads" % args.reads)
    print("%-48s %10s %12s %12s" % ("", "us/sample", "/ wire 400k", "/ budget"))
    for name, us in rows + references:
        print("%-48s %10.2f %12.3f %12.4f" % (name, us, us / references[0][1], us / LOOP_BUDGET_US))
    return 0
