"""Pico-in-the-loop (`sbmb pico sim`): a bundle booted on the emulated Pico (sbmb.sim.pico_harness),
coupled to the simulated bike in 1 ms lockstep with the RP2040's clock.

Each millisecond: the wheel's enable duty and IN1/IN2 levels the Pico drives (pico board pins) become
the signed PWM of the simulated L293D channel (an input pin reads low: the RP2040's pull-downs), the
servo's pulse width the steering angle; the plant advances over the millisecond; the emulated MPU-9250
on I2C0 samples the plant's motion through the sensor error model at its own 1 kHz (the same chip as
`sbmb sim --imu emulated`); the RC app's bytes go into UART0 at their time. The bike is held still by
hand until the Pico answers its arm request (armed or refused), as a rider holds it until it arms: the
Pico's calibration ends a period or two after the calibration's time, counted from its "start" line,
later when a period stretches. The default push is `sbmb sim`'s, after the release.
Figures: the true lean from the plant, the step's time and allocation as the Pico measured them.
"""

import math
import os
import shutil
import tempfile

from sbmb.hal.alignment import parse_alignment
from sbmb.boards import load_board_config
from sbmb.hal.pico_board import read_sections
from sbmb.sim.board import SimBoard
from sbmb.sim.emulated_mpu9250 import EmulatedMPU9250
from sbmb.sim.pico_harness import PicoHarness, default_firmware, make_image, pico_dir
from sbmb.sim.scenario import DEFAULT_PUSH_AT_S, DEFAULT_PUSH_N_M, SETTLE_BAND_DEG

STEP_US = 1000
PUSH_DURATION_S = 0.05
BOOT_LIMIT_S = 30.0  # emulated seconds for boot, imports and the IMU's start
CHIP_RATE_HZ = 1000.0
ARM_WAIT_US = 2000000  # after the calibration: a Pico that never answers its arm is let go then
RC_EVERY_S = 0.1  # the RC app resends its state this often


class HarnessTime:
    """The emulated RP2040's time [us] as the last harness message gave it (the chip's clock)."""

    def __init__(self):
        self.t_us = 0

    def now_us(self):
        return self.t_us

    def sleep_until_us(self, t_us):
        self.t_us = max(self.t_us, int(t_us))


