"""The loop's thread at SCHED_FIFO (sbmb.hal.realtime): the threads named above it one step higher, the
process's other threads below it, everything put back after, and a refusal is one line."""

import os
import subprocess
import sys
import threading

import pytest

from sbmb import cli
from sbmb.errors import UserError
from sbmb.hal import realtime

needs_rt = pytest.mark.skipif(not hasattr(os, "sched_setscheduler") or os.geteuid() != 0,
                              reason="SCHED_FIFO needs Linux and root (CI runs as root)")


def policy(tid):
    return os.sched_getscheduler(tid), os.sched_getparam(tid).sched_priority


def in_thread(fn):
    """fn() in a new thread (the test runner's own thread never changes policy); its result or error."""
    out = {}

    def target():
        try:
            out["value"] = fn()
        except BaseException as exc:  # handed to the test
            out["error"] = exc

    t = threading.Thread(target=target)
    t.start()
    t.join(10)
    if "error" in out:
        raise out["error"]
    return out["value"]


def idle_thread():
    stop = threading.Event()
    t = threading.Thread(target=stop.wait, daemon=True)
    t.start()
    return t, stop


@needs_rt
def test_the_loop_thread_above_the_others_below_and_all_is_put_back():
    bystander, stop_bystander = idle_thread()  # the live server's thread: below the loop, above normal work
    watchdog, stop_watchdog = idle_thread()
    interval = sys.getswitchinterval()

    def loop():
        me = threading.get_native_id()
        restore = realtime.loop_at_realtime(20, above=[watchdog])
        during = (policy(me), policy(watchdog.native_id), policy(bystander.native_id),
                  sys.getswitchinterval())
        restore()
        return during, (policy(me), policy(watchdog.native_id), policy(bystander.native_id),
                        sys.getswitchinterval())

    try:
        during, after = in_thread(loop)
    finally:
        stop_bystander.set()
        stop_watchdog.set()
    background = (os.SCHED_FIFO, realtime.BACKGROUND_PRIORITY)
    assert during[:3] == ((os.SCHED_FIFO, 20), (os.SCHED_FIFO, 21), background)
    assert during[3] == realtime.SWITCH_INTERVAL_S
    assert after == ((os.SCHED_OTHER, 0),) * 3 + (interval,)


def test_a_refusal_is_one_line_and_leaves_nothing_changed(monkeypatch):
    calls = []

    def refuse(tid, pol, param):
        calls.append((tid, pol, param.sched_priority))
        if pol == getattr(os, "SCHED_FIFO", 1):
            raise PermissionError(1, "Operation not permitted")

    monkeypatch.setattr(os, "sched_setscheduler", refuse, raising=False)
    monkeypatch.setattr(os, "sched_getscheduler", lambda tid: 0, raising=False)
    monkeypatch.setattr(os, "sched_getparam", lambda tid: os.sched_param(0), raising=False)
    interval = sys.getswitchinterval()
    with pytest.raises(UserError) as err:
        realtime.loop_at_realtime(50)
    assert ("not permitted" in str(err.value) and "LimitRTPRIO=51" in str(err.value)
            and "\n" not in str(err.value))
    assert sys.getswitchinterval() == interval


@pytest.mark.parametrize("priority", [1, 99, -3])
def test_a_priority_out_of_range_is_refused(priority):
    with pytest.raises(UserError, match="expected 2 to 98"):
        realtime.check_priority(priority)


@needs_rt
def test_sbmb_run_takes_the_priority_and_ends_at_normal_priority():
    """In its own process (sbmb run's signal handlers need the main thread): the loop ran at SCHED_FIFO
    10 and the thread is back at normal priority after."""
    script = ("import os, sbmb.cli, sbmb.hal.realtime as rt\n"
              "seen = []\n"
              "orig = rt.loop_at_realtime\n"
              "def spy(priority, above=()):\n"
              "    restore = orig(priority, above)\n"
              "    seen.append(os.sched_getscheduler(0))\n"
              "    return restore\n"
              "rt.loop_at_realtime = spy\n"
              "import sbmb.commands.run as run\n"
              "run.loop_at_realtime = spy\n"
              "code = sbmb.cli.main(['run', '--board', 'sim', '--duration', '0.3', '--realtime-priority', "
              "'10'])\nprint(code, seen, os.sched_getscheduler(0))\n")
    out = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=120)
    assert (out.stdout.split("\n")[-2] == "0 [%d] %d"
            % (os.SCHED_FIFO, os.SCHED_OTHER)), out.stdout + out.stderr


def test_sbmb_run_refuses_a_bad_priority_before_touching_the_board(capsys):
    assert cli.main(["run", "--board", "sim", "--duration", "0.3", "--realtime-priority", "120"]) == 2
    assert "expected 2 to 98" in capsys.readouterr().err
