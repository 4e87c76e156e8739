"""The bring-up sequence: its steps in order, the state they share, and the run through them.

Each step checks one thing and returns a `Result` (sbmb.bringup.result): what it found, whether it
passed, the fix for the board file ({section: {key: value}}) and whether later steps must wait. A fix
is applied at once: the board file's text gets it (sbmb.tomledit: comments kept; written to --out
atomically after every fix), the board is opened again with it, and the next steps run on the fixed
bike. A step that fails without a fix it can make, and that later steps depend on, ends the run; a
later run resumes with `start` (--from STEP) and skips what passed before.
"""

import os
import shutil
import tempfile
import threading

from sbmb.bringup import actuator_checks, arm_check, imu_checks, link_checks
from sbmb.bringup.result import Result, StepFailed
from sbmb.core.clock import MonotonicClock
from sbmb.tomledit import format_value, set_values, write_values

# (name, what it checks, check(context) -> Result), in the order a first power-up needs them
STEPS = (
    ("bus", "the I2C bus and chips: WHO_AM_I of the MPU-9250 and the AK8963, the address (AD0)",
     lambda ctx: ctx.probe_bus(ctx)),
    ("mounting", "the IMU's mounting from three held poses -> [imu] alignment", imu_checks.check_mounting),
    ("gyro_sign", "the gyro's roll and pitch against the accelerometer's", imu_checks.check_gyro_sign),
    ("wheel_motor",
     "a short low pulse of the reaction wheel: the frame's reaction on the gyro -> [wheel_motor] "
     "reverse", actuator_checks.check_wheel_motor),
    ("drive_motor", "the drive motor's direction, the rear wheel lifted -> [drive_motor] reverse",
     actuator_checks.check_drive_motor),
    ("servo_direction", "the servo's direction -> [steer_servo] reverse",
     actuator_checks.check_servo_direction),
    ("servo_centre", "the servo angle that holds the front wheel straight -> [steer_servo] centre_deg",
     actuator_checks.check_servo_centre),
    ("servo_travel", "the steering's free travel -> [steer_servo] min_deg, max_deg",
     actuator_checks.check_servo_travel),
    ("rc_link", "a character from the phone's RC app over the Bluetooth link", link_checks.check_rc_link),
    ("calibration", "gyro, accelerometer and magnetometer calibration (sbmb calibrate)",
     link_checks.check_calibration),
    ("first_arm", "a first arm on the stand with a reduced PWM limit and a short run",
     arm_check.check_first_arm),
    ("identify", "the bike's model and gains from its own experiments (sbmb identify)",
     link_checks.check_identify),
)
STEP_NAMES = tuple(name for name, _, _ in STEPS)
IDLE_S = 0.02


class Attended:
    """The person as the steps see them, with the open board kept alive while they act: a board with
    `idle()` (the bridge: its Nano stops the outputs after 0.2 s without a frame) gets it called every
    IDLE_S, by a thread on real hardware, by a simulated person between the moments of its own time."""

    def __init__(self, ctx, person):
        self._ctx = ctx
        self._person = person

    def __getattr__(self, name):
        return getattr(self._person, name)

    def say(self, text):
        self._person.say(text)

    def do(self, action, text):
        return self._attended(self._person.do, action, text)

    def ask(self, question, text, choices):
        return self._attended(self._person.ask, question, text, choices)

    def consent(self, text):
        return self._attended(self._person.consent, text)

    def _attended(self, call, *args):
        board = self._ctx._board
        idle = getattr(board, "idle", None)
        if idle is None:
            return call(*args)
        if not isinstance(board.clock, MonotonicClock):
            self._person.idle = idle
            try:
                return call(*args)
            finally:
                self._person.idle = None
        done = threading.Event()
        thread = threading.Thread(target=_keep_alive, args=(idle, done), daemon=True)
        thread.start()
        try:
            return call(*args)
        finally:
            done.set()
            thread.join()


def _keep_alive(idle, done):
    while not done.wait(IDLE_S):
        idle()


