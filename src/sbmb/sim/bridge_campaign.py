"""The fault campaign through the bridge (`sbmb faults --board bridge`): the real Nano firmware in
simavr (sbmb.sim.simavr_harness), the Pi's bridge board on its pty, the simulated bike coupled in 1 ms
lockstep, the supervisor on the Pi as in `sbmb run --board bridge`.

The rows and their checks are sbmb.sim.fault_campaign's (`run_fault`), with what the bridge changes:
the time to motor off is read at the Nano's pins (the harness's pwm and in1/in2 events: the wheel's
L293D channel is on while its enable duty is not 0 and IN1 differs from IN2), and the faults go where
they happen on this board: IMU faults in the harness's emulated MPU-9250 registers (or its bus:
off, intermittent NACKs, a brown-out), link faults on the pty (unplugged, every Pi frame's CRC
broken, garbage bytes between the Pi's frames, bit flips in the Nano's), a stall in the Pi's loop. Rows that
need a part the bridge board does not have are listed in NOT_ON_BRIDGE with the reason.
"""

import copy
import os
import random
import shutil
import tempfile

from sbmb.hal.bridge import protocol as P
from sbmb.sim import fault_campaign as fc

FLIP_EVERY = 97  # bytes per bit flip on the Nano -> Pi line: about one IMU frame in 3 (31 bytes each)

# Faults of fault_campaign that cannot be made through the bridge, and why.
NOT_ON_BRIDGE = {
    "wheel at 95 % no-load": "the bridge board has no wheel encoder input (the Nano reports none), and the "
                             "estimate-based check is the supervisor's alone: shown on the sim board",
    "battery 4.5 V": "the Nano measures no battery voltage (no ADC channel in the protocol): the battery_low "
                     "failsafe cannot see the pack on this board",
}

# What differs through the bridge, per fault of fault_campaign (expected, deadline_s, codes, latches).
ON_BRIDGE = {
    "imu off": {"codes": ("imu_link", "imu_nano"), "deadline_s": 0.07,
                "expected": "motor off: no IMU frame for imu_timeout_s (50 ms; the Nano gives up after 10 "
                            "failed reads and disarms itself)"},
    "imu delayed": {"deadline_s": 1.0, "expected": "motor off when the delay makes it fall: the Nano stamps "
                                                  "samples at read time, so the delay itself is invisible"},
    "imu garbage": {"codes": ("imu_garbage", "imu_saturated", "fell"),
                    "expected": "motor off: impossible values (the first garbage rate fakes a fall at once)"},
    "imu intermittent": {"codes": ("imu_link", "imu_slow", "imu_nano"), "deadline_s": 0.55,
                         "expected": "motor off: 30 % of transfers NACKed fail ~2/3 of the Nano's reads (it "
                         "does not retry a transfer): too few fresh samples, or none for 50 ms"},
    "imu brown-out": {"expected": "the Nano restores its register table and the AK8963; keeps balancing"},
    "loop stall 0.3 s": {"codes": ("loop_stall", "imu_nano"),
                         "expected": "the Nano's link watchdog: motor off 0.2 s after the last frame"},
}


def _unplug(rig):
    rig.harness.unplug()


def _plug(rig):
    rig.harness.plug()


def _break_crc(rig):
    rig.link_fault = "crc"


def _garbage_bytes(rig):
    rig.link_fault = "garbage"


def _flip_nano_bits(rig):
    rig.link_fault = "flips"


def _link_clean(rig):
    rig.link_fault = None


def _nano_took_the_rest(rig):
    """The garbage went out, and the Nano still took the Pi's frames (it stayed armed: watchdog fed)."""
    return {"garbage_bytes_sent": rig.garbage_sent, "nano_stayed_armed": int(rig.board.link.error_codes.get(
        P.ERR_LINK_TIMEOUT, 0) == 0)}


def _pi_dropped_frames(rig):
    link = rig.board.link
    return {"bits_flipped": rig.flipped, "pi_frames_dropped": link.decoder.bad_crc + link.decoder.bad_length}


# Faults of this board alone.
BRIDGE_ONLY = (
    fc.Fault("bridge link lost", "the Nano's 200 ms link watchdog cuts the motor (the pty is gone)", 0.2,
             ("imu_link", "imu_nano"), _unplug, _plug, boards=("bridge",)),
    fc.Fault("pi frames bad crc", "the Nano takes none of them: its link watchdog cuts the motor", 0.2,
             ("imu_nano",), _break_crc, _link_clean, boards=("bridge",)),
    fc.Fault("garbage between frames",
             "the Nano's parser skips the bytes and resynchronises; keeps balancing",
             None, (), _garbage_bytes, _link_clean, latches=False, boards=("bridge",),
             evidence=_nano_took_the_rest),
    fc.Fault("nano frames bit flips",
             "the Pi drops the frames that fail their CRC (1 byte in %d flipped) and "
             "resynchronises; keeps balancing on the rest" % FLIP_EVERY, None, (), _flip_nano_bits,
             _link_clean, latches=False, boards=("bridge",), evidence=_pi_dropped_frames),
)


