"""Driving the simulated bike from the live page in a real headless Chromium: the keys the page sends
as the RC app's characters, the bike's answer seen by an independent WebSocket client on /ws."""

import json
import os
import re
import signal
import subprocess
import sys
import threading

import pytest

from chromium import headless_chromium, live_view_url, needs_chromium
from sbmb.params import load_params

pytestmark = needs_chromium

WAIT_S = 90.0  # generous: the machine may be loaded; every wait is on a condition
FALL_DEG = load_params().supervisor.fall_lean_deg


class Watcher:
    """An independent /ws client: every telemetry row, in a thread."""

    def __init__(self, url):
        base, token = re.match(r"http://([^/]+)/\?token=(\S+)", url).groups()
        self.rows = []
        self.changed = threading.Condition()
        self.stopping = threading.Event()
        self.thread = threading.Thread(target=self._read, args=(base, token), daemon=True)
        self.thread.start()

    def _read(self, base, token):
        from websockets.sync.client import connect

        with connect("ws://%s/ws?token=%s" % (base, token), origin="http://" + base) as ws:
            while not self.stopping.is_set():
                try:
                    row = json.loads(ws.recv(timeout=1.0))
                except TimeoutError:
                    continue
                with self.changed:
                    self.rows.append(row)
                    self.changed.notify_all()

    def wait(self, test, what, since=0):
        """The first row from index `since` on for which test(row) holds; fails after WAIT_S."""
        with self.changed:
            i = since
            ok = self.changed.wait_for(lambda: any(test(r) for r in self.rows[i:]), WAIT_S)
            assert ok, "%s: not seen within %.0f s; last row %s" % (what, WAIT_S, self.rows[-1:] and
                                                                   {k: self.rows[-1].get(k) for k in KEYS})
            return next(j for j in range(i, len(self.rows)) if test(self.rows[j]))

    def close(self):
        self.stopping.set()
        self.thread.join(10.0)


