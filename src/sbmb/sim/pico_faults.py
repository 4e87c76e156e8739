"""The fault campaign on the emulated Pico (`sbmb pico faults`): the rows of sbmb.sim.fault_campaign that
make sense on a Pico, each run through `sbmb pico sim`'s coupling (sbmb.sim.pico_sim), motors off timed
at the emulated pins.

Each armed row: the bundle boots on the shipped firmware, the bike is held still through the
calibration and until the scripted test stand's arm is answered, then let go; `BALANCE_S` later the
fault is injected where it happens on this board: in the emulated MPU-9250 on I2C0 (off: every transfer
NACKed; stuck; garbage), in the loop (a stall the harness asks for through WATCHDOG SCRATCH2/3, honoured
by the emulated Pico alone, sbmb.pico.runtime.StallGate: machine.WDT must reset the chip), or on the
HC-05's UART (the RC app falls silent while riding). Motor off is read at the pins as
sbmb.sim.bridge_campaign reads the Nano's: the L293D channel is on while its enable duty is not 0 and
IN1 differs from IN2 (a pin in reset or an input reads low); the time is from the injection to the last
on -> off edge (0 when it was already off), in the RP2040's emulated time, at 1 ms resolution.

Rows refused before the loop starts (a chip answering the wrong WHO_AM_I, a gains file with NaN) are
not motors-off times: the motors were never on, and the row checks that, and the one "error" line.
Deadlines counted in periods by the campaign (the IMU rows, at its 10 ms period) scale with the run's
period; the watchdog's and the RC link's are in seconds.
"""

import json
import math
import os
import tempfile
import types

from sbmb.core.clock import VirtualClock
from sbmb.errors import UserError
from sbmb.hal.servo import Servo
from sbmb.pico.runtime import STALL_MARK
from sbmb.sim.fault_campaign import rc_app_keys

BALANCE_S = 0.5  # balancing after the release, before the injection
CAMPAIGN_PERIOD_S = 0.01  # the period the campaign's deadlines in periods were measured at
STALL_MS = 300  # the campaign's loop stall
ARM_LIMIT_S = 3.0  # emulated time after the start line for the arm's answer


class PicoFault:
    """One row. `kind`: "imu" (chip.inject(arg)), "stall", "rc", "who_am_i", "nan gains";
    `deadline_periods` / `deadline_s`: the deadline in the run's periods or in seconds;
    `observe_s`: how long after the injection the pins are watched."""

    def __init__(self, name, kind, expected, codes, deadline_periods=None, deadline_s=None, observe_s=1.0,
                 arg=None, armed=True):
        self.name = name
        self.kind = kind
        self.expected = expected
        self.codes = codes
        self.deadline_periods = deadline_periods
        self.deadline_s = deadline_s
        self.observe_s = observe_s
        self.arg = arg
        self.armed = armed

    def deadline(self, period_s):
        if self.deadline_periods is not None:
            return self.deadline_periods * period_s
        return self.deadline_s


FAULTS = (
    PicoFault("imu off", "imu", "motor off: sensor fault (the driver's retries, then 5 stale reads), or "
              "machine.WDT when the NACKed reads' retries outlast its 200 ms",
              ("imu_off", "imu_io", "imu_not_running", "watchdog reset"), deadline_periods=6, arg="off"),
    PicoFault("imu stuck", "imu", "motor off: the IMU repeats its samples", ("imu_stuck",),
              deadline_periods=35, arg="stuck"),
    PicoFault("imu garbage", "imu", "motor off: impossible values (or the fall the first garbage rate fakes)",
              ("imu_garbage", "imu_saturated", "imu_nonfinite", "fell"), deadline_periods=30, arg="garbage"),
    PicoFault("imu wrong who_am_i", "who_am_i", "refused at start: one error line, the motors never on",
              ("SensorFault",), armed=False),
    PicoFault("loop stall 0.3 s", "stall", "machine.WDT resets the chip 0.2 s into the stall: every pin an "
              "input, both L293D enables low", ("watchdog reset",), deadline_s=0.21, observe_s=0.5),
    PicoFault("rc link lost", "rc", "drive off, bars straight, keeps balancing (0.5 s link timeout, then the "
              "rider's ramp)", ("rc_link_lost",), observe_s=1.6),
    PicoFault("nan gains", "nan gains", "refused at load: one error line naming the gains file, the motors "
              "never on", ("ConfigError",), armed=False),
)
NOT_ON_PICO = {
    "imu wrong": "plausible but wrong values: the CPython campaign shows it (a fall within the capture "
                 "region); nothing board-specific to see here",
    "imu slow": "the Pico reads the chip's registers each period: as on the emulated board of sbmb faults",
    "imu delayed": "invisible to the driver (samples stamped at read time), shown by sbmb faults",
    "imu intermittent": "the driver's retries, shown by sbmb faults --board emulated",
    "non-finite gyro": "the MPU-9250's outputs are 16-bit integers: no non-finite value comes out of the "
                       "driver (imu garbage covers impossible values)",
    "non-finite gains": "gains reach the Pico only as a file: the nan gains row",
    "wheel at 95 % no-load": "the pico board has no wheel encoder input",
    "battery 4.5 V": "the pico board measures no battery voltage",
}