class PicoSim:
    """One simulated bike with the Pico's bundle in the loop. `pins`: the pico board's sections (the
    wiring the coupling reads; default: boards/pico.toml's); `rc_keys`: [(t_s after the start line, bytes)]
    the RC app sends."""

    def __init__(self, params, bundle_dir, firmware=None, lean_deg=3.0, seed=0, pins=None, rc_keys=None):
        pico_dir()
        self.params = params
        self.pins = pins or read_sections(load_board_config("pico"))
        self.sim = SimBoard(params, seed=seed, lean_deg=lean_deg, hold_until_s=1e9)
        model = self.sim.imu_model
        model.set_rate_hz(CHIP_RATE_HZ)
        # the chip sits on the frame as the board file says (its alignment), which the Pico's driver undoes
        model.mounting = model.alignment = parse_alignment(self.pins["imu"]["alignment"])
        self.time = HarnessTime()
        self.chip = EmulatedMPU9250(self.time, lambda t_s: model.chip_values(*self.sim.true_imu_motion()))
        self._tmp = tempfile.mkdtemp(prefix="sbmb-pico-")
        image = os.path.join(self._tmp, "fs.img")
        self.image_files = make_image(bundle_dir, image)
        w, d, s = self.pins["wheel_motor"], self.pins["drive_motor"], self.pins["steer_servo"]
        self.watch = [w["enable_pin"], w["in1_pin"], w["in2_pin"]]
        if d is not None:
            self.watch += [d["enable_pin"], d["in1_pin"], d["in2_pin"]]
        if s is not None:
            self.watch.append(s["pin"])
        self.harness = PicoHarness(firmware or default_firmware(), image,
                                   {self.pins["i2c"]["bus"]: self.chip}, self.watch, on_time=self._at)
        self.rc_keys = list(rc_keys or [])
        self.rc_silent_after_s = None
        self.start_us = None  # when the Pico's loop started (its "start" line)
        self.release_us = None
        self.lean_trace = []  # (t_us, true lean [rad]) every millisecond
        self.wheel_on = []  # (t_us, on) changes of the wheel channel at the pins
        self.drive_on = []
        self.servo_us = None
        self.pwm = 0

    def _at(self, t_us):
        self.time.t_us = int(t_us)

    def events(self, kind):
        return [e for t, e in self.harness.events if e.get("event") == kind]

    def run(self, until_event="end", limit_s=None, push_at_s=None, push_n_m=0.0, on_ms=None):
        """Steps until the Pico prints `until_event` (or `limit_s` of emulated time after the start line);
        `on_ms(self, t_us)`: called every millisecond (fault injection)."""
        h = self.harness
        cal_us = int(self.params.loop.calibration_s * 1e6)
        while True:
            t0 = int(h.t_us)
            pins = h.step(STEP_US)
            t1 = int(h.t_us)
            self._apply(pins, t1)
            if self.start_us is None:
                starts = self.events("start")
                if starts:
                    self.start_us = [t for t, e in h.events if e.get("event") == "start"][0]
                elif t1 > BOOT_LIMIT_S * 1e6:
                    raise RuntimeError("the Pico printed no start line within %.0f s:\n%s"
                                       % (BOOT_LIMIT_S, "\n".join(h.console[-30:])))
            elif self.release_us is None and (self.events("arm")
                                              or t1 > self.start_us + cal_us + ARM_WAIT_US):
                self.release_us = t1
                self.sim.hold_until_s = t1 * 1e-6
                if push_n_m and push_at_s is not None:
                    self.sim.schedule_push(t1 * 1e-6 + push_at_s, push_n_m, PUSH_DURATION_S)
            self._rc(t0, t1)
            self.sim.clock.sleep_until_us(t1)
            self.lean_trace.append((t1, self.sim.plant.x[0]))
            if on_ms is not None:
                on_ms(self, t1)
            if self.events(until_event) or self.events("error"):
                return
            if limit_s is not None and self.start_us is not None and t1 - self.start_us > limit_s * 1e6:
                return

    def _apply(self, pins, t_us):
        wheel = self._signed(pins, self.pins["wheel_motor"])
        self._note(self.wheel_on, wheel != 0, t_us)
        self.pwm = wheel
        self.sim.wheel_driver.command(wheel, 0.0)
        d = self.pins["drive_motor"]
        if d is not None:
            drive = self._signed(pins, d)
            self._note(self.drive_on, drive != 0, t_us)
            self.sim.drive_driver.command(drive, 0.0)
        s = self.pins["steer_servo"]
        if s is not None:
            state = pins.get(s["pin"])
            self.servo_us = (state[1] * state[2] if state is not None and state[0] == "pwm"
                             and state[1] else None)

    def _signed(self, pins, cfg):
        enable = pins.get(cfg["enable_pin"])
        duty = enable[1] if enable is not None and enable[0] == "pwm" else 1.0 if enable == 1 else 0.0
        a, b = pins.get(cfg["in1_pin"]) == 1, pins.get(cfg["in2_pin"]) == 1
        direction = 1 if a and not b else -1 if b and not a else 0
        if cfg.get("reverse"):
            direction = -direction
        return direction * int(round(duty * self.params.actuator.pwm_max))

    @staticmethod
    def _note(history, on, t_us):
        if not history or history[-1][1] != on:
            history.append((t_us, on))

    def _rc(self, t0_us, t1_us):
        if self.start_us is None:
            return
        while self.rc_keys and self.start_us + self.rc_keys[0][0] * 1e6 < t1_us:
            t_s, data = self.rc_keys.pop(0)
            if self.rc_silent_after_s is None or t_s < self.rc_silent_after_s:
                self.harness.uart(self.pins["bluetooth"]["uart"], data)

    def off_since_us(self, history, after_us):
        """When the channel went off for good after `after_us` (None: it is on)."""
        if history and history[-1][1]:
            return None
        offs = [t for t, on in history if not on]
        return max(offs[-1], after_us) if offs else after_us

    def metrics(self):
        """`sbmb pico sim --json`'s keys (and more) from the run so far."""
        end = self.events("end")
        end = end[-1] if end else {}
        start = self.events("start")
        after = [(t, x) for t, x in self.lean_trace if self.release_us is not None and t >= self.release_us]
        fell = bool(end.get("fault")) or bool(self.events("error"))
        final_deg = math.degrees(after[-1][1]) if after else None
        statuses = [e["heap_free_bytes"] for e in self.events("status")]
        heap = [v for v in statuses + [e.get("heap_free_bytes") for e in start + [end]] if v is not None]
        return {
            "recovered": (not fell) and final_deg is not None and abs(final_deg) <= SETTLE_BAND_DEG,
            "max_abs_lean_deg": max(abs(math.degrees(x)) for t, x in after) if after else None,
            "final_lean_deg": final_deg,
            "simulated_s": (after[-1][0] - self.release_us) * 1e-6 if after else 0.0,
            "step_us": end.get("step_us"),
            "step_parts_us": end.get("parts_us"),
            "gc_us": end.get("gc_us"),
            "alloc_bytes_per_step": end.get("alloc_bytes_per_step"),
            "steps_with_gc": end.get("steps_with_gc"),
            "heap_free_after_start_bytes": start[0]["heap_free_bytes"] if start else None,
            "heap_free_min_bytes": end.get("heap_free_min_bytes", min(heap) if heap else None),
            "overruns": end.get("overruns"),
            "state": end.get("state"),
            "fault": end.get("fault"),
            "fault_code": end.get("fault_code"),
            "firmware": (start[0] if start else end).get("firmware"),
            "boot_s": self.start_us * 1e-6 if self.start_us is not None else None,
            "cycles": self.harness.cycles,
            "error": [e["error"] for e in self.events("error")],
            "traceback": [line for line in self.harness.console if line.startswith("  File ")][-6:],
        }

    def close(self):
        try:
            self.harness.close()
        finally:
            shutil.rmtree(self._tmp, ignore_errors=True)


def standing_rc_keys(duration_s):
    """The RC app standing: "S" every RC_EVERY_S (the link stays up, nothing moves)."""
    return [(k * RC_EVERY_S, b"S") for k in range(int(duration_s / RC_EVERY_S) + 1)]


DEFAULTS = {"push_at_s": DEFAULT_PUSH_AT_S, "push_n_m": DEFAULT_PUSH_N_M}
