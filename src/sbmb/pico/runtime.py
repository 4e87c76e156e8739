"""What a Pico's main.py runs: the balancing loop of `sbmb run`, built from the bundle's files
(MicroPython; the same supervisor, estimator, controller, RC parser and loop as on the Pi).

Files (written by `sbmb pico bundle`): run.json (controller, filter, duration_s or None: run until
reset), bike.json (sbmb.pico.config), board.json (the pico board file), gains.json, and calibration.json
when the bundle has one. Arming is the RC app's gesture, as on the Pi; only `sbmb pico sim`'s bundle carries
`test_stand_arm_s`, a scripted arm request under the simulated test stand's policy (sbmb.core.arming), which
only the emulated Pico honours (`emulated()`); a real Pico refuses such a bundle.

It prints one line per event on the USB serial (what `sbmb pico console` shows), each `@sbmb ` and a
JSON object: "start" (heap free after start, firmware), "status" every `status_s` (state, lean, the
step's time), "end" with the step statistics (the Pico's own ticks_us per period: mean, p99, max; the
parts when `profile` is on), and "error" before the motors go off for good. Time is kept in integer
microseconds (ticks_us, wrap-safe); the step's durations and allocations are stored in preallocated
arrays, so measuring them allocates nothing.
"""

import gc
import json
import sys
import time
from array import array

from sbmb.pico.config import Config
from sbmb.pico.heap import HeapPlan

RING = 1000  # periods kept for the statistics of a run without an end
# The emulated Pico of `sbmb pico sim` holds this in WATCHDOG SCRATCH0/1 from power-on
# (firmware/pico/harness.js);
# a real Pico powers up with them zero. Only there may a bundle's scripted test stand arm.
SCRATCH0 = 0x4005800C
EMULATED_MARK = (0x53424D42, 0x53494D21)
STALL_REQUEST = SCRATCH0 + 8  # SCRATCH2: STALL_MARK from the emulated Pico's harness, SCRATCH3: how long [ms]
STALL_MARK = 0x5354414C  # "STAL"
PARTS = ("imu", "estimator", "supervisor", "controller", "pwm", "ride")
# The array type that holds this platform's floats exactly: "f" on the Pico (single precision), else "d".
FLOAT_CODE = "d" if 1.0 + 2.0 ** -30 != 1.0 else "f"
# Modules only the start uses (the files' loaders and checks, the factories): dropped from sys.modules
# once the loop is built, so that the code nothing running refers to leaves the heap, which then has
# that much more room and less for each collection to scan. None of them is imported again by the loop.
STARTUP_ONLY = ("sbmb.control.gains", "sbmb.checks", "sbmb.hal.board_sections", "sbmb.hal.pico_sections",
                "sbmb.control.controllers", "sbmb.fusion.sources", "sbmb.assembly",
                "sbmb.control.whipple", "sbmb.control.plant_constants", "sbmb.calibration.apply")


def report(kind, values):
    """One `@sbmb {...}` line, the JSON streamed to the console: no whole-line string, whose one
    contiguous block a heap fragmented by the loop's floats may not have."""
    values["event"] = kind
    sys.stdout.write("@sbmb ")
    json.dump(values, sys.stdout)
    sys.stdout.write("\n")


class StallGate:
    """machine.WDT on the emulated Pico only: after a feed, a stall the harness asks for in WATCHDOG
    SCRATCH2/3 (STALL_MARK, then its length in ms) holds the loop that long without feeding, as a hung
    step would (sbmb pico faults' "loop stall"). A real Pico never builds one (test_stand bundles are
    refused there)."""

    def __init__(self, wdt, machine):
        if not emulated():
            from sbmb.errors import ConfigError

            raise ConfigError("a stall can only be asked for on the emulated Pico")
        self.wdt = wdt
        self.mem32 = machine.mem32

    def feed(self):
        self.wdt.feed()
        mem32 = self.mem32
        if mem32[STALL_REQUEST] == STALL_MARK:
            ms = mem32[STALL_REQUEST + 4]
            mem32[STALL_REQUEST] = 0
            report("stall", {"ms": ms})
            time.sleep_ms(ms)


