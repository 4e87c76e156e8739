"""`sbmb bench imu_read`: what one MPU-9250 read costs, and what the chip's filter and FIFO settings do
to the data the 100 Hz loop gets.

Cost per read: our driver over the register-level emulated chip (its defaults: the FIFO's 200 Hz
samples averaged, the full-scale pair and one table register checked, the AK8963); the peer driver
micropython-mpu9250 (acceleration + gyro + magnetic, four transfers, no FIFO, no checks, no axis alignment)
over the same chip, when installed (`bench` extra); our driver alone over a bus that only copies stored
register bytes; ours under MicroPython when its binary is installed. Beside them: the time the transfers take
on the wire at 400 kHz and 100 kHz (the physical floor of an I2C read) and the 10 ms budget of a 100 Hz loop.

Filter and FIFO: each configuration read every 10 ms through the emulated chip (its DLPF model: a
first-order low-pass at the datasheet's bandwidth plus the datasheet's delay; our model, not the
silicon). Figures: the output noise for the datasheet's noise densities (gyro 0.01 deg/s/rtHz, accel
300 ug/rtHz, sampled at 1 kHz), a 95 Hz vibration's alias at 5 Hz (output/input amplitude), the delay
of a slow ramp, the bytes on the bus per read, and the closed loop (`sbmb sim --imu emulated`, 6 s,
seed 0): the RMS wheel voltage beside that of `sbmb sim`'s sensor model (the shipped set-up's DLPF delay
and sample age, no registers). "before": a chip set up for DLPF
41 Hz at 1 kHz, read through its data registers every 10 ms (nine samples in ten never read); "shipped":
pi.toml's set-up, DLPF 250 Hz at 8 kHz, the newest sample read (its noise: the same density at 8 kHz).
`--json`: the figures as JSON on stdout, the tables on stderr.
"""

import math
import os
import random
import shutil
import struct
import subprocess
import sys
import time
import types

import sbmb
from sbmb.core.clock import VirtualClock
from sbmb.hal.imu_frames import accel_m_s2_per_count, gyro_rad_s_per_count
from sbmb.hal.mpu9250 import MPU9250
from sbmb.sim.emulated_mpu9250 import ACCEL_XOUT_H, FIFO_COUNTH, FIFO_R_W, GYRO_XOUT_H, EmulatedMPU9250
from benchmarks.output import tables_or_json

NAME = "imu_read"
HELP = "MPU-9250 read: cost beside the I2C wire time; DLPF/FIFO settings: noise, aliasing, delay, closed loop"

LOOP_BUDGET_US = 10000.0
READ_US = 10000
PEER_BYTES = (3 + 6) * 3 + (3 + 1)  # accel, gyro, mag data, then ST2
PEER_MODULES = ("mpu9250", "mpu6500", "ak8963")
DEG = math.pi / 180.0
GYRO_DENSITY_RAD_S = 0.01 * DEG  # per rtHz (datasheet)
ACCEL_DENSITY_M_S2 = 300e-6 * 9.80665
CHIP_RATE_HZ = 1000.0
VIBRATION_HZ = 95.0

BEFORE = {"dlpf_hz": 41, "sample_rate_hz": 1000}  # the "before" chip set-up: 41 Hz DLPF, 1 kHz, newest read
# (label, driver settings; None: the register read of the newest sample of a chip set up with BEFORE)
CONFIGS = (
    ("before: DLPF 41 Hz, newest of 10 at 1 kHz", None),
    ("DLPF 41 Hz, 100 Hz, 1 sample per read", {"dlpf_hz": 41, "sample_rate_hz": 100}),
    ("DLPF 184 Hz, 1 kHz FIFO, mean of 10 (PX4)", {"dlpf_hz": 184, "sample_rate_hz": 1000}),
    ("DLPF 92 Hz, 500 Hz FIFO, mean of 5", {"dlpf_hz": 92, "sample_rate_hz": 500}),
    ("DLPF 92 Hz, 200 Hz FIFO, mean of 2", {"dlpf_hz": 92, "sample_rate_hz": 200}),
    ("DLPF 184 Hz, 200 Hz FIFO, mean of 2 (driver default)", {"dlpf_hz": 184, "sample_rate_hz": 200}),
    ("DLPF 41 Hz, 1 kHz FIFO, mean of 10", {"dlpf_hz": 41, "sample_rate_hz": 1000}),
    ("DLPF 20 Hz, 100 Hz, 1 sample per read", {"dlpf_hz": 20, "sample_rate_hz": 100}),
    ("DLPF 250 Hz, newest at 8 kHz (shipped, pi.toml)",
     {"dlpf_hz": 250, "sample_rate_hz": 8000, "read": "newest"}),
)
# The old read in the closed loop: every tenth sample of DLPF 41 Hz at 1 kHz is the 100 Hz output's sample.
BEFORE_IN_THE_LOOP = {"dlpf_hz": 41, "sample_rate_hz": 100}


