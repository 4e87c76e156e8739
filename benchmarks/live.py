"""`sbmb bench live`: is the live view ever in the loop's way, and what does it cost?

One run of `sbmb run --board sim --live` in real time (the same `ride()`, at the loop rate of the
configuration), in phases of `--phase` seconds with 0, 1, 4 and 40 WebSocket clients (`--clients`),
in ABBA order (0 1 4 40, then 40 4 1 0, ...), the server allowing as many clients as the most asked
for. Each phase's clients are opened by a client process on the same machine (niced): the first a
real page in headless Chromium (Debian's), the others `websockets` clients that parse every row as
JSON, as a page would (`--client websockets`: all of them). Measured, per number of clients:

- the loop's wake-up lateness on the wall clock (each period's start after its deadline), p50/p99/max,
  and the longest wall-clock gap between two periods: what the supervisor's `stall_s` (200 ms) would
  see on the bike; the target is a gap under 50 ms with 40 clients;
- bytes per second on the WebSocket links and rows per second each client received (the phase's first
  second, with the ~20 s of buffered rows a new client gets, left out);
- CPU: the server's own threads (`LiveServer.cpu_s`) and the whole process;
- parameter round trip: from sending POST /params to the loop swapping the value in (the tuner's
  time stamp in the loop thread), for a direct value and for an LQR weight (redesign first), beside
  the loop period (a change waits for the next period boundary: 0 to 1 period is the floor).
"""

import json
import math
import os
import shutil
import subprocess
import sys
import tempfile
import threading
import time
import urllib.request

from sbmb.boards import open_board
from sbmb.control.controllers import make_controller
from sbmb.control.gains import gains_for_run
from sbmb.core.clock import PacedClock
from sbmb.fusion.registry import make_bike_estimator
from sbmb.live.headless import CHROMIUM_FLAGS
from sbmb.params import load_params

TARGET_GAP_MS = 50.0
MIN_ROWS_PER_S = 10.0

# A client process: reads "open PAGE_URL N" / "mark" / "close" / "quit" on stdin, answers "ok" (after
# close: "ok RATE ...": for each websockets client, the rows it received stamped after the newest it
# had at the mark, per second of the rows' own time).
_CLIENT = r'''
import json, os, sys, shutil, tempfile, threading, urllib.parse
kind = sys.argv[1]
os.nice(19)
driver = None
if kind == "chromium":
    from selenium import webdriver
    from selenium.webdriver.chrome.service import Service
    options = webdriver.ChromeOptions()
    options.binary_location = sys.argv[2]
    for flag in sys.argv[4:]:
        options.add_argument(flag)
    profile = tempfile.mkdtemp(prefix="sbmb-bench-")
    options.add_argument("--user-data-dir=" + profile)
    driver = webdriver.Chrome(service=Service(sys.argv[3]), options=options)
from websockets.sync.client import connect
print("ready", flush=True)
sockets, newest, marks, counts = [], [], [], []
def drain(ws, k):
    try:
        for message in ws:
            t = json.loads(message)["t_s"]
            if marks and t > marks[k]:
                counts[k] += 1
            newest[k] = max(newest[k], t)
    except Exception:
        pass
def open_clients(url, n):
    parts = urllib.parse.urlsplit(url)
    ws_url = "ws://%s/ws?%s" % (parts.netloc, parts.query)
    first = 0
    if driver is not None and n:
        driver.get(url)
        first = 1
    for k in range(n - first):
        newest.append(-1e9)
        counts.append(0)
        ws = connect(ws_url, proxy=None, max_queue=None, ping_interval=None)
        sockets.append(ws)
        threading.Thread(target=drain, args=(ws, len(newest) - 1), daemon=True).start()
def close_clients():
    if driver is not None:
        driver.get("about:blank")
    got = ["%.2f" % (c / (t - m)) if t > m else "0" for c, t, m in zip(counts, newest, marks)]
    for ws in sockets:
        ws.close()
    del sockets[:], newest[:], marks[:], counts[:]
    return got
for line in sys.stdin:
    words = line.split()
    if words[0] == "open":
        open_clients(words[1], int(words[2]))
        print("ok", flush=True)
    elif words[0] == "mark":
        marks[:] = list(newest)
        print("ok", flush=True)
    elif words[0] == "close":
        print("ok " + " ".join(str(c) for c in close_clients()), flush=True)
    else:
        break
close_clients()
if driver is not None:
    driver.quit()
    shutil.rmtree(profile, ignore_errors=True)
'''