def forget(names):
    """Drops these modules from sys.modules and from their packages' attributes; returns how many were
    loaded. What still refers to one (a class, a function in use) keeps it alive."""
    dropped = 0
    for name in names:
        if name in sys.modules:
            del sys.modules[name]
            dropped += 1
            parent, leaf = name.rsplit(".", 1)
            package = sys.modules.get(parent)
            if package is not None and leaf in dir(package):
                delattr(package, leaf)
    return dropped


def read_json(path):
    with open(path) as f:
        return json.load(f)


def emulated():
    """True on the emulated Pico of `sbmb pico sim` (its test stand's mark in the watchdog's scratch)."""
    import machine

    return (machine.mem32[SCRATCH0], machine.mem32[SCRATCH0 + 4]) == EMULATED_MARK


def firmware():
    impl = sys.implementation
    return "%s %s" % (getattr(impl, "_machine", sys.platform), ".".join(str(v) for v in impl.version[:3]))


class StepRecord:
    """Each period's step time [us] and the time of the collection in the period's slack [us], in arrays of
    `size` (a ring when the run has no end); with `profile`, each part's time too."""

    def __init__(self, size, profile):
        self.size = size
        self.step_us = array("i", bytes(4 * size))
        self.gc_us = array("i", bytes(4 * size))
        self.parts = [array("i", bytes(4 * size)) for _ in PARTS] if profile else None
        self.n = 0

    def put(self, took_us):
        self.step_us[self.n % self.size] = took_us

    def put_gc(self, took_us):
        """The slack's collection of this period; the period is complete."""
        self.gc_us[self.n % self.size] = took_us
        self.n += 1

    def begin(self):
        """A new period: its parts' slots start from 0 (a ring reuses them)."""
        if self.parts is not None:
            i = self.n % self.size
            for part in self.parts:
                part[i] = 0

    def summary(self):
        k = min(self.n, self.size)
        out = {"steps": self.n, "step_us": _stats(self.step_us, k), "gc_us": _stats(self.gc_us, k)}
        if self.parts is not None:
            parts = {}
            for j in range(len(PARTS)):
                parts[PARTS[j]] = _stats(self.parts[j], k)
            out["parts_us"] = parts
        return out