def fault_names():
    return [f.name for f in FAULTS]


class _Done(Exception):
    pass


class PicoFaultRun:
    """One row on one emulated Pico; `row()` its figures."""

    def __init__(self, fault, prepared, bundle_args, seed=0, firmware=None):
        self.fault = fault
        self.prepared = prepared  # sbmb.pico.rate.PicoRun: the configuration, gains and board file
        self.params = prepared.params
        self.bundle_args = bundle_args
        self.seed = seed
        self.firmware = firmware
        self.period_s = 1.0 / self.params.loop.rate_hz
        # watched past the deadline
        self.observe_s = max(fault.observe_s, (fault.deadline(self.period_s) or 0.0) + 0.3)
        self.t_inject_us = None
        self.injected = False
        self.desk_refusal = None
        self.arm_answer = None
        self.released = False
        self.last_byte_us = None
        self.drive_before = 0
        self.wheel_before = False

    def bundle(self, folder):
        """The bundle; for "nan gains" its gains file has NaN written after the desk's checks (as a file
        edited on the Pico would)."""
        from sbmb.hal.pico_board import read_sections
        from sbmb.pico.bundle import write_bundle

        rides = self.fault.kind == "rc"
        duration_s = BALANCE_S + self.observe_s + ARM_LIMIT_S
        write_bundle(folder, duration_s=duration_s, run_extra={"test_stand_arm_s": 0.0},
                     prepared=self.prepared, **self.bundle_args)
        path = os.path.join(folder, "board.json")
        with open(path) as f:
            self.pins = read_sections(dict(json.load(f), _path=path))  # as the Pico reads it
        if self.fault.kind == "nan gains":
            path = os.path.join(folder, "gains.json")
            with open(path) as f:
                gains = json.load(f)
            gains["lqr_fast_discrete"][0] = float("nan")
            with open(path, "w") as f:
                f.write(json.dumps(gains))  # NaN: what Python writes, which JSON does not allow
            self.desk_refusal = _desk_refusal(path, self.prepared, self.bundle_args)
        return rides

    def run(self):
        from sbmb.sim.pico_sim import PicoSim, standing_rc_keys

        with tempfile.TemporaryDirectory(prefix="sbmb-pico-faults-") as folder:
            rides = self.bundle(folder)
            keys = rc_app_keys(self.params, True) if rides else standing_rc_keys(ARM_LIMIT_S + 10.0)
            self.pico = pico = PicoSim(self.params, folder, self.firmware, lean_deg=0.0, seed=self.seed,
                                       pins=self.pins, rc_keys=keys)
            uart = pico.harness.uart

            def sent(n, data):
                uart(n, data)
                self.last_byte_us = pico.harness.t_us

            pico.harness.uart = sent
            if self.fault.kind == "who_am_i":
                pico.chip.who_am_i = 0x00
                pico.chip.brown_out()  # its registers at power-on, WHO_AM_I included
            try:
                pico.run(on_ms=self._on_ms)
            except _Done:
                pass
            finally:
                pico.close()
        return self.row()

    def _on_ms(self, pico, t_us):
        if pico.start_us is None:
            return
        if not self.released:
            arms = pico.events("arm")  # PicoSim holds the bike until the arm is answered
            if arms:
                self.arm_answer = arms[0]["answer"]
                self.released = True
                if self.arm_answer:
                    raise _Done()
                self.t_inject_us = t_us + int(BALANCE_S * 1e6)
            elif t_us - pico.start_us > ARM_LIMIT_S * 1e6:
                raise _Done()
            return
        if t_us < self.t_inject_us:
            self.wheel_before = self.wheel_before or (bool(pico.wheel_on) and pico.wheel_on[-1][1])
            return
        if not self.injected:
            self._inject(pico, t_us)
        if t_us - self.t_inject_us > self.observe_s * 1e6 or pico.harness.wdt_us is not None and \
                t_us - pico.harness.wdt_us > 0.05e6:
            raise _Done()

    def _inject(self, pico, t_us):
        self.injected = True
        self.t_inject_us = t_us
        self.drive_before = pico.drive_on[-1][1] if pico.drive_on else False
        kind = self.fault.kind
        if kind == "imu":
            pico.chip.inject(self.fault.arg)
        elif kind == "stall":
            pico.harness.scratch(3, STALL_MS)
            pico.harness.scratch(2, STALL_MARK)
        elif kind == "rc":
            pico.rc_silent_after_s = (t_us - pico.start_us) * 1e-6

    def row(self):
        f, pico = self.fault, self.pico
        faults = pico.events("fault")
        errors = [e["error"] for e in pico.events("error")]
        row = {"fault": f.name, "board": "pico (emulated)", "expected": f.expected,
               "period_ms": self.period_s * 1e3, "imu_sample_rate_hz": self.pins["imu"]["sample_rate_hz"],
               "deadline_s": f.deadline(self.period_s), "armed_before": False, "motor_off_s": None,
               "reaction": None, "detail": None}
        if not f.armed:
            row.update(self._refused_row(errors))
            return row
        row["arm_answer"] = self.arm_answer
        if not self.injected:  # never armed and balancing: nothing to inject into
            row["detail"] = "not injected: %s" % (
                "the arm was refused: %s" % self.arm_answer if self.arm_answer else
                "the Pico stopped: %s" % "; ".join(errors) if errors else
                "no answer to the arm request within %.0f s of the start" % ARM_LIMIT_S)
            row["error"] = errors
            row["passed"] = False
            return row
        before = [e for t, e in pico.harness.events if e.get("event") == "fault" and t < self.t_inject_us]
        if before:  # a fault latched before the injection: this row measured nothing
            row["fault_before_injection"] = "%s: %s" % (before[0]["fault_code"], before[0]["fault"])
        row["armed_before"] = self.arm_answer == "" and self.wheel_before and not before
        if f.kind == "stall":
            stalls = [t for t, e in pico.harness.events if e.get("event") == "stall"]
            if stalls:  # the stall starts at the feed that takes the request
                self.t_inject_us = stalls[0]
            row["stalled"] = bool(stalls)
        # the reaction: the first fault the Pico reported after the injection, or the watchdog's reset
        # when that came first
        after = [(t, e) for t, e in pico.harness.events
                 if e.get("event") == "fault" and t >= self.t_inject_us]
        wdt_us = pico.harness.wdt_us
        if before:
            row["reaction"] = before[0]["fault_code"]
            row["detail"] = "before the injection: " + before[0]["fault"]
        elif after and (wdt_us is None or after[0][0] <= wdt_us):
            row["reaction"], row["detail"] = after[0][1]["fault_code"], after[0][1]["fault"]
        elif wdt_us is not None and wdt_us >= self.t_inject_us:
            row["reaction"] = "watchdog reset"
            row["detail"] = "machine.WDT reset the chip %.3f s after the %s" % (
                (wdt_us - self.t_inject_us) * 1e-6, "stall began" if f.kind == "stall" else "injection")
        if f.kind == "rc":
            return self._rc_row(row, faults)
        off_us = pico.off_since_us(pico.wheel_on, int(self.t_inject_us))
        ended = [t for t, e in pico.harness.events if e.get("event") == "end"]
        if off_us is not None and ended and ended[0] < off_us:  # off because the run ended: not a reaction
            row["detail"] = "the run ended before the motor went off"
            off_us = None
        row["motor_off_s"] = (off_us - self.t_inject_us) * 1e-6 if off_us is not None else None
        row["error"] = errors
        row["passed"] = bool(row["armed_before"] and row["motor_off_s"] is not None
                             and row["motor_off_s"] <= row["deadline_s"] and row["reaction"] in f.codes)
        return row

    def _refused_row(self, errors):
        pico = self.pico
        reaction = errors[0].split(":", 1)[0] if errors else None
        desk = {} if self.desk_refusal is None else {"desk_refusal": self.desk_refusal}
        return dict(desk, reaction=reaction, detail=errors[0] if errors else None, error_lines=len(errors),
                    motors_never_on=not any(on for _t, on in pico.wheel_on + pico.drive_on),
                    passed=bool(len(errors) == 1 and reaction in self.fault.codes and self.desk_refusal != ""
                                and not any(on for _t, on in pico.wheel_on + pico.drive_on)
                                and not pico.events("start")))

    def _rc_row(self, row, faults):
        pico, params = self.pico, self.params
        failsafes = [e for t, e in pico.harness.events if e.get("event") == "failsafe"]
        link_s = pico.pins["bluetooth"]["link_timeout_s"]
        ramp_s = params.ride.top_speed_m_s * 0.3 / params.ride.accel_m_s2  # the app's "3": 30 %
        row["deadline_s"] = link_s + ramp_s + max(0.05, 2 * self.period_s)
        if failsafes and "fault_before_injection" not in row:
            row["reaction"] = ", ".join(failsafes[-1]["failsafes"]) or row["reaction"]
        row["drive_before"] = bool(self.drive_before)
        off_us = (pico.off_since_us(pico.drive_on, int(self.last_byte_us))
                  if self.last_byte_us and self.drive_before else None)
        row["drive_off_s"] = (off_us - self.last_byte_us) * 1e-6 if off_us is not None else None
        servo = pico.pins["steer_servo"]
        centre_us = Servo(types.SimpleNamespace(value=0.0), VirtualClock(), servo["min_deg"],
                          servo["max_deg"], servo["centre_deg"]).pulse_us()
        row["servo_us"] = pico.servo_us
        row["bars_straight"] = pico.servo_us is not None and abs(pico.servo_us - centre_us) < 1.0
        row["balancing"] = (not faults and pico.harness.wdt_us is None
                            and abs(pico.sim.plant.x[0]) < math.radians(5.0))
        row["passed"] = bool(row["armed_before"] and row["drive_before"] and row["drive_off_s"] is not None
                             and row["drive_off_s"] <= row["deadline_s"] and row["bars_straight"]
                             and row["balancing"] and "rc_link_lost" in (row["reaction"] or ""))
        return row