class NoisySource:
    """A constant motion plus small deterministic noise (a live chip's samples always differ)."""

    def __init__(self, gyr=(0.01, -0.02, 0.03), acc=(0.1, -0.2, -9.8), mag=(20.0, -5.0, 40.0), seed=0):
        self.gyr, self.acc, self.mag = gyr, acc, mag
        self.rng = random.Random(seed)

    def __call__(self, t_s):
        g = self.rng.gauss
        return (tuple(v + 0.001 * g(0, 1) for v in self.gyr), tuple(v + 0.005 * g(0, 1) for v in self.acc),
                self.mag)


class RecordedBus:
    """Returns register bytes and a FIFO burst captured from the emulated chip: costs only the copy."""

    def __init__(self, chip):
        self.memory = {0x68: bytes(chip.regs), 0x0C: bytes(chip.ak)}
        self.fifo = chip.peek_fifo()
        n = len(self.fifo)
        self.count = bytes((n >> 8, n & 0xFF))

    def readfrom_mem_into(self, address, reg, buf):
        if address == 0x68 and reg == FIFO_COUNTH:
            buf[:] = self.count
        elif address == 0x68 and reg == FIFO_R_W:
            buf[:] = self.fifo[:len(buf)]
        else:
            buf[:] = self.memory[address][reg:reg + len(buf)]

    def writeto_mem(self, address, reg, buf):
        pass


class WireCounter:
    """Counts the bits a bus carries: per transfer address + register (+ repeated-start address) + data,
    9 bits a byte with the acknowledge."""

    def __init__(self, bus):
        self.bus = bus
        self.bits = 0

    def readfrom_mem_into(self, address, reg, buf):
        self.bits += 9 * (3 + len(buf))
        self.bus.readfrom_mem_into(address, reg, buf)

    def writeto_mem(self, address, reg, buf):
        self.bits += 9 * (2 + len(buf))
        self.bus.writeto_mem(address, reg, buf)