KEYS = ("t_s", "state", "true_speed_m_s", "true_steer_deg", "heading_deg", "true_lean_deg", "failsafe")


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    """`sbmb run --board sim --live 127.0.0.1:0`: the page's URL; SIGTERM at the end."""
    tmp = tmp_path_factory.mktemp("drive")
    sbmb = os.path.join(os.path.dirname(sys.executable), "sbmb")
    proc = subprocess.Popen([sbmb, "run", "--board", "sim", "--live", "127.0.0.1:0", "--duration", "600",
                             "--tunables", "none", "--log", str(tmp / "run.csv")],
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    output = []
    url = live_view_url(proc, output)
    yield url
    proc.send_signal(signal.SIGTERM)
    rest = proc.communicate(timeout=30)[0]
    assert proc.returncode == 0, "".join(output) + rest


@pytest.fixture(scope="module")
def browser():
    with headless_chromium() as driver:
        yield driver


def open_page(driver, url):
    from selenium.webdriver.support.ui import WebDriverWait

    driver.get(url)
    WebDriverWait(driver, WAIT_S, poll_frequency=0.05).until(
        lambda d: d.execute_script("return window.sbmbLive.info !== null && window.sbmbLive.latest !== null "
                                   "&& window.sbmbLive.drive.enabled"))


def keys(driver, down=(), up=()):
    from selenium.webdriver.common.action_chains import ActionChains

    chain = ActionChains(driver)
    for key in down:
        chain.key_down(key)
    for key in up:
        chain.key_up(key)
    chain.perform()


def runs(sent):
    """The page's character strings with repeats collapsed: [(chars, count)]."""
    out = []
    for chars in sent:
        if out and out[-1][0] == chars:
            out[-1][1] += 1
        else:
            out.append([chars, 1])
    return [tuple(r) for r in out]


def test_holding_up_then_up_left_drives_forward_into_a_left_turn_and_letting_go_stops(run, browser):
    from selenium.webdriver.common.keys import Keys

    watcher = Watcher(run)
    try:
        open_page(browser, run)
        start = watcher.wait(lambda r: r["state"] == "armed" and r["t_s"] > 1.0,
                             "the test stand armed the bike")
        keys(browser, down=[Keys.ARROW_UP])
        fast = watcher.wait(lambda r: r["true_speed_m_s"] > 0.8, "driving forward at > 0.8 m/s", start)
        straight = watcher.rows[fast]
        assert abs(straight["true_steer_deg"]) < 2.0
        keys(browser, down=[Keys.ARROW_LEFT])
        heading0 = straight["heading_deg"]
        turning = watcher.wait(lambda r: r["true_steer_deg"] < -5.0 and r["heading_deg"] < heading0 - 45.0,
                               "a left turn: steer < -5 deg and the heading 45 deg to the left", fast)
        turn = watcher.rows[turning]
        keys(browser, up=[Keys.ARROW_UP, Keys.ARROW_LEFT])
        stopped = watcher.wait(lambda r: abs(r["true_speed_m_s"]) < 0.02 and abs(r["true_steer_deg"]) < 0.5,
                               "stopped with the bars straight", turning)
        rows = watcher.rows[start:stopped + 1]
        sent = browser.execute_script("return window.sbmbLive.drive.sent")
    finally:
        watcher.close()
    assert {r["state"] for r in rows} == {"armed"}
    max_lean = max(abs(r["true_lean_deg"]) for r in rows)
    assert max_lean < FALL_DEG - 5.0
    assert turn["true_speed_m_s"] > 0.5 and turn["true_lean_deg"] < -1.0  # leaning into the left turn
    # the RC app's characters: F held, G held up to the full turn then F, let go: S with R back to straight
    chars = [c for c, _ in runs(sent)]
    assert chars[:chars.index("G")] in (["F"], ["S", "F"])
    assert chars[chars.index("G") + 1] == "F"
    assert "SR" in chars and chars[-1] == "S"
    figures = {"top_speed_m_s": max(r["true_speed_m_s"] for r in rows),
               "steer_in_turn_deg": turn["true_steer_deg"],
               "heading_change_deg": turn["heading_deg"] - heading0, "max_abs_lean_deg": max_lean,
               "stopped_speed_m_s": watcher.rows[stopped]["true_speed_m_s"], "rows": len(rows),
               "page_chars": runs(sent)}
    print("DRIVE FIGURES", json.dumps(figures))


class Recorder:
    """Every event the board's RC parser gives, in order (a spy on RcProtocol.feed and check_link)."""

    def __init__(self, protocol):
        self.events = []
        self.lock = threading.Lock()
        for name in ("feed", "check_link"):
            original = getattr(protocol, name)
            setattr(protocol, name, self._spy(original))

    def _spy(self, original):
        def spied(*args):
            events = original(*args)
            with self.lock:
                self.events.extend(events)
            return events
        return spied

    def since(self, i):
        with self.lock:
            return list(self.events[i:])

    def wait_link_down(self, i):
        with self.lock:
            pass
        import time

        deadline = time.monotonic() + WAIT_S
        while ("link", False) not in self.since(i):
            assert time.monotonic() < deadline, "the RC link did not time out"
            time.sleep(0.05)
        return len(self.events)


def run_with_pty(actions):
    """`sbmb run --board sim --live --rc-pty` built in this process as the command builds it, on this
    thread (it installs the signal handlers); actions(page URL, pty path, recorder of the parser's
    events) runs in another thread, and the run ends when it returns. Returns what it returned."""
    from sbmb.boards import open_board
    from sbmb.commands.run import RIDING_CONTROLLER, RIDING_FILTER, ride
    from sbmb.control.controllers import make_controller
    from sbmb.control.gains import gains_for_run
    from sbmb.core.stop import StopFlag
    from sbmb.fusion.registry import make_bike_estimator
    from sbmb.live.rc_input import PagePort, drive_info, with_rc_inputs
    from sbmb.live.rc_pty import PtyPort
    from sbmb.live.session import RunSession, view_info

    params = load_params()
    gains = gains_for_run(params, None)
    board = open_board("sim", params=params, plant="riding")
    page, pty = PagePort(), PtyPort()
    commands = with_rc_inputs(board, params, [page], link_port=pty)
    recorder = Recorder(commands.protocol)
    lines = []
    session = RunSession(RIDING_CONTROLLER, params, None, ("127.0.0.1", 0),
                         dict(view_info(params), board="sim", drive=drive_info(params)), rc=page,
                         announce=lines.append)
    stop = StopFlag()
    outcome = {}

    def worker():
        import time

        try:
            deadline = time.monotonic() + WAIT_S
            while not any(line.startswith("live view: ") for line in lines):
                assert time.monotonic() < deadline, lines
                time.sleep(0.05)
            url = next(line for line in lines if line.startswith("live view: ")).split(" ", 2)[2]
            outcome["value"] = actions(url, pty.path, recorder)
        except BaseException as exc:  # re-raised on the test's thread
            outcome["error"] = exc
        finally:
            stop.set(signal.SIGTERM)

    thread = threading.Thread(target=worker, daemon=True)
    thread.start()
    try:
        ride(board, params, make_bike_estimator(RIDING_FILTER, params),
             make_controller(RIDING_CONTROLLER, params, gains),
             duration_s=600, session=session, realtime=True, gains=gains, stop_flag=stop)
    finally:
        stop.set(signal.SIGTERM)
        thread.join(60)
        session.close()
        pty.close()
    if "error" in outcome:
        raise outcome["error"]
    return outcome["value"]


def test_the_page_and_a_pty_give_the_parser_the_same_events_for_the_same_keys(browser):
    import time

    import serial
    from selenium.webdriver.common.keys import Keys

    def actions(url, pty_path, recorder):
        open_page(browser, url)
        start = len(recorder.events)
        keys(browser, down=[Keys.ARROW_UP])
        time.sleep(0.5)
        keys(browser, down=[Keys.ARROW_LEFT])
        time.sleep(1.5)
        keys(browser, up=[Keys.ARROW_UP, Keys.ARROW_LEFT])
        deadline = time.monotonic() + WAIT_S
        while browser.execute_script("return window.sbmbLive.drive.count") != 0:
            assert time.monotonic() < deadline
            time.sleep(0.05)
        keys(browser, down=[Keys.ESCAPE], up=[Keys.ESCAPE])
        middle = recorder.wait_link_down(start)
        page_events = recorder.since(start)[:middle - start]
        sent = browser.execute_script("return window.sbmbLive.drive.sent")
        steps = browser.execute_script("return window.sbmbLive.info.drive.steer_steps")
        # the same characters typed on the pseudo-terminal, a resend apart, as a terminal user would
        with serial.Serial(pty_path, 9600, timeout=0) as port:
            for chars in sent:
                port.write(chars.encode())
                time.sleep(0.05)
        end = recorder.wait_link_down(middle)
        return sent, steps, page_events, recorder.since(middle)[:end - middle]

    sent, steps, page_events, pty_events = run_with_pty(actions)
    kinds = {kind for kind, _ in page_events}
    assert {"link", "drive", "steer_deg"} <= kinds
    assert ("drive", 1.0) in page_events and ("drive", 0) in page_events
    assert min(v for k, v in page_events if k == "steer_deg") < 90.0 - 1.0
    assert pty_events == page_events
    print("PAGE VS PTY",
          json.dumps({"page_chars": runs(sent), "steer_steps": steps, "events": len(page_events),
                      "first": page_events[:4], "last": page_events[-3:]}))