def _stats(values, k):
    """Mean, p99 (nearest rank) and max of values[:k] without a sorted copy: after the loop the heap is
    fragmented by its floats and may hold no block that large."""
    if not k:
        return None
    total = 0
    for i in range(k):
        total += values[i]
    above = k - 1 - min(k - 1, (99 * k) // 100)  # values ranked above the p99's
    p99 = _kth_largest(values, k, above)
    return {"mean": total / k, "p99": p99, "max": _kth_largest(values, k, 0)}


def _kth_largest(values, k, rank):
    """The value with `rank` values above it in values[:k] (0: the max), by `rank + 1` passes."""
    bound, taken = None, 0  # values above `bound` already counted
    while True:
        best, count = None, 0
        for i in range(k):
            v = values[i]
            if (bound is None or v < bound) and (best is None or v > best):
                best, count = v, 1
            elif v == best:
                count += 1
        taken += count
        if taken > rank:
            return best
        bound = best


def _probe(record, index, obj, name):
    """obj.name wrapped so that its time adds to part `index` of this period (the probe's own cost is
    in the step's time); an instance attribute, so the class and every other instance are untouched."""
    ticks_us, ticks_diff = time.ticks_us, time.ticks_diff
    fn = getattr(obj, name)
    part = record.parts[index]
    size = record.size

    def probe(*args):
        t = ticks_us()
        try:
            return fn(*args)
        finally:
            part[record.n % size] += ticks_diff(ticks_us(), t)

    setattr(obj, name, probe)


def profile_parts(record, board, estimator, controller, supervisor, ride):
    """Probes on the step's parts (PARTS): the IMU read over I2C, the estimator update, the
    supervisor's loop interface (sbmb.core.supervisor.LOOP_INTERFACE, its methods), the controller's
    step and observe_applied, the PWM writes of the wheel, and the ride (RC poll, drive, servo)."""
    from sbmb.core.supervisor import LOOP_INTERFACE

    _probe(record, 0, board.imu, "read")
    _probe(record, 1, estimator, "update")
    for name in LOOP_INTERFACE:
        if callable(getattr(supervisor, name)):
            _probe(record, 2, supervisor, name)
    _probe(record, 3, controller, "step")
    _probe(record, 3, controller, "observe_applied")
    _probe(record, 4, board.wheel_motor, "set_pwm")
    _probe(record, 4, board.wheel_motor, "stop")
    if ride is not None:
        for name in ("before", "after", "check_speed"):
            _probe(record, 5, ride, name)


def main(root=""):
    opened = []  # the board, once open: closed on every way out
    try:  # a file refused or a part that does not start is one "error" line too: the motors never ran
        run = read_json(root + "run.json")
        params = Config(read_json(root + "bike.json"))
        # The records' arrays first, before the imports: the modules' code and their loading's garbage
        # leave the heap in pieces that may hold no block of a few hundred bytes.
        duration_s = run.get("duration_s")
        steps = (None if duration_s is None
                 else int(round((params.loop.calibration_s + duration_s) * params.loop.rate_hz)))
        record = StepRecord(steps if steps is not None else RING, run.get("profile", False))
        _balance(run, params, _load(root, run, params, opened), opened[0], record, steps)
    except BaseException as exc:
        if opened:
            opened[0].close()
        report("error", {"error": "%s: %s" % (type(exc).__name__, exc)})
        raise
    opened[0].close()


def _load(root, run, params, opened):
    """The checked gains (their tables compact) and calibration, in a dict the loop's builder empties,
    so that no frame keeps the files' data once the loop is built: only what the loop uses stays on the
    heap. The board is opened last, into `opened`."""
    from sbmb.control.gains import check_gains, load_gains
    from sbmb.hal.pico_board import open_pico_board

    gains = load_gains(root + "gains.json")
    check_gains(gains, params, root + "gains.json")
    calibration = None
    if run.get("calibration"):
        from sbmb.calibration.apply import load_calibration

        calibration = load_calibration(root + run["calibration"])
    board_config = read_json(root + "board.json")
    board_config["_path"] = root + "board.json"
    opened.append(open_pico_board(board_config))
    return {"gains": compact(gains), "calibration": calibration}


def compact(value):
    """value with each list of floats in it an array(FLOAT_CODE) (in place in its dict or list): the same
    numbers, in one block instead of one boxed float each, which every collection would mark."""
    if isinstance(value, dict):
        for key in value:
            value[key] = compact(value[key])
    elif isinstance(value, list) and value:
        if all(type(v) is float for v in value):
            return array(FLOAT_CODE, value)
        for i in range(len(value)):
            value[i] = compact(value[i])
    return value


def _balance(run, params, loaded, board, record, steps):
    import machine

    from sbmb.assembly import assemble
    from sbmb.control.controllers import make_controller
    from sbmb.control.ride import RideControl
    from sbmb.core.arming import ARM, RIDER, SIM_TEST_STAND, Request
    from sbmb.errors import ConfigError
    from sbmb.fusion.sources import make_bike_estimator

    gains, calibration = loaded.pop("gains"), loaded.pop("calibration")
    estimator = make_bike_estimator(run["filter"], params)
    controller = make_controller(run["controller"], params, gains)
    v_max, pwm_max = params.actuator.supply_voltage_v, params.actuator.pwm_max
    rides = board.commands is not None or board.drive_motor is not None or board.steer_servo is not None
    ride = RideControl(board, params, v_max, pwm_max) if rides else None
    # machine.WDT stands for the output watchdog (no threads here)
    test_stand = run.get("test_stand_arm_s") is not None
    if test_stand:
        if not emulated():
            raise ConfigError("run.json: test_stand_arm_s is for the emulated Pico of sbmb pico sim only; "
                              "make this board's bundle with sbmb pico bundle")
        board.simulated = True  # its motors are the simulated bike's: the scripted test stand may arm it
    runner = assemble(params, board, controller, estimator, gains, calibration=calibration, ride=ride,
                      watchdog=False, arming=SIM_TEST_STAND if test_stand else RIDER)
    balance, supervisor, period_us = runner.balance, runner.supervisor, runner.period_us
    answers = []  # the scripted arm's answer, printed after the step (a console line is not the step's work)
    if test_stand:
        runner.request(Request(ARM, "test stand", at_s=run["test_stand_arm_s"],
                               on_answer=lambda req: answers.append(req.answer)))
    if record.parts is not None:
        profile_parts(record, board, estimator, controller, supervisor, ride)
    status_every = int(round(run.get("status_s", 1.0) * 1e6 / period_us))
    ticks_us, ticks_diff, mem_alloc = time.ticks_us, time.ticks_diff, gc.mem_alloc
    del assemble, make_controller, make_bike_estimator, gains, calibration  # what the loop uses stays
    gc.collect()
    kept = gc.mem_free()
    forgotten = forget(STARTUP_ONLY)
    t_gc = ticks_us()
    gc.collect()  # once before the loop, timed: what each collection of the slack costs at least
    gc_us = ticks_diff(ticks_us(), t_gc)
    wdt = machine.WDT(timeout=board.watchdog) if board.watchdog is not None else None
    if test_stand and wdt is not None:
        wdt = StallGate(wdt, machine)
    t_walk = ticks_us()
    used = mem_alloc()
    walk_us = ticks_diff(ticks_us(), t_walk)
    heap_bytes = gc.mem_free() + used
    report("start",
           {"heap_free_bytes": heap_bytes - used, "heap_alloc_bytes": used, "firmware": firmware(),
            "startup_modules_dropped": forgotten, "startup_modules_freed_bytes": gc.mem_free() - kept,
            "gc_us": gc_us, "mem_alloc_us": walk_us,
            "controller": run["controller"], "filter": run["filter"], "period_us": period_us})

    events, stats = supervisor.events, runner.stats
    collect = gc.collect
    heap = HeapPlan(heap_bytes, heap_bytes - gc.mem_free(), period_us, gc_us, walk_us)

    def step(t_us):
        begun = ticks_us()
        if wdt is not None:
            wdt.feed()
        n = record.n
        record.begin()
        t0 = ticks_us()
        going = runner.step(t_us)
        took = ticks_diff(ticks_us(), t0)
        if answers:
            report("arm", {"answer": answers.pop()})
        if status_every and n % status_every == 0:
            _status(balance, supervisor, took, n, heap_bytes - heap.used)  # free at the last measurement
        if events:  # read by this period's row only: kept, up to 100 messages would hold ~15 kB of heap
            del events[:]
        # The heap measured and the garbage collected here, in the period's slack (sbmb.pico.heap): the
        # heap never fills inside a step, so no collection runs there.
        record.put(took)
        late = stats.last_lateness_us  # the period began this long after its deadline
        if heap.measure(n, late + ticks_diff(ticks_us(), begun)):
            heap.sampled(n, mem_alloc())
        took = 0
        if heap.collect(n, late + ticks_diff(ticks_us(), begun)):
            t1 = ticks_us()
            collect()
            took = ticks_diff(ticks_us(), t1)
            heap.collected(n, took)
        record.put_gc(took)
        return going

    if test_stand:
        step = _fault_lines(step, supervisor)
    runner.loop.run(step, steps)
    runner.finish("duration reached")
    summary = record.summary()
    summary.update(heap.summary())
    summary.update({"state": supervisor.state, "fault": supervisor.fault, "fault_code": supervisor.fault_code,
                    "reason": supervisor.reason, "overruns": runner.stats.overruns,
                    "heap_free_bytes": gc.mem_free(),
                    "heap_free_min_bytes": heap_bytes - heap.used_max,
                    "firmware": firmware()})
    report("end", summary)


def _fault_lines(step, supervisor):
    """The step, printing a "fault" line when the supervisor latches a fault and a "failsafe" line when its
    failsafes change, at their period (what sbmb pico faults reads on the emulated test stand)."""
    seen = {"fault": "", "failsafes": 0}

    def stepped(t_us):
        going = step(t_us)
        code = supervisor.fault_code
        if code and code != seen["fault"]:
            seen["fault"] = code
            report("fault", {"fault_code": code, "fault": supervisor.fault})
        failsafes = supervisor.failsafes
        if len(failsafes) != seen["failsafes"]:
            seen["failsafes"] = len(failsafes)
            report("failsafe", {"failsafes": sorted(failsafes)})
        return going

    return stepped


def _status(balance, supervisor, took_us, n, heap_free):
    report("status", {"step": n, "state": supervisor.state, "lean_deg": balance.lean_rad * 57.29578,
                      "pwm": balance.pwm, "step_us": took_us, "fault_code": supervisor.fault_code,
                      "heap_free_bytes": heap_free})
