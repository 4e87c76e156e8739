"""`sbmb bench fusion`: our estimators beside vqf, imufusion, ahrs and filterpy on the same data.

1. Frame check: every estimator on noise-free rotation (a wrong mapping shows as tens of degrees).
2. Cost: us per sample, one harness for all (benchmarks.fusion_peers: same loop, same data access,
   best of 3 passes for everyone), CPython.
3. Synthetic sets with exact truth (sbmb.sim.synthetic_imu): the bike ride made independently of
   the bike filter's model, with the speed a wheel encoder or the drive-motor model would give and
   the exact, 0.8x and 1.2x speed; rest with knocks; all-angle rotation; a magnet on the sensor
   (rotation with breaks, a magnet attached for 45 s, then a homogeneous new field; 130 s).
4. BROAD (benchmarks.fusion_broad): the nine trials scored as BROAD's own evaluation does, and
   leave-one-out tuning (tune on eight, score the ninth).
Errors: RMS [deg] as sbmb.sim.fusion_metrics defines them; ratios ours / best peer. `--json`: the
figures as JSON on stdout, the tables on stderr.
"""

import time

from benchmarks import fusion_broad, fusion_peers
from sbmb.sim import fusion_metrics, synthetic_imu
from sbmb.errors import UserError
from benchmarks.output import tables_or_json


# (label, registry name, is 9D)
OURS = (
    ("accel", "accel", False), ("gyro", "gyro", False), ("compass", "compass", True),
    ("complementary", "complementary", False), ("qcomplementary 9D", "qcomplementary", True),
    ("kalman2", "kalman2", False), ("ahrs6", "ahrs6", False), ("ahrs9", "ahrs9", True),
    ("inertial6", "inertial6", False), ("inertial9", "inertial9", True),
    ("bike", "bike", True),
)
SETTLE_S = 2.0  # synthetic: errors count from this time on (every filter starts from acc/mag)
METRICS = ("roll", "pitch", "inclination", "heading")
RIDE_SPEEDS = (("encoder", "speed_encoder", 1.0), ("drive-motor model", "speed_motor", 1.0),
               ("exact", "speed_true", 1.0), ("0.8x", "speed_true", 0.8), ("1.2x", "speed_true", 1.2),
               ("none", None, 1.0))


def add_arguments(parser):
    parser.add_argument("--data", metavar="DIR", help="folder with the BROAD .mat trials (default: $%s, else "
                        "../shared/data/broad beside the checkout)" % fusion_broad.broad.ENV)
    parser.add_argument("--no-broad", action="store_true", help="synthetic data only")
    parser.add_argument("--quick", action="store_true",
                        help="100 Hz synthetic sets only, 20 s each; no BROAD")
    parser.add_argument("--broad-only", action="store_true", help="the cost table and BROAD (defaults, and "
                        "inertial9 leave-one-out) beside vqf; no synthetic sets, no other peers on BROAD")
    parser.add_argument("--json", action="store_true", help="the figures as JSON on stdout (the tables go to "
                        "stderr)")


def entries(ours_labels=None):
    """(label, is_ours, is_9d, prepare) of our estimators (those in ours_labels) and every peer."""
    rows = [(label, True, is9, fusion_peers.ours(name)) for label, name, is9 in OURS
            if ours_labels is None or label in ours_labels]
    return rows + [(label, False, is9, prepare) for label, is9, prepare in fusion_peers.PEERS]


def evaluate(data, rows, mask):
    """{label: (is_ours, is_9d, errors dict, us)} for each (label, is_ours, is_9d, prepare) row."""
    from sbmb.progress import Progress

    results = {}
    with Progress("sbmb bench fusion: filters", len(rows)) as progress:
        for label, is_ours, is9, prepare in rows:
            q, us = fusion_peers.run(prepare, data)
            results[label] = (is_ours, is9, fusion_metrics.errors(q, data["quat"], mask), us)
            progress.advance()
    return results


def _cell(value, width=8):
    return ("%*.3f" % (width, value)) if value == value else "%*s" % (width, "-")


def figures_of(results):
    """{label: {ours, is_9d, roll, pitch, inclination, heading (None for 6D), us}} of evaluate's results."""
    out = {}
    for label, (is_ours, is9, err, us) in results.items():
        row = {"ours": is_ours, "is_9d": is9, "us": us}
        row.update((m, float(err[m]) if err[m] == err[m] else None) for m in METRICS)
        if not is9:
            row["heading"] = None
        out[label] = row
    return out


def print_table(title, results):
    """Rows of RMS errors [deg]; a 6D estimator's heading is not reported (no heading reference).
    Returns figures_of(results)."""
    print("\n== %s" % title)
    print("%-22s %8s %8s %8s %8s %9s   ours / best peer (roll, incl, heading)" % (
        "estimator", "roll", "pitch", "incl", "heading", "us/sample"))
    best = {}
    for m in METRICS:
        values = [r[2][m] for r in results.values() if not r[0] and (m != "heading" or r[1])]
        best[m] = min(values) if values else float("nan")
    for label, (is_ours, is9, err, us) in results.items():
        heading = err["heading"] if is9 else float("nan")
        ratio = ""
        if is_ours:
            heading_ratio = "%.2f" % (heading / best["heading"]) if is9 else "-"
            ratio = "  %5.2f %5.2f %5s" % (err["roll"] / best["roll"],
                                          err["inclination"] / best["inclination"], heading_ratio)
        print("%-22s %s %s %s %s %9.1f %s"
              % (("* " if is_ours else "  ") + label, _cell(err["roll"]), _cell(err["pitch"]),
                 _cell(err["inclination"]), _cell(heading), us, ratio))
    return figures_of(results)


