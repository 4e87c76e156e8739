"""The bridge firmware in simavr, driven from Python (development and tests; never on the bike).

`build_firmware(build_dir)` runs the firmware Makefile (Debian AVR toolchain + libsimavr) and returns
the paths and the size report; it needs a source checkout (firmware/arduino beside src/), and says so
in one line when the sources are not there. `Harness` starts the simulator
(firmware/arduino/simavr_harness), holds it until asked, and parses its replies and events (docs in
sbmb_simavr.c). `HarnessClock` is the board clock for lockstep runs: sleeping steps the simulated AVR
(and listeners such as a plant) instead of waiting, so simulated time is the only time.
`PlantCoupling` joins a simulated bike to the firmware for hardware-in-the-loop runs.
"""

import os
import re
import subprocess

from sbmb.errors import UserError
from sbmb.hal.imu_frames import MAG_UT_PER_LSB_16BIT, accel_m_s2_per_count, asa_factor, gyro_rad_s_per_count

FIRMWARE_DIR = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", "..", "..", "firmware",
                                            "arduino"))
HARNESS_ASA = (176, 177, 165)  # the emulated AK8963's fuse ROM (sbmb_simavr.c)
SERVO_US_AT_0, SERVO_SPAN_US = 544.0, 1856.0  # the firmware's servo pulse (outputs.cpp)


def firmware_dir():
    """firmware/arduino of the source checkout this package runs from; UserError when it is not there."""
    if not os.path.isfile(os.path.join(FIRMWARE_DIR, "Makefile")):
        raise UserError("the firmware sources are not at %s: building and simulating the Nano needs a source "
                        "checkout of sbmb (git clone, then pip install -e .)" % FIRMWARE_DIR)
    return FIRMWARE_DIR


def build_firmware(build_dir, jobs=2, defines=""):
    """Builds both sketches and the harness into build_dir; returns {"bridge", "rc", "harness", "size",
    "sizes"} ("sizes": {elf name: (flash bytes, static RAM bytes)}). `defines`: extra -D flags."""
    proc = subprocess.run(["make", "-s", "-j%d" % jobs, "-C", firmware_dir(), "BUILD=%s" % build_dir,
                           "DEFINES=%s" % defines, "all", "size"], capture_output=True, text=True)
    if proc.returncode != 0:
        raise RuntimeError("firmware build failed:\n%s\n%s" % (proc.stdout[-4000:], proc.stderr[-4000:]))
    return {"bridge": os.path.join(build_dir, "sbmb_bridge.elf"),
            "rc": os.path.join(build_dir, "rc_standalone.elf"),
            "harness": os.path.join(build_dir, "sbmb_simavr"), "size": proc.stdout,
            "sizes": firmware_sizes(proc.stdout)}


def firmware_sizes(report):
    """{elf name: (flash, static RAM)} from the Makefile's size lines (each ELF once, however often
    listed)."""
    sizes = {}
    for name, flash, ram in re.findall(r"(\S+\.elf): flash (\d+) / \d+ B .*static RAM (\d+) / \d+ B", report):
        sizes[name] = (int(flash), int(ram))
    return sizes