def add_arguments(parser):
    parser.add_argument("--config", help="bike configuration TOML (default: the thesis prototype)")
    parser.add_argument("--clients", default="0,1,4,40", metavar="N,N,...",
                        help="WebSocket clients in the phases, 0: no page (default 0,1,4,40)")
    parser.add_argument("--client", choices=("chromium", "websockets"), default="chromium",
                        help="the first client of a phase: a real page in headless Chromium (default), or a "
                        "bare websockets client like the others")
    parser.add_argument("--pairs", type=int, default=3, metavar="N",
                        help="rounds of the phases, each once forwards and once backwards (default 3)")
    parser.add_argument("--phase", type=float, default=5.0, metavar="S",
                        help="seconds per phase (default 5, at least 2)")
    parser.add_argument("--round-trips", type=int, default=40, metavar="N",
                        help="POST /params round trips of each kind (default 40)")
    parser.add_argument("--nice", type=int, default=-10, metavar="N",
                        help="the loop process's niceness, as tools/systemd/sbmb.service runs it (default "
                        "-10; kept as it is when not permitted)")
    parser.add_argument("--fifo", type=int, default=0, metavar="PRIO",
                        help="run the loop's thread (only it) under SCHED_FIFO at this priority, 1-99, so "
                        "other processes on a busy machine cannot delay it and only this process's own "
                        "threads (the server) can (default 0: off; needs root)")
    parser.add_argument("--json", action="store_true", help="print the figures as JSON (alone on stdout)")


class Client:
    """The client process (see _CLIENT)."""

    def __init__(self, kind):
        argv = [sys.executable, "-c", _CLIENT, kind]
        if kind == "chromium":
            chromium, driver = shutil.which("chromium"), shutil.which("chromedriver")
            if chromium is None or driver is None:
                raise SystemExit("sbmb bench live: needs Debian's chromium and chromium-driver (or --client "
                                 "websockets)")
            argv += [chromium, driver] + list(CHROMIUM_FLAGS)
        self.kind = kind
        self.proc = subprocess.Popen(argv, stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
        self._expect("ready")

    def _expect(self, word):
        line = self.proc.stdout.readline().strip()
        if line.split(" ")[0] != word:
            raise RuntimeError("bench client said %r, expected %r" % (line, word))
        return line.split()[1:]

    def send(self, *words):
        self.proc.stdin.write(" ".join(words) + "\n")
        self.proc.stdin.flush()
        return self._expect("ok")

    def quit(self):
        try:
            self.proc.stdin.write("quit\n")
            self.proc.stdin.flush()
            self.proc.wait(15)
        except (OSError, subprocess.TimeoutExpired):
            self.proc.kill()


class PhaseRecorder:
    """A loop sink: each period's wall-clock wake-up lateness and gap since the last period, under the
    phase running then. With `fifo` > 0 its first call puts the loop's thread (the caller) under
    SCHED_FIFO."""

    def __init__(self, clock, fifo=0):
        self.clock = clock
        self.phase = "start"
        self.lateness_us = {}
        self.gap_us = {}
        self.fifo = fifo
        self.policy = "normal"

    def write(self, row):
        if self.fifo and self.policy == "normal":
            try:
                os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(self.fifo))  # 0: this thread
                self.policy = "SCHED_FIFO %d" % self.fifo
            except OSError as exc:
                self.policy = "normal (SCHED_FIFO refused: %s)" % exc.strerror
        self.lateness_us.setdefault(self.phase, []).append(self.clock.wall_lateness_us)
        self.gap_us.setdefault(self.phase, []).append(self.clock.wall_gap_us)

    def close(self):
        pass


def phase_values(values, clients, pick=lambda i: True):
    """Every period's value in the phases with `clients` clients whose order number passes `pick`."""
    return [v for key, vs in values.items() if isinstance(key, tuple) and key[0] == clients and pick(key[1])
            for v in vs]


def percentile(values, p):
    s = sorted(values)
    return s[min(len(s) - 1, int(math.ceil(p / 100.0 * len(s))) - 1)]


def _parse_clients(text):
    try:
        counts = [int(t) for t in text.split(",")]
    except ValueError:
        raise SystemExit("sbmb bench live: --clients %r: expected numbers like 0,1,4,40" % text) from None
    if not counts or min(counts) < 0 or max(counts) > 500:
        raise SystemExit("sbmb bench live: --clients %r: each 0 ... 500" % text)
    return counts