def frame_check():
    """Every estimator on noise-free pure rotation; prints inclination / heading RMS [deg]."""
    data = synthetic_imu.make_dataset("rotation3d", 100.0, noise=False, moving=False, duration_s=20.0)
    labels = ("gyro", "compass", "qcomplementary 9D", "ahrs6", "ahrs9", "bike")
    rows = [r for r in entries(labels) if r[0] != "filterpy 2-state"]
    results = evaluate(data, rows, data["t"] >= SETTLE_S)
    print("== frame check: noise-free all-angle rotation, 100 Hz (inclination / heading RMS, deg; ~0 "
          "expected)")
    figures = figures_of(results)
    print("   " + ", ".join("%s %.3f/%s" % (k, v[2]["inclination"], "%.3f" % v[2]["heading"] if v[1] else "-")
                            for k, v in results.items()))
    print("   (a wrong frame mapping shows as tens of degrees. Left: Madgwick, Mahony and imufusion "
          "integrate\n   the gyro to first order and keep a gain on the accelerometer; bike assumes the IMU "
          "rides above\n   a contact line, which a rotation about the IMU itself breaks. The per-axis "
          "2-state filters,\n   kalman2 and filterpy, cannot follow all-angle rotation; tests/fusion checks "
          "them on roll.)")
    return figures


def cost_table(seconds):
    """us/sample of every estimator, best of 3 passes of one harness, on the 100 Hz bike ride."""
    data = synthetic_imu.make_dataset("bike", 100.0, duration_s=seconds)
    costs = dict((label, fusion_peers.cost_us(prepare, data)) for label, _, _, prepare in entries())
    print("\n== cost per sample, us, CPython: the same loop and data access for all, best of 3 passes of %d "
          "samples\n   (update + reading the quaternion; vqf and imufusion are C/C++ behind one Python call)"
          % len(data["t"]))
    print("   " + ", ".join("%s %.1f" % kv for kv in costs.items()))
    return costs


def ride_table(rate_hz, seconds):
    """The independent bike ride: every estimator, and the bike filter with each speed it could have."""
    data = synthetic_imu.make_dataset("bike", rate_hz, duration_s=seconds)
    mask = data["t"] >= SETTLE_S
    results = evaluate(data, entries(), mask)
    for label, key, scale in RIDE_SPEEDS:
        variant = dict(data, speed=None if key is None else data[key] * scale)
        q, us = fusion_peers.run(fusion_peers.ours("bike"), variant)
        results["bike, speed %s" % label] = (True, True, fusion_metrics.errors(q, data["quat"], mask), us)
    del results["bike"]  # the same as "bike, speed encoder"
    rows = print_table("synthetic bike ride (independent generator), %g Hz, %d samples; bike filter with the "
                       "speed of a wheel encoder, the drive-motor model, exact, scaled, none"
                       % (rate_hz, len(mask)), results)
    speeds = [dict(rows["bike, speed %s" % label], speed=label) for label, _, _ in RIDE_SPEEDS]
    return {"seconds": float(data["t"][-1] - data["t"][0]), "samples": len(mask), "estimators": rows,
            "bike_speeds": speeds}


def run(args):
    return tables_or_json(args, _run, args)


def _run(args):
    """Prints the tables; returns their figures."""
    missing = fusion_peers.missing_peers()
    if missing:
        raise UserError("bench fusion needs the peers %s: %s"
                        % (", ".join(missing), fusion_peers.MISSING_HINT))
    folder = None
    if not (args.quick or args.no_broad):
        folder = fusion_broad.broad.find_folder(args.data)
    start = time.perf_counter()
    if args.broad_only:
        if folder is None:
            raise UserError("bench fusion: --broad-only needs BROAD (drop --quick / --no-broad)")
        figures = {"cost_us": cost_table(20.0)}
        figures.update(fusion_broad.run(folder, peers=("vqf 6D", "vqf 9D"), tuned=("inertial9",)))
        print("\nbench fusion: %.0f s" % (time.perf_counter() - start))
        return figures
    figures = {"settle_s": SETTLE_S, "frame_check": frame_check()}
    figures["cost_us"] = cost_table(20.0 if args.quick else 60.0)
    seconds = 20.0 if args.quick else None
    figures["ride"] = {"100 Hz": ride_table(100.0, seconds)}
    if not args.quick:
        figures["ride"]["1000 Hz"] = ride_table(1000.0, 30.0)
    figures["sets"] = {}
    sets = (("rest_knocks", 100.0), ("rotation3d", 100.0), ("magnet", 100.0))
    for name, rate in sets + ((("rotation3d", 1000.0),) if not args.quick else ()):
        data = synthetic_imu.make_dataset(name, rate, duration_s=None if name == "magnet" else
                                          (seconds if rate == 100.0 else 30.0))
        mask = data["t"] >= SETTLE_S
        figures["sets"]["%s %g Hz" % (name, rate)] = dict(
            seconds=float(data["t"][-1] - data["t"][0]), samples=len(mask),
            estimators=print_table("synthetic %s, %g Hz, %d samples" % (name, rate, len(mask)),
                                   evaluate(data, entries(), mask)))
    if folder is None:
        print("\nBROAD skipped (--quick / --no-broad)")
        figures["broad"] = None
    else:
        figures["broad"] = fusion_broad.run(folder)
    print("\nbench fusion: %.0f s" % (time.perf_counter() - start))
    return figures