class Harness:
    """One simulated Nano. `events` collects (kind, args..., t_us) tuples as they arrive."""

    def __init__(self, harness_path, elf_path, link=None, stderr=None):
        argv = [harness_path, elf_path] + (["--link", link] if link else [])
        self.proc = subprocess.Popen(argv, stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                                     stderr=stderr if stderr is not None else subprocess.DEVNULL,
                                     text=True, bufsize=1)
        self.events = []
        self.t_us = 0.0
        self.out_total = 0  # bytes the harness has written to the pty
        first = self.proc.stdout.readline().split()
        if not first or first[0] != "pty":
            raise RuntimeError("harness did not start: %r" % first)
        self.port = first[1]

    def command(self, line):
        """Sends one command and returns its reply line (events before it go to `events`)."""
        self.proc.stdin.write(line + "\n")
        self.proc.stdin.flush()
        while True:
            reply = self.proc.stdout.readline()
            if not reply:
                raise RuntimeError("harness exited (after %r)" % line)
            words = reply.split()
            kind = words[0]
            if kind in ("at", "ok", "state", "pty", "error", "crash"):
                if kind == "error":
                    raise RuntimeError("harness: %s" % reply.strip())
                if kind == "crash":
                    raise RuntimeError("firmware crashed in simavr: %s" % reply.strip())
                if kind == "at":
                    self.t_us = float(words[1])
                    self.out_total = int(words[2])
                return words
            self.events.append(_parse_event(words))

    def step(self, us):
        self.command("step %.4f" % us)
        return self.t_us

    def sync(self, written):
        """Waits until the harness has read `written` bytes in all from the pty (before a step)."""
        self.command("sync %d" % written)

    def run_until(self, t_us):
        if t_us > self.t_us:
            self.step(t_us - self.t_us)

    def state(self):
        words = self.command("state")
        self.t_us = float(words[1])
        out = {}
        for item in words[2:]:
            key, value = item.split("=")
            out[key] = float(value) if "." in value else int(value)
        return out

    def set_imu(self, acc, temp, gyr):
        """Chip-frame counts of the accelerometer (3), temperature and gyroscope (3)."""
        self.command("imu %d %d %d %d %d %d %d" % (tuple(acc) + (temp,) + tuple(gyr)))

    def set_mag(self, mag, st2=0x10):
        self.command("mag %d %d %d %d" % (tuple(mag) + (st2,)))

    def chip(self, present):
        self.command("chip %s" % ("on" if present else "off"))

    def chip_flaky(self, probability, seed=1):
        """The MPU-9250 NACKs each transfer with `probability` (an intermittent contact); chip(True) ends
        it."""
        self.command("chip flaky %.6f %d" % (probability, seed))

    def brown_out(self):
        """The emulated MPU-9250 restarts at its power-on values (+-2 g, bypass off) and NACKs for 10 ms."""
        self.command("brownout")

    def set_register(self, reg, value):
        self.command("reg %d %d" % (reg, value))

    def rc(self, data):
        self.command("rc %s" % bytes(data).hex())

    def rc_stream(self, pattern):
        """Sends `pattern` to the HC-05 pin over and over, back to back; None stops it."""
        self.command("rcloop %s" % (bytes(pattern).hex() if pattern else "off"))

    def unplug(self):
        self.command("unplug")

    def plug(self):
        self.port = self.command("plug")[1]
        self.out_total = 0
        return self.port

    def take_events(self, kind=None):
        events, self.events = self.events, []
        return [e for e in events if kind is None or e[0] == kind]

    def close(self):
        if self.proc.poll() is None:
            try:
                self.proc.stdin.write("quit\n")
                self.proc.stdin.flush()
                self.proc.wait(timeout=5)
            except (OSError, subprocess.TimeoutExpired):
                self.proc.kill()
                self.proc.wait()


def _parse_event(words):
    out = [words[0]]
    for w in words[1:]:
        try:
            out.append(float(w) if "." in w else int(w))
        except ValueError:
            out.append(w)
    return tuple(out)


class PortSession:
    """A pyserial port on the harness's pty, kept in lockstep: bytes written reach the AVR before the
    next step (`sync`), and `frames()` waits for every byte the AVR wrote so far (the kernel may hold
    them for a moment; this waits for data, never for time)."""

    def __init__(self, harness, baud=115200, io_timeout_s=5.0):
        import serial

        self.harness = harness
        self.port = serial.Serial(harness.port, baud, timeout=0)
        self.io_timeout_s = io_timeout_s
        self.written = 0
        self.received = 0
        self.decoder = None

    def write(self, data):
        self.port.write(data)
        self.written += len(data)

    def step(self, us):
        self.harness.sync(self.written)
        return self.harness.step(us)

    def run_until(self, t_us):
        self.harness.sync(self.written)
        self.harness.run_until(t_us)

    def read_all(self):
        import time

        data = bytearray()
        deadline = time.monotonic() + self.io_timeout_s
        while self.received < self.harness.out_total and time.monotonic() < deadline:
            chunk = self.port.read(max(1, self.port.in_waiting))
            if chunk:
                data.extend(chunk)
                self.received += len(chunk)
            else:
                time.sleep(0.0005)
        if self.received < self.harness.out_total:
            raise RuntimeError("harness wrote %d bytes, only %d arrived"
                               % (self.harness.out_total, self.received))
        return bytes(data)

    def close(self):
        self.port.close()


class HarnessClock:
    """Simulated time of a Harness [us]; `sleep_until_us` runs listeners (t0, t1) then the AVR to t1.

    `written`, when set, returns the bytes the board has written to the pty since it opened it; the
    harness waits for them before each step, so a command reaches the AVR at the simulated time it was
    sent however busy the host is."""

    def __init__(self, harness, max_step_us=None, written=None):
        self.harness = harness
        self.max_step_us = max_step_us
        self.written = written
        self._listeners = []

    def add_listener(self, advance):
        self._listeners.append(advance)

    def now_us(self):
        return int(self.harness.t_us)

    def advance_us(self, us):
        """The caller is busy for `us` (a stall): the AVR and the listeners run meanwhile."""
        self.sleep_until_us(self.harness.t_us + us)

    def sleep_until_us(self, t_us):
        while self.harness.t_us < t_us:
            t0 = self.harness.t_us
            t1 = t_us if self.max_step_us is None else min(t_us, t0 + self.max_step_us)
            for advance in self._listeners:
                advance(t0, t1)
            if self.written is not None:
                self.harness.sync(self.written())
            self.harness.step(t1 - t0)