def _desk_refusal(gains_path, prepared, bundle_args):
    """What `sbmb pico bundle --gains FILE` says of that gains file ("" when it takes it)."""
    from sbmb.pico.bundle import write_bundle
    from sbmb.pico.rate import prepare

    with tempfile.TemporaryDirectory(prefix="sbmb-pico-faults-") as folder:
        try:
            write_bundle(folder, prepared=prepare(gains=gains_path, board=prepared.board["_path"],
                                                  rate_hz=prepared.rate_hz, params=prepared.params),
                         **bundle_args)
        except UserError as exc:
            return str(exc).replace(gains_path, "gains.json")
    return ""


def campaign(prepared, names=None, seed=0, firmware=None, bundle_args=None):
    """The rows (`names`: only these, in campaign order) of the bundle's run `prepared`
    (sbmb.pico.rate.prepare)."""
    return [PicoFaultRun(f, prepared, dict(bundle_args or {}), seed, firmware).run()
            for f in FAULTS if names is None or f.name in names]


def format_table(rows):
    def s(v, fmt):
        return "-" if v is None else fmt % v

    head = ("fault", "reaction", "deadline", "motor off", "armed", "result")
    lines = ["%-20s %-16s %8s %10s %6s %s" % head]
    for r in rows:
        off = r["motor_off_s"] if r.get("motor_off_s") is not None else r.get("drive_off_s")
        off_s = s(off, "%.3f s") + ("*" if r.get("drive_off_s") is not None else "")
        if not r["armed_before"] and r.get("motors_never_on"):
            off_s = "never on"
        lines.append("%-20s %-16s %8s %10s %6s %s" % (r["fault"], (r["reaction"] or "-")[:16],
                                                      s(r["deadline_s"], "%.2f s"), off_s,
                                                      "yes" if r["armed_before"] else "no",
                                                      "pass" if r["passed"] else "FAIL"))
    return "\n".join(lines)