def _per_sample_us(read_once, clock, reads, batches=5):
    """The fastest of `batches` timings [us per read]: the machine is shared, the minimum is the cost."""
    n = max(1, reads // batches)
    best = None
    for _ in range(batches):
        t0 = time.perf_counter_ns()
        for _ in range(n):
            clock.advance_us(READ_US)
            read_once()
        us = (time.perf_counter_ns() - t0) / 1000.0 / n
        best = us if best is None else min(best, us)
    return best


def measure_cpython(reads):
    """(us per read over the emulated chip, us over recorded bytes, wire bits per read)."""
    clock = VirtualClock()
    chip = EmulatedMPU9250(clock, NoisySource())
    counter = WireCounter(chip)
    imu = MPU9250(counter, clock, alignment=("-y", "-x", "-z"))
    imu.start()
    emulated_us = _per_sample_us(imu.read, clock, reads)
    counter.bits = 0
    clock.advance_us(READ_US)
    imu.read()
    bits = counter.bits
    clock.advance_us(READ_US)
    chip.ak[0x02] = 0x01
    recorded = RecordedBus(chip)
    imu.device.bus = imu.magnetometer.device.bus = recorded
    driver_us = _per_sample_us(imu.read, clock, reads)
    return emulated_us, driver_us, bits


MICROPYTHON_SCRIPT = """
import time
from sbmb.core.clock import VirtualClock
from sbmb.hal.imu_frames import accel_m_s2_per_count, gyro_rad_s_per_count
from sbmb.hal.mpu9250 import MPU9250
from sbmb.sim.emulated_mpu9250 import EmulatedMPU9250
k = [0]
def source(t):
    k[0] += 1
    d = ((k[0] * 7919) %% 13 - 6) * 1e-4
    return (0.01 + d, -0.02, 0.03), (0.1, -0.2 + d, -9.8), (20.0, -5.0, 40.0)
clock = VirtualClock()
chip = EmulatedMPU9250(clock, source)
imu = MPU9250(chip, clock, alignment=("-y", "-x", "-z"))
imu.start()
t0 = time.ticks_us()
for i in range(%d):
    clock.advance_us(10000)
    imu.read()
print(time.ticks_diff(time.ticks_us(), t0) / %d)
"""


def measure_micropython(reads):
    binary = os.path.join(os.path.dirname(sys.executable), "micropython")
    if not os.path.exists(binary):
        binary = shutil.which("micropython")
    if binary is None:
        return None
    src = os.path.dirname(os.path.dirname(os.path.abspath(sbmb.__file__)))  # what holds the sbmb package
    script = "import sys\nsys.path.insert(0, %r)\n" % src + MICROPYTHON_SCRIPT % (reads, reads)
    out = subprocess.run([binary, "-X", "heapsize=512K", "-c", script], capture_output=True, text=True,
                         timeout=300)
    if out.returncode != 0:
        raise RuntimeError("micropython failed: %s" % out.stderr)
    return float(out.stdout.strip())


def open_peer(clock, chip):
    """micropython-mpu9250's MPU9250 on `chip`, imported with MicroPython shims; None if not installed."""
    machine = types.ModuleType("machine")
    machine.I2C = machine.Pin = object
    micropython = types.ModuleType("micropython")
    micropython.const = lambda value: value
    utime = types.ModuleType("utime")
    utime.sleep_ms = lambda ms: clock.advance_us(ms * 1000)
    ustruct = types.ModuleType("ustruct")
    ustruct.unpack = struct.unpack
    # MicroPython's pack_into wraps out-of-range values (the peer packs 0x80 as "<b"); CPython's refuses.
    ustruct.pack_into = lambda fmt, buf, offset, value: struct.pack_into(
        fmt.upper(), buf, offset, value & (0xFF if fmt[-1] == "b" else 0xFFFF))
    shims = {"machine": machine, "micropython": micropython, "ustruct": ustruct, "utime": utime}
    added = [name for name in shims if name not in sys.modules]
    sys.modules.update((name, shims[name]) for name in added)
    try:
        for name in PEER_MODULES:
            sys.modules.pop(name, None)  # import afresh, bound to this run's clock
        try:
            import mpu9250 as peer
        except ImportError:
            return None
        return peer.MPU9250(chip)
    finally:
        for name in added:
            del sys.modules[name]


def measure_peer(reads):
    """(us per sample on the emulated chip, us on recorded bytes), or None when the peer is not installed."""
    clock = VirtualClock()
    chip = EmulatedMPU9250(clock, NoisySource())
    imu = open_peer(clock, chip)
    if imu is None:
        return None

    def read_once():
        return imu.acceleration, imu.gyro, imu.magnetic

    on_chip = _per_sample_us(read_once, clock, reads)
    imu.mpu6500.i2c = imu.ak8963.i2c = RecordedBus(chip)
    return on_chip, _per_sample_us(read_once, clock, reads)


def wire_time_us(bits, clock_hz):
    return bits / clock_hz * 1e6


# --- filter and FIFO ----------------------------------------------------------------------------------

class _Reader:
    """Reads one configuration every 10 ms: through the driver, or (settings None) as the old driver did:
    the data registers' newest sample of a chip configured with `chip_settings`."""

    def __init__(self, source, settings):
        self.clock = VirtualClock()
        self.chip = EmulatedMPU9250(self.clock, source)
        self.counter = WireCounter(self.chip)
        self.imu = MPU9250(self.counter, self.clock, alignment=("+x", "+y", "+z"), mag=False,
                           accel_range_g=16,
                           gyro_range_dps=2000, **(settings if settings is not None else BEFORE))
        self.imu.start()
        if settings is None:  # the register read: the data registers every 10 ms (INT_STATUS burst)
            self.imu = None
        self.buf = bytearray(15)

    def read(self):
        """(gyro x [rad/s], accel x [m/s^2], wire bits) of one read after 10 ms."""
        self.clock.advance_us(READ_US)
        if self.imu is not None:
            self.counter.bits = 0
            s = self.imu.read()
            return s.gyr[0], s.acc[0], self.counter.bits
        self.chip.readfrom_mem_into(0x68, 0x3A, self.buf)
        ax = struct.unpack_from(">h", self.buf, 1 + ACCEL_XOUT_H - 0x3B)[0] * accel_m_s2_per_count(16)
        gx = struct.unpack_from(">h", self.buf, 1 + GYRO_XOUT_H - 0x3B)[0] * gyro_rad_s_per_count(2000)
        return gx, ax, 9 * (3 + 15)


def _std(values):
    m = sum(values) / len(values)
    return math.sqrt(sum((v - m) ** 2 for v in values) / len(values))


def measure_filter(settings, reads=1000, seed=0):
    """{noise_gyro_dps, noise_accel_mg, alias, delay_ms, bytes}: one configuration, 10 ms reads."""
    rng = random.Random(seed)
    rate_hz = 8000.0 if (settings or {}).get("dlpf_hz") == 250 else CHIP_RATE_HZ  # the chip's own sampling
    sg = GYRO_DENSITY_RAD_S * math.sqrt(rate_hz / 2)
    sa = ACCEL_DENSITY_M_S2 * math.sqrt(rate_hz / 2)

    def noise(t_s):
        return ((0.2 + sg * rng.gauss(0, 1), 0.0, 0.0), (1.0 + sa * rng.gauss(0, 1), 0.0, 9.8),
                (20.0, 5.0, 40.0))

    reader = _Reader(noise, settings)
    rows = [reader.read() for _ in range(reads)]
    out = {"noise_gyro_dps": _std([r[0] for r in rows]) / DEG,
           "noise_accel_mg": _std([r[1] for r in rows]) / 9.80665e-3, "bytes": rows[-1][2] / 9.0}
    amplitude = 10 * DEG
    wobble = random.Random(seed + 1)

    def vibration(t_s):
        return ((amplitude * math.sin(2 * math.pi * VIBRATION_HZ * t_s) + 1e-4 * wobble.gauss(0, 1), 0.0,
                 0.0),
                (0.0, 0.0, 9.8 + 0.005 * wobble.gauss(0, 1)), (20.0, 5.0, 40.0))

    reader = _Reader(vibration, settings)
    ys = [reader.read()[0] for _ in range(200)]
    out["alias"] = math.sqrt(2) * _std(ys[50:]) / amplitude
    slope = 1.0  # rad/s per s

    def ramp(t_s):
        return (slope * t_s + 1e-4 * wobble.gauss(0, 1), 0.0,
                0.0), (0.0, 0.0, 9.8 + 0.005 * wobble.gauss(0, 1)), \
            (20.0, 5.0, 40.0)

    reader = _Reader(ramp, settings)
    lags = []
    for _ in range(60):
        g = reader.read()[0]
        lags.append(reader.clock.now_us() / 1e6 - g / slope)
    out["delay_ms"] = sum(lags[20:]) / len(lags[20:]) * 1e3
    return out


def closed_loop(settings):
    """RMS wheel voltage of `sbmb sim --imu emulated` (6 s) with these driver settings; None: the model."""
    import sbmb.sim.scenario as scenario
    from sbmb.params import load_params
    from sbmb.sim.emulated_imu import use_emulated_imu

    if settings is None:
        return scenario.simulate(load_params(), scenario.Scenario(duration_s=6.0)).metrics
    original = scenario.use_emulated_imu
    scenario.use_emulated_imu = lambda board: use_emulated_imu(board, **settings)
    try:
        return scenario.simulate(load_params(), scenario.Scenario(duration_s=6.0, imu="emulated")).metrics
    finally:
        scenario.use_emulated_imu = original


def add_arguments(parser):
    parser.add_argument("--reads", type=int, default=20000, help="reads to time (default 20000)")
    parser.add_argument("--no-filters", action="store_true", help="only the cost table")
    parser.add_argument("--json", action="store_true", help="the figures as JSON on stdout (the tables go to "
                        "stderr)")


def run(args):
    return tables_or_json(args, _run, args)


def _run(args):
    """Prints the tables; returns their figures."""
    emulated_us, driver_us, bits = measure_cpython(args.reads)
    peer = measure_peer(args.reads) or ("not installed: pip install 'sbmb[bench]'",) * 2
    mp_us = measure_micropython(max(1, args.reads // 4))
    rows = [("ours, CPython, driver + emulated chip", emulated_us),
            ("peer micropython-mpu9250, CPython, same chip", peer[0]),
            ("ours, CPython, driver alone (recorded bytes)", driver_us),
            ("peer, CPython, driver alone (recorded bytes)", peer[1]),
            ("ours, MicroPython unix (512 kB heap) + chip",
             mp_us if mp_us is not None else "no micropython binary"),
            ("I2C wire, ours at 400 kHz (%d bits)" % bits, wire_time_us(bits, 400e3)),
            ("I2C wire, peer at 400 kHz (4 transfers, %d bits)" % (PEER_BYTES * 9),
             wire_time_us(PEER_BYTES * 9, 400e3)),
            ("I2C wire, ours at 100 kHz (the Pi's default)", wire_time_us(bits, 100e3)),
            ("loop budget at 100 Hz", LOOP_BUDGET_US)]
    print("MPU-9250 read every 10 ms (defaults: FIFO at 200 Hz, mean of 2), scale pair + one table register, "
          "AK8963; %d reads" % args.reads)
    print("%-50s %10s %10s" % ("", "us/read", "/ ours"))
    for name, us in rows:
        if isinstance(us, str):
            print("%-50s %s" % (name, us))
        else:
            print("%-50s %10.2f %10.2f" % (name, us, us / emulated_us))
    figures = {"reads": args.reads, "cost": [
        {"name": name, "us": None if isinstance(us, str) else us, "note": us if isinstance(us, str) else None,
         "ratio": None if isinstance(us, str) else us / emulated_us} for name, us in rows]}
    if getattr(args, "no_filters", False):
        return figures
    print()
    print("DLPF and FIFO, read every 10 ms (emulated chip, datasheet noise densities; closed loop: sbmb sim "
          "--imu emulated, 6 s)")
    model = closed_loop(None)["rms_voltage_v"]
    print("%-52s %9s %9s %8s %8s %6s %8s %9s"
          % ("", "gyro", "accel", "95 Hz", "delay", "bytes", "wire us", "RMS V"))
    print("%-52s %9s %9s %8s %8s %6s %8s %9s" % ("", "deg/s rms", "mg rms", "alias", "ms", "/read", "400 kHz",
                                                 "/ model"))
    figures["model_rms_voltage_v"] = model
    figures["filters"] = []
    for label, settings in CONFIGS:
        f = measure_filter(settings)
        loop = closed_loop(settings if settings is not None else BEFORE_IN_THE_LOOP)
        held = loop["stop_reason"].startswith("duration")
        stopped = None if held else loop["stop_reason"].split(":")[0]
        ratio = loop["rms_voltage_v"] / model
        print("%-52s %9.4f %9.2f %8.3f %8.2f %6d %8.0f %9.3f %s" % (
            label, f["noise_gyro_dps"], f["noise_accel_mg"], f["alias"], f["delay_ms"], f["bytes"],
            wire_time_us(f["bytes"] * 9, 400e3), ratio, "" if held else "(%s)" % stopped))
        figures["filters"].append(dict(f, label=label, settings=settings, wire_us_400khz=wire_time_us(
            f["bytes"] * 9, 400e3), rms_voltage_v=loop["rms_voltage_v"], rms_voltage_vs_model=ratio,
            stopped=stopped, closed_loop="%.3f" % ratio if held else "the bike falls (%s)" % stopped))
    print("%-52s %69.3f" % ("sbmb sim's sensor model", 1.0))
    return figures