def _counts(values, per_unit):
    return tuple(max(-32768, min(32767, int(round(v * per_unit)))) for v in values)


class PlantCoupling:
    """Joins a SimBoard's plant and sensor model to the harness, one lockstep interval at a time.

    Before each interval: the wheel PWM and direction pins the firmware drives go to the plant's motor
    (the drive's to the simulated drive motor, the servo's pulse to its horn), the plant's IMU motion (through
    the MPU-9250 error model, chip axes) becomes the emulated chip's registers at the full scale the firmware
    configures (the bridge board checks it at the handshake); then the plant advances over the interval.
    `imu_fault(acc, gyr, t_us)`, when set, turns the chip counts into what the faulty chip shows (None: its
    registers keep their values)."""

    def __init__(self, harness, sim, accel_range_g, gyro_range_dps):
        self.harness = harness
        self.sim = sim
        self.pwm_seen = []
        self.imu_fault = None
        self._acc_per_m_s2 = 1.0 / accel_m_s2_per_count(accel_range_g)
        self._gyr_per_rad_s = 1.0 / gyro_rad_s_per_count(gyro_range_dps)

    def advance(self, t0_us, t1_us):
        s = self.harness.state()
        direction = 1 if s["in1"] and not s["in2"] else -1 if s["in2"] and not s["in1"] else 0
        pwm = direction * s["wheel"]
        self.sim.wheel_motor.set_pwm(pwm)
        self.pwm_seen.append(pwm)
        drive = 1 if s["in3"] and not s["in4"] else -1 if s["in4"] and not s["in3"] else 0
        self.sim.drive_motor.set_pwm(drive * s["drive"])
        # pulses on D9: the horn goes where the width says (544 us at 0, 2400 us at 180 deg)
        if s["servo"] > 0:
            self.sim.steer_servo.horn_deg = (s["servo"] - SERVO_US_AT_0) * 180.0 / SERVO_SPAN_US
        gyr, acc, mag_ak = self.sim.imu_model.chip_values(*self.sim.true_imu_motion())
        counts = (_counts(acc, self._acc_per_m_s2), _counts(gyr, self._gyr_per_rad_s))
        if self.imu_fault is not None:
            counts = self.imu_fault(counts[0], counts[1], t0_us)
        if counts is not None:
            self.harness.set_imu(counts[0], 0, counts[1])
        self.harness.set_mag(tuple(_counts((m,), 1.0 / (MAG_UT_PER_LSB_16BIT * asa_factor(a)))[0]
                                   for m, a in zip(mag_ak, HARNESS_ASA)))
        self.sim.clock.sleep_until_us(int(t1_us))


def coupled_bike(harness, params, lean_deg=3.0, seed=1, wiring=None, hold_until_s=100.0):
    """(sim, coupling, clock): a SimBoard (wired as `wiring` says, sbmb.sim.wiring) coupled to the firmware
    in 1 ms lockstep on the harness's clock; open the bridge board on harness.port with that clock."""
    from sbmb.hal.bridge.board import SECTIONS
    from sbmb.sim.board import SimBoard

    sim = SimBoard(params, seed=seed, lean_deg=lean_deg, hold_until_s=hold_until_s, wiring=wiring)
    coupling = PlantCoupling(harness, sim, SECTIONS["imu"]["accel_range_g"],
                             SECTIONS["imu"]["gyro_range_dps"])
    clock = HarnessClock(harness, max_step_us=1000)
    clock.add_listener(coupling.advance)
    return sim, coupling, clock


def bike_through_firmware(harness, params, lean_deg=3.0, seed=1):
    """Hardware in the loop: a SimBoard coupled to the firmware in 1 ms lockstep and the bridge board
    opened on the harness's pty (the bike held still until the gyro calibration ends). Returns
    (sim, board, coupling); close the board when done."""
    from sbmb.boards import load_board_config
    from sbmb.hal.bridge.board import open_bridge_board

    sim, coupling, clock = coupled_bike(harness, params, lean_deg, seed)
    board = open_bridge_board(load_board_config("bridge"), port=harness.port, clock=clock,
                              alignment=("+x", "+y", "+z"))  # the error model's chip axes are the body's
    # a reopened port counts afresh
    clock.written = lambda: board.link.tx_bytes if board.link.connected else 0
    board.simulated = True  # its Nano is simavr's and its bike the plant: a simulated test stand may arm it
    sim.hold_until_s = clock.now_us() * 1e-6 + params.loop.calibration_s
    return sim, board, coupling