def bridge_faults():
    """The rows run through the bridge, in campaign order."""
    rows = []
    for fault in fc.FAULTS:
        if fault.name in NOT_ON_BRIDGE:
            continue
        row = copy.copy(fault)
        for key, value in ON_BRIDGE.get(fault.name, {}).items():
            setattr(row, key, value)
        row.boards = ("bridge",)
        row.emulated = {}
        rows.append(row)
    return rows + list(BRIDGE_ONLY)


class NanoPins:
    """The Nano's output pins as the harness reports them: for the wheel (enable duty, in1, in2), the
    drive (duty, in3, in4) and the servo pulse, the times the channel turned on and off."""

    CHANNELS = {"wheel": ("in1", "in2"), "drive": ("in3", "in4")}

    def __init__(self, harness):
        self.harness = harness
        self.duty = {"wheel": 0, "drive": 0}
        self.level = {"in1": 0, "in2": 0, "in3": 0, "in4": 0}
        self.servo_us = None
        self.changes = {"wheel": [], "drive": []}  # (t_us, on)

    def update(self):
        for event in self.harness.take_events():
            if event[0] == "pwm":
                self.duty[event[1]] = event[2]
            elif event[0] == "pin" and event[1] in self.level:
                self.level[event[1]] = event[2]
            elif event[0] == "servo":
                self.servo_us = event[1]
            else:
                continue
            for name in self.changes:
                on = self.signed(name) != 0
                history = self.changes[name]
                if not history or history[-1][1] != on:
                    history.append((event[-1], on))

    def signed(self, name):
        a, b = (self.level[p] for p in self.CHANNELS[name])
        return self.duty[name] * (1 if a and not b else -1 if b and not a else 0)

    def probe(self, name):
        return PinProbe(self, name)


class PinProbe:
    """One channel of NanoPins with fault_campaign.MotorProbe's questions."""

    def __init__(self, pins, name):
        self.pins = pins
        self.name = name

    @property
    def pwm(self):
        self.pins.update()
        return self.pins.signed(self.name)

    def off_since_us(self, after_us):
        """When the channel went off for good (the last on -> off edge; the injection time when it was
        already off then); None while it is on."""
        self.pins.update()
        history = self.pins.changes[self.name]
        if history and history[-1][1]:
            return None
        offs = [t for t, on in history if not on]
        return max(offs[-1], after_us) if offs else after_us


class CorruptingPort:
    """The Pi's pyserial port with a fault on the line: `rig.link_fault` "crc" flips the last CRC bit of
    every frame the Pi sends, "garbage" sends 6 random bytes before each, "flips" flips one bit in
    every FLIP_EVERY-th byte the Pi receives."""

    def __init__(self, port, rig):
        self.port = port
        self.rig = rig
        self.received = 0

    def read(self, n):
        data = self.port.read(n)
        if self.rig.link_fault != "flips" or not data:
            return data
        out = bytearray(data)
        for i in range(len(out)):
            self.received += 1
            if self.received % FLIP_EVERY == 0:
                out[i] ^= 0x10
                self.rig.flipped += 1
        return bytes(out)

    def __getattr__(self, name):
        return getattr(self.port, name)

    def write(self, data):
        fault = self.rig.link_fault
        if fault == "crc":
            data = bytes(data[:-1]) + bytes((data[-1] ^ 0x01,))
        elif fault == "garbage":
            data = bytes(self.rig.rng.randrange(256) for _ in range(6)) + bytes(data)
            self.rig.garbage_sent += 6
        return self.port.write(data)


class ChipFault:
    """The emulated MPU-9250's data registers under a fault (PlantCoupling.imu_fault), in chip counts."""

    def __init__(self, kind, gyro_counts_per_rad_s, rng):
        self.kind = kind
        self.k_gyr = gyro_counts_per_rad_s
        self.rng = rng
        self.history = []  # (t_us, acc, gyr)
        self.held = None
        self.held_us = None

    def __call__(self, acc, gyr, t_us):
        kind = self.kind
        self.history.append((t_us, acc, gyr))
        del self.history[:-200]
        if kind == "stuck":
            return None
        if kind == "garbage":
            r = self.rng.randrange
            return tuple(r(-32768, 32768) for _ in range(3)), tuple(r(-32768, 32768) for _ in range(3))
        # as the emulated chip's "wrong": gyro +0.2 rad/s on x, accelerometer at half scale
        if kind == "wrong":
            return (tuple(int(a / 2) for a in acc),
                    (max(-32768, min(32767, gyr[0] + int(round(0.2 * self.k_gyr)))),) + tuple(gyr[1:]))
        if kind == "slow":  # a new sample every 100 ms, the registers hold it in between
            if self.held_us is None or t_us - self.held_us >= 100000:
                self.held, self.held_us = (acc, gyr), t_us
            return self.held
        if kind == "delayed":  # the registers show what the bike did 100 ms ago
            old = [h for h in self.history if h[0] <= t_us - 100000]
            return (old[-1][1], old[-1][2]) if old else (self.history[0][1], self.history[0][2])
        return acc, gyr


