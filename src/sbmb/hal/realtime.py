"""The loop's thread at real-time priority on Linux (the Pi): `loop_at_realtime(priority, above=())`.

The calling thread (the loop's) moves to SCHED_FIFO `priority`; `above` (the output watchdog) one
step higher, so a loop spinning in a fault cannot starve it. The risk is priority inversion through
the GIL: a thread holding it keeps the loop waiting until it gives it up, which it can only do while
it runs. Left at normal priority, the live server's threads would wait behind every busy process
while holding it (measured: the loop's p99 lateness 50 ms under load). So every other thread of the
process goes to SCHED_FIFO BACKGROUND_PRIORITY, below the loop and above all normal work (threads they
start inherit it), and the interpreter's switch interval is shortened to SWITCH_INTERVAL_S: a thread
holding the GIL runs at once and hands it over within that.
"""

import os
import sys
import threading

from sbmb.errors import UserError

SWITCH_INTERVAL_S = 0.0005  # CPython's default 5 ms would be half a loop period of GIL wait
PRIORITY_RANGE = (2, 98)  # SCHED_FIFO's 1..99: BACKGROUND_PRIORITY below, a step above, 99 the kernel's
BACKGROUND_PRIORITY = 1


def check_priority(priority):
    low, high = PRIORITY_RANGE
    if not low <= priority <= high:
        raise UserError("real-time priority %d: expected %d to %d (SCHED_FIFO)" % (priority, low, high))


def loop_at_realtime(priority, above=()):
    """Puts the calling thread at SCHED_FIFO `priority`, each thread of `above` at priority + 1 and the
    process's other threads at BACKGROUND_PRIORITY; returns a function that puts everything back.
    UserError in one line when the system refuses."""
    check_priority(priority)
    if not hasattr(os, "sched_setscheduler"):
        raise UserError("real-time priority: this system has no SCHED_FIFO (Linux only)")
    changed = []
    me = threading.get_native_id()
    raised = set(t.native_id for t in above)
    try:
        _set(me, os.SCHED_FIFO, priority, changed)
        for tid in raised:
            _set(tid, os.SCHED_FIFO, priority + 1, changed)
        for tid in _process_threads():
            if tid != me and tid not in raised:
                _set(tid, os.SCHED_FIFO, BACKGROUND_PRIORITY, changed)
    except PermissionError:
        _restore(changed)
        raise UserError("real-time priority %d: not permitted (run as root, or give the service "
                        "LimitRTPRIO=%d, as tools/systemd/sbmb.service does)"
                        % (priority, priority + 1)) from None
    interval = sys.getswitchinterval()
    sys.setswitchinterval(SWITCH_INTERVAL_S)

    def restore():
        sys.setswitchinterval(interval)
        _restore(changed)

    return restore


def _process_threads():
    try:
        return [int(name) for name in os.listdir("/proc/self/task")]
    except OSError:  # no /proc: only the threads named
        return []


def _set(tid, policy, priority, changed):
    try:
        before = (os.sched_getscheduler(tid), os.sched_getparam(tid).sched_priority)
        os.sched_setscheduler(tid, policy, os.sched_param(priority))
    except ProcessLookupError:  # a thread that ended meanwhile
        return
    changed.append((tid, before))


def _restore(changed):
    for tid, (policy, priority) in reversed(changed):
        try:
            os.sched_setscheduler(tid, policy, os.sched_param(priority))
        except (ProcessLookupError, PermissionError):  # the thread ended, or a lowered limit
            pass