class Bringup:
    """What the steps share: the board file (`source_path`, its text and parsed config, the fixes so far),
    `open_board(config)`, `probe_bus(ctx)` and the `defaults` of its sections for this kind of board,
    the person at the bike, the bike's configuration (`params`, from `config_path` when given), the
    files the later steps write, and `say` for the report's lines. `board` opens on first use and after each
    fix; `close()` when done."""

    def __init__(self, source_path, text, config, open_board, probe_bus, person, params, out_path=None,
                 calibration_path="calibration.json", identified_path="identified.toml", config_path=None,
                 gains_path=None, yes=False, identify_args=(), has_magnetometer=None, defaults=None,
                 say=print):
        self.source_path = source_path
        self.text = text
        self.config = config
        self._open_board = open_board
        self.probe_bus = probe_bus
        self.person = Attended(self, person)
        self.params = params
        self.rate_hz = params.loop.rate_hz
        self.out_path = out_path
        self.calibration_path = calibration_path
        self.identified_path = identified_path
        self.config_args = ["--config", config_path] if config_path else []
        self.gains_path = gains_path
        self.yes = yes
        self.identify_args = tuple(identify_args)
        self._has_magnetometer = has_magnetometer
        self.defaults = defaults or {}
        self.say = say
        self.fixes = {}
        self._board = None
        self._work_dir = None

    @property
    def board(self):
        if self._board is None:
            self._board = self._open_board(self.config)
        return self._board

    def close_board(self):
        board, self._board = self._board, None
        if board is not None:
            board.close()

    def setting(self, section, key):
        """The board file's value, or the board's default for it."""
        value = self.config.get(section, {}).get(key)
        return self.defaults.get(section, {}).get(key) if value is None else value

    def section(self, section):
        """The board file's section over the board's defaults."""
        return dict(self.defaults.get(section, {}), **self.config.get(section, {}))

    def has_magnetometer(self):
        return self._has_magnetometer(self) if self._has_magnetometer is not None else True

    def apply(self, fix):
        """The fix into the config, the text and --out; the board reopens with it when next used."""
        self.close_board()
        for section, values in fix.items():
            self.config[section] = dict(self.config.get(section, {}), **values)
            self.fixes.setdefault(section, {}).update(values)
        if self.out_path:
            write_values(self.text, self.fixes, self.out_path)

    def board_file(self):
        """The board file with every fix so far, on disk: --out, or a file in a temporary folder."""
        if self.out_path:
            write_values(self.text, self.fixes, self.out_path)
            return self.out_path
        if self._work_dir is None:
            self._work_dir = tempfile.mkdtemp(prefix="sbmb-bringup-")
        path = os.path.join(self._work_dir, os.path.basename(self.source_path))
        write_values(self.text, self.fixes, path)
        return path

    def fixed_text(self):
        return set_values(self.text, self.fixes)

    def close(self):
        try:
            self.close_board()
        finally:
            if self._work_dir is not None:
                shutil.rmtree(self._work_dir, ignore_errors=True)
                self._work_dir = None


def _line(name, result):
    mark = "ok  " if result.passed else "FIX " if result.fix else "FAIL"
    text = "[%s] %s: %s" % (mark, name, result.finding)
    if result.fix:
        text += "\n       fix: " + "; ".join(
            "[%s] %s" % (s, ", ".join("%s = %s" % (k, format_value(x)) for k, x in sorted(v.items())))
            for s, v in sorted(result.fix.items()))
    return text


def run_steps(ctx, start=None, end=None):
    """Runs the steps from `start` to `end` (names; None: the first, the last); returns the report:
    {"passed", "steps": [{"name", "passed", "finding", "fix"}], "skipped" (before start), "not_run" (after
    a stop or after end), "fixes"}; "stopped_at" names the step that stopped the run."""
    names = list(STEP_NAMES)
    first = names.index(start) if start else 0
    last = names.index(end) if end else len(names) - 1
    steps, not_run, stopped = [], [], None
    for index, (name, title, check) in enumerate(STEPS):
        if index < first:
            continue
        if stopped is not None or index > last:
            not_run.append(name)
            continue
        ctx.say("-- %s: %s" % (name, title))
        try:
            result = check(ctx)
        except StepFailed as exc:
            result = Result(False, exc.finding, stop=exc.stop)
        steps.append(result.as_dict(name))
        ctx.say(_line(name, result))
        if result.fix:
            ctx.apply(result.fix)
        if result.stop:
            stopped = name
    passed = all(s["passed"] for s in steps) and stopped is None
    report = {"passed": passed, "steps": steps, "skipped": names[:first], "not_run": not_run,
              "fixes": ctx.fixes}
    if stopped is not None:
        report["stopped_at"] = stopped
    return report