def run(args):
    from sbmb.commands.run import StopFlag, ride
    from sbmb.live.session import RunSession, view_info

    counts = _parse_clients(args.clients)
    params = load_params(args.config)
    gains = gains_for_run(params)
    niceness = _set_niceness(args.nice)
    board = open_board("sim", params=params)
    clock = PacedClock(board.clock)
    recorder = PhaseRecorder(clock, args.fifo)
    stop = StopFlag()
    tmp = tempfile.mkdtemp(prefix="sbmb-bench-live-")
    session = RunSession("lqr-fast", params, os.path.join(tmp, "tunables.toml"), ("127.0.0.1", 0),
                         dict(view_info(params), board="sim", controller="lqr-fast", filter="kalman2"),
                         max_clients=max(1, max(counts)), announce=lambda line: print(line, file=sys.stderr))
    result = {}
    conductor = threading.Thread(target=_conduct, args=(args, counts, session, recorder, stop, result),
                                 daemon=True)
    conductor.start()
    try:
        ride(board, params, make_bike_estimator("kalman2", params),
             make_controller("lqr-fast", params, gains),
             [recorder], calibration=None, stop_flag=stop, session=session, clock=clock)
    finally:
        session.close()
        board.close()
        shutil.rmtree(tmp, ignore_errors=True)
    conductor.join(30)
    if "error" in result:
        raise result["error"]
    figures = _figures(args, counts, params, recorder, result, clock, niceness)
    if args.json:
        print(json.dumps(figures, indent=1))
    else:
        _print(figures)
    return 0


def _set_niceness(nice):
    try:
        os.setpriority(os.PRIO_PROCESS, 0, nice)
    except OSError:
        pass
    return os.getpriority(os.PRIO_PROCESS, 0)


def _conduct(args, counts, session, recorder, stop, result):
    """Runs the phases while the loop runs in the main thread; ends the run."""
    try:
        while session.server is None:
            time.sleep(0.01)
        server = session.server
        client = Client(args.client)
        try:
            recorder.phase = "warm-up"
            time.sleep(2.0 + 1.0)  # calibration hold, then the bike settles
            marks = {n: [] for n in counts}
            order = []
            for i in range(args.pairs):
                order += list(counts) if i % 2 == 0 else list(reversed(counts))
            for i, n in enumerate(order):
                if n:
                    client.send("open", server.page_url, str(n))
                recorder.phase = (n, i)
                before = (time.monotonic(), server.bytes_sent, server.cpu_s(), time.process_time())
                time.sleep(1.0)
                sent_after_1_s = server.bytes_sent
                if n:
                    client.send("mark")
                time.sleep(args.phase - 1.0)
                after = (time.monotonic(), server.bytes_sent, server.cpu_s(), time.process_time())
                recorder.phase = "switching"
                rows = [float(r) for r in client.send("close")] if n else []
                marks[n].append((before, after, after[1] - sent_after_1_s, rows))
            client.send("open", server.page_url, "1")
            recorder.phase = "round trips"
            result["round_trip_s"] = {
                "direct": _round_trips(server, session.tuner, "balance.target_deg", (0.01, 0.0),
                                       args.round_trips),
                "redesign": _round_trips(server, session.tuner, "lqr.q_lean", (1.1e5, 1e5), args.round_trips),
            }
            client.send("close")
            result["marks"] = marks
            result["feed_rate_hz"] = server.feed.rate_hz
        finally:
            client.quit()
    except Exception as exc:  # reported by the main thread
        result["error"] = exc
    finally:
        stop.reason = "benchmark done"


def _round_trips(server, tuner, name, values, n):
    """Seconds from sending POST /params to the loop's swap, n times alternating between values."""
    t = tuner.tunables.get(name)
    times = []
    opener = urllib.request.build_opener(urllib.request.ProxyHandler({}))
    for i in range(n):
        body = json.dumps({"name": name, "value": values[i % 2]}).encode()
        req = urllib.request.Request(server.url + "params", data=body, method="POST",
                                     headers={"Authorization": "Bearer " + server.token,
                                              "Content-Type": "application/json"})
        time.sleep(0.013 * (i % 7) / 7)  # spread the sends over the loop's phase
        sent = time.monotonic()
        with opener.open(req, timeout=5) as r:
            r.read()
        while t.state() == "pending" or t.applied_at_s is None or t.applied_at_s < sent:
            time.sleep(0.0005)
        times.append(t.applied_at_s - sent)
    return times


