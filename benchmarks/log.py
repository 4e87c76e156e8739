"""`sbmb bench log`: what the blackbox costs and whether replay reproduces a run.

One simulated minute (seed 0, default bike, lqr-fast + kalman2, a push at 3 s) is recorded in memory, then
written by each sink as `sbmb run` does (flushing: CSV every row, MCAP every chunk); beside them the
standard library's csv.DictWriter on the same rows, the JSON encoding alone, and the size of the rows
as packed float64 numbers (the floor a binary log can reach without compression). Then the CSV and
MCAP logs are replayed with their own settings: the reproduction error should be exactly 0.
"""

import csv
import json
import os
import tempfile
import time

from sbmb.control.controllers import make_controller
from sbmb.control.gain_design import gains_for
from sbmb.fusion.registry import make_bike_estimator
from sbmb.logs.reader import read_log
from sbmb.logs.replay import compare, replay
from sbmb.logs.sinks import ImuLog, open_log
from sbmb.params import load_params
from sbmb.sim.scenario import Scenario, simulate


def add_arguments(parser):
    parser.add_argument("--duration", type=float, default=60.0, metavar="S",
                        help="simulated seconds (default 60)")
    parser.add_argument("--json", action="store_true", help="print the figures as JSON")


def _write(sink, rows):
    """(mean, 99th percentile) microseconds per row; the slow rows are where an MCAP chunk is
    compressed and written (one in about 40)."""
    clock = time.perf_counter
    each = []
    t0 = clock()
    for row in rows:
        t = clock()
        sink.write(row)
        each.append(clock() - t)
    sink.close()
    each.sort()
    return (clock() - t0) / len(rows) * 1e6, each[int(0.99 * (len(each) - 1))] * 1e6


def _dictwriter(path, rows):
    t0 = time.perf_counter()
    with open(path, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0]))
        w.writeheader()
        for row in rows:
            w.writerow(row)
            f.flush()
    return (time.perf_counter() - t0) / len(rows) * 1e6


def _json_only(rows):
    t0 = time.perf_counter()
    for row in rows:
        json.dumps({k: v for k, v in row.items() if v is not None}, separators=(",", ":")).encode()
    return (time.perf_counter() - t0) / len(rows) * 1e6


def run(args):
    params = load_params()
    gains = gains_for(params)
    r = simulate(params, Scenario(duration_s=args.duration, push_at_s=3.0), gains=gains)
    rows = r.recorder.rows
    period_us = 1e6 / params.loop.rate_hz
    minutes = len(rows) / params.loop.rate_hz / 60.0
    meta = {"source": "sim", "controller": "lqr-fast", "filter": "kalman2", "config": params.as_dict(),
            "gains": gains}
    numbers = sum(1 for v in rows[0].values() if isinstance(v, (int, float)) and not isinstance(v, bool))
    figures = {"rows": len(rows), "fields": len(rows[0]), "loop_period_us": period_us, "writers": {}}
    with tempfile.TemporaryDirectory() as tmp:
        paths = {k: os.path.join(tmp, k) for k in ("run.csv", "run.mcap", "imu.csv", "dictwriter.csv")}
        cases = (
            ("CsvLog (ours, exact where replay needs it)", "run.csv",
             lambda: open_log(paths["run.csv"], meta)),
            ("McapLog (ours, zstd chunks of 64 KiB)", "run.mcap", lambda: open_log(paths["run.mcap"], meta)),
            ("ImuLog (raw IMU for fuse/calibrate)", "imu.csv", lambda: ImuLog(paths["imu.csv"])),
        )
        for label, name, make in cases:
            us, p99 = _write(make(), rows)
            figures["writers"][label] = {"us_per_row": us, "p99_us": p99,
                                         "bytes_per_min": os.path.getsize(paths[name]) / minutes}
        us = _dictwriter(paths["dictwriter.csv"], rows)
        figures["writers"]["peer: csv.DictWriter (stdlib, repr floats)"] = {
            "us_per_row": us, "bytes_per_min": os.path.getsize(paths["dictwriter.csv"]) / minutes}
        figures["writers"]["peer: json.dumps alone (MCAP's encoding)"] = {"us_per_row": _json_only(rows),
                                                                          "bytes_per_min": None}
        figures["writers"]["floor: packed float64, no compression"] = {
            "us_per_row": None, "bytes_per_min": numbers * 8 * len(rows) / minutes}
        csv_size = figures["writers"]["CsvLog (ours, exact where replay needs it)"]["bytes_per_min"]
        for f in figures["writers"].values():
            f["size_vs_our_csv"] = f["bytes_per_min"] / csv_size if f["bytes_per_min"] else None
        figures["replay"] = {}
        for name in ("run.csv", "run.mcap"):
            log = read_log(paths[name])
            t0 = time.perf_counter()
            replayed = replay(log, params, make_bike_estimator("kalman2", params),
                              make_controller("lqr-fast", params, gains))
            wall = time.perf_counter() - t0
            c = compare(log.rows, replayed, ("pwm", "voltage_v", "lean_deg", "wheel_speed_est_rad_s"))
            figures["replay"][name] = {"rows": len(replayed),
                                       "x_real_time": len(replayed) / params.loop.rate_hz / wall,
                                       "max_abs_diff": {k: v["max_abs_diff"] for k, v in c.items()},
                                       "equal_rows": {k: v["equal_rows"] for k, v in c.items()}}
    if args.json:
        print(json.dumps(figures, indent=2))
        return 0
    print("sbmb bench log: %d rows of %d fields (%.1f simulated min at %.0f Hz)"
          % (len(rows), len(rows[0]), minutes, params.loop.rate_hz))
    print("%-46s %8s %10s %10s %10s %10s"
          % ("writer", "us/row", "of period", "p99 us", "kB/min", "/ our CSV"))
    for label, f in figures["writers"].items():
        us = ("%8.1f %9.2f%%" % (f["us_per_row"], 100 * f["us_per_row"] / period_us) if f["us_per_row"]
              else "%8s %10s" % ("-", "-"))
        worst = "%10.0f" % f["p99_us"] if f.get("p99_us") else "%10s" % "-"
        size = ("%10.0f %10.2f"
                % (f["bytes_per_min"] / 1000, f["size_vs_our_csv"]) if f["bytes_per_min"] else "")
        print("%-46s %s %s %s" % (label, us, worst, size))
    print("(p99: 99th percentile of single rows; MCAP's slow rows compress and write a chunk; loop period "
          "%.0f us)" % period_us)
    for name, f in figures["replay"].items():
        print("replay of %-9s %d rows, %.0fx real time; max |replayed - recorded|: %s" % (
            name, f["rows"], f["x_real_time"], ", ".join("%s %g" % kv for kv in f["max_abs_diff"].items())))
    return 0