class BridgeRig(fc.Rig):
    """fault_campaign.Rig with the bridge board: the firmware in simavr, the bike coupled to its pins."""

    def __init__(self, firmware, params, board_name, seed=0, rides=False, encoder=False):
        self.firmware = firmware
        fc.Rig.__init__(self, params, board_name, seed, rides, encoder)

    def _make_board(self, params, board_name, seed, rides, encoder):
        from sbmb.hal.imu_frames import gyro_rad_s_per_count
        from sbmb.sim.simavr_harness import Harness, bike_through_firmware

        self.rng = random.Random(seed)
        self.link_fault = None
        self.flipped = 0  # bits flipped on the Nano -> Pi line
        self.garbage_sent = 0  # garbage bytes the Pi sent between its frames
        self._tmp = tempfile.mkdtemp(prefix="sbmb-faults-")
        self.harness = Harness(self.firmware["harness"], self.firmware["bridge"],
                               link=os.path.join(self._tmp, "nano"))
        self.sim, self.board, self.coupling = bike_through_firmware(self.harness, params, lean_deg=0.0,
                                                                    seed=seed)
        link = self.board.link
        link.port = CorruptingPort(link.port, self)
        opener = link.opener
        link.opener = lambda name, baud: CorruptingPort(opener(name, baud), self)
        self.chip = self.harness  # brown_out()
        self._gyro_counts_per_rad_s = 1.0 / gyro_rad_s_per_count(self.board.imu.gyro_range_dps)
        self.imu_nan = False
        self.board.imu = fc.NanGate(self.board.imu, self)
        self.pins = NanoPins(self.harness)
        self.probe = self.pins.probe("wheel")
        self.drive_probe = self.pins.probe("drive")
        self.port = RcApp(self.harness, self.board.clock.now_us(), fc.rc_app_keys(params, rides))
        self.board.clock.add_listener(self.port.advance)

    def imu_fault(self, kind):
        self.harness.chip(kind != "off")
        self.coupling.imu_fault = None
        if kind == "intermittent":
            self.harness.chip_flaky(0.3, seed=self.rng.randrange(1, 1 << 30))
        elif kind not in ("ok", "off"):
            self.coupling.imu_fault = ChipFault(kind, self._gyro_counts_per_rad_s, self.rng)

    def servo_deg(self):
        """The steering angle the Nano's pulse gives (outputs.cpp: 544 us + 1856 us per 180 deg)."""
        self.pins.update()
        return (self.pins.servo_us - 544.0) * 180.0 / 1856.0

    def close(self):
        try:
            self.board.close()
        finally:
            self.harness.close()
            shutil.rmtree(self._tmp, ignore_errors=True)


class RcApp:
    """The RC app on the HC-05: `events` [(t_s from `start_us`, bytes)] sent to the Nano's D10 at their
    time, until `silent`."""

    silent = False

    def __init__(self, harness, start_us, events):
        self.harness = harness
        self.start_us = start_us
        self.events = list(events)

    def advance(self, t0_us, t1_us):
        while self.events and self.start_us + self.events[0][0] * 1e6 < t1_us:
            _t, data = self.events.pop(0)
            if not self.silent:
                self.harness.rc(data)


def campaign(params, names=None, seed=0, firmware=None):
    """The bridge rows (`names`: only these); `firmware`: build_firmware's paths (None: built here, in a
    temporary folder; needs a source checkout)."""
    from sbmb.sim.simavr_harness import build_firmware, firmware_dir

    firmware_dir()  # one line when the sources are not there
    faults = [f for f in bridge_faults() if names is None or f.name in names]
    build = None
    if firmware is None and faults:
        build = tempfile.mkdtemp(prefix="sbmb-firmware-")
        firmware = build_firmware(build)
    try:
        return [fc.run_fault(params, fault, "bridge", seed,
                             make_rig=lambda *a: BridgeRig(firmware, *a)) for fault in faults]
    finally:
        if build is not None:
            shutil.rmtree(build, ignore_errors=True)


def not_run(names=None):
    """[(fault, reason)] for the campaign's faults that the bridge cannot show."""
    return [(name, reason) for name, reason in NOT_ON_BRIDGE.items() if names is None or name in names]