def _figures(args, counts, params, recorder, result, clock, niceness):
    """Every figure the benchmark prints, as JSON types."""
    marks = result["marks"]
    base = phase_values(recorder.lateness_us, counts[0])
    figures = {"loop_rate_hz": params.loop.rate_hz, "niceness": niceness, "loop_thread": recorder.policy,
               "first_client": args.client, "rounds": args.pairs, "phase_s": args.phase,
               "load": os.getloadavg()[0], "cores": os.cpu_count(), "counts": counts,
               "target_gap_ms": TARGET_GAP_MS,
               "stall_s": 0.2, "feed_rate_hz": result["feed_rate_hz"], "slips": clock.slips, "clients": {}}
    for n in counts:
        late = phase_values(recorder.lateness_us, n)
        spans = [(before, after) for before, after, _, _ in marks[n]]
        wall = sum(after[0] - before[0] for before, after in spans)
        steady_s = sum(after[0] - before[0] - 1.0 for before, after in spans)
        per_client = [r for _, _, _, rows in marks[n] for r in rows]
        figures["clients"][str(n)] = {
            "clients": n, "periods": len(late),
            "wall_lateness_us": {"p50": percentile(late, 50), "p99": percentile(late, 99), "max": max(late)},
            "longest_gap_ms": max(phase_values(recorder.gap_us, n)) / 1e3,
            "p99_over_no_page": percentile(late, 99) / max(1, percentile(base, 99)),
            "server_cpu": sum(after[2] - before[2] for before, after in spans) / wall,
            "process_cpu": sum(after[3] - before[3] for before, after in spans) / wall,
            "link_kB_s": sum(m[2] for m in marks[n]) / steady_s / 1e3,
            "rows_s_slowest_client": min(per_client) if per_client else None}
    most = figures["clients"][str(max(counts))]
    figures["most"] = dict(most, met=most["longest_gap_ms"] < TARGET_GAP_MS)
    # The same p99 between two halves of the no-page phases: what this machine's own noise makes of
    # "no difference".
    halves = [phase_values(recorder.lateness_us, counts[0], lambda i, h=h: (i // len(counts)) % 2 == h)
              for h in (0, 1)]
    figures["noise_p99_ratio"] = (percentile(halves[0], 99) / max(1, percentile(halves[1], 99))
                                  if all(halves) else None)
    figures["round_trip_ms"] = {}
    for kind in ("direct", "redesign"):
        ms = [1e3 * s for s in result["round_trip_s"][kind]]
        figures["round_trip_ms"][kind] = {"median": percentile(ms, 50), "p95": percentile(ms, 95),
                                          "max": max(ms),
                                          "over_period": percentile(ms, 50) * params.loop.rate_hz / 1e3}
    return figures


def _print(f):
    counts = f["counts"]
    first = ("headless Chromium with the page (nice 19), the others" if f["first_client"] == "chromium"
             else "all")
    print("sbmb bench live: sim board in real time, loop %.0f Hz, nice %d, loop thread %s; clients: %s "
          "websockets clients parsing every row (nice 19); %d rounds of %s clients, %.0f s each, forwards "
          "and backwards; machine load %.1f on %d cores"
          % (f["loop_rate_hz"], f["niceness"], f["loop_thread"], first, f["rounds"],
             "/".join(map(str, counts)), f["phase_s"], f["load"], f["cores"]))
    print("%-8s %8s %8s %8s %8s %12s %8s %8s %8s %10s"
          % ("clients", "periods", "p50 us", "p99 us", "max us", "longest gap", "p99/0", "server", "process",
             "rows/s"))
    for n in counts:
        c = f["clients"][str(n)]
        late = c["wall_lateness_us"]
        print("%-8d %8d %8d %8d %8d %9.1f ms %8.2f %7.1f%% %7.1f%% %10s"
              % (n, c["periods"], late["p50"], late["p99"], late["max"], c["longest_gap_ms"],
                 c["p99_over_no_page"], 100 * c["server_cpu"], 100 * c["process_cpu"],
                 "%.1f" % c["rows_s_slowest_client"] if c["rows_s_slowest_client"] is not None else "-"))
    most = f["most"]
    noise = f["noise_p99_ratio"]
    print("longest gap with %d clients: %.1f ms (target < %.0f ms: %s); the supervisor's stall_s is %.0f ms; "
          "p99 with %d clients / none: %.2f, none / none (the noise floor): %s; simulation slips behind real "
          "time: %d"
          % (most["clients"], most["longest_gap_ms"], f["target_gap_ms"], "met" if most["met"] else "NOT met",
             1e3 * f["stall_s"], most["clients"], most["p99_over_no_page"], "%.2f" % noise if noise else "-",
             f["slips"]))
    streaming = [f["clients"][str(n)] for n in counts if n]
    if streaming:
        print("WebSocket link: %.1f kB/s with one client, %.0f rows/s sent (>= %.0f rows/s needed); the "
              "slowest client got %.1f rows/s with %d clients"
              % (streaming[0]["link_kB_s"], f["feed_rate_hz"], MIN_ROWS_PER_S, most["rows_s_slowest_client"],
                 most["clients"]))
    print("parameter round trip, POST sent -> swapped in by the loop [ms] (loop period %.0f ms: the floor is "
          "0..1 period)" % (1e3 / f["loop_rate_hz"]))
    print("%-38s %8s %8s %8s %10s" % ("", "median", "p95", "max", "/ period"))
    for kind, label in (("direct", "direct value (balance.target_deg)"),
                        ("redesign", "LQR weight (lqr.q_lean, redesign)")):
        r = f["round_trip_ms"][kind]
        print("%-38s %8.2f %8.2f %8.2f %10.2f" % (label, r["median"], r["p95"], r["max"], r["over_period"]))
