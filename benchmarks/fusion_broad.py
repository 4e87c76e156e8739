"""BROAD in `sbmb bench fusion`: the nine trials scored as BROAD's evaluation does, and leave-one-out.

Scoring (sbmb.sim.fusion_metrics): inclination and heading RMS over the movement phases, no
heading offset removed, NaN truth left out; the mean over trials is BROAD's figure (vqf 0.79 / 2.30
in ../shared/data/broad/README.md).
Tuning kept apart from scoring: for each estimator of TUNING and each trial, the settings of its
grid with the lowest mean total error (BROAD's TAGP criterion) over the other eight trials are
chosen and scored on that trial; the nine held-out scores give the mean and spread. The shipped
defaults were chosen on all nine (and on the synthetic sets), so their row on these trials is home
turf; the leave-one-out rows are the figures that tell how they carry over. vqf runs at its
defaults (its author's recommendation) in the same run.
"""

import itertools

import numpy as np

from benchmarks import fusion_peers
from sbmb import broad
from sbmb.sim import fusion_metrics

BROAD_OURS = ("qcomplementary 9D", "ahrs6", "ahrs9", "inertial9")
# Not on BROAD: the per-axis roll/pitch filters (kalman2, filterpy's twin), which cannot represent the
# arbitrary orientations of a hand-held IMU, and the estimators without a gyro or for a bike; inertial6,
# whose inclination is inertial9's (the magnetometer only turns inertial9's heading).
NOT_ON_BROAD = ("filterpy 2-state",)
PEER = "vqf 9D"
# estimator -> the grid it is tuned over, per fold
TUNING = {
    "ahrs9": {"acc_noise": (0.08, 0.16, 0.32, 0.64), "mag_noise": (1.0, 2.0, 4.0)},
    "inertial9": {"acc_tau": (2.5, 3.0, 3.5), "gyro_matrix_tau": (5.0, 10.0)},
}


def grid_settings(grid):
    names = sorted(grid)
    return [dict(zip(names, values)) for values in itertools.product(*(grid[n] for n in names))]


def leave_one_out(scores):
    """scores[config][trial] = errors dict. For each trial: the config with the lowest mean total error
    over the other trials, and its errors on that trial. Returns [(trial index, config index, errors)]."""
    n_configs, n_trials = len(scores), len(scores[0])
    totals = np.array([[scores[c][t]["total"] for t in range(n_trials)] for c in range(n_configs)])
    out = []
    for held in range(n_trials):
        train = [t for t in range(n_trials) if t != held]
        best = int(np.argmin(totals[:, train].mean(axis=1)))
        out.append((held, best, scores[best][held]))
    return out


def _spread(values):
    return ("%.3f +- %.3f (min %.3f, max %.3f)"
            % (np.mean(values), np.std(values), np.min(values), np.max(values)))


def _parallel(fn, items):
    """[fn(item)] in one process per core (each trial's run is independent and deterministic), with
    its progress on a terminal (sbmb.sim.parallel)."""
    from sbmb.sim.parallel import run_all

    return run_all(fn, items, label="sbmb bench fusion: BROAD trials")


def _evaluate_defaults(job):
    from benchmarks import fusion  # (fusion imports this module)
    path, peers = job
    data = broad.read_trial(path)
    rows = [r for r in fusion.entries(BROAD_OURS)
            if r[0] not in NOT_ON_BROAD and (r[1] or peers is None or r[0] in peers)]
    return data["name"], fusion.evaluate(data, rows, data["mask"])


def _score(job):
    name, settings, path = job
    data = broad.read_trial(path)
    return fusion_metrics.errors(fusion_peers.run(fusion_peers.ours(name, **settings), data)[0], data["quat"],
                                 data["mask"])


def run(folder, peers=None, tuned=None):
    """Prints the BROAD tables and returns their figures ({"defaults": ..., "leave_one_out": ...});
    peers: the peer labels to run beside ours, tuned: the estimators of TUNING to tune leave-one-out
    (None: all of either)."""
    from benchmarks import fusion  # (fusion imports this module)

    paths = broad.trial_paths(folder)
    print("\n== BROAD: %d trials from %s, scored as BROAD's evaluation (movement phases, no heading offset "
          "removed; one process per trial, so us/sample here is under load: see the cost table)"
          % (len(paths), folder))
    totals = {}
    names = []
    for name, results in _parallel(_evaluate_defaults, [(p, peers) for p in paths]):
        names.append(name)
        print("   %-36s %s" % (name, "  ".join(
            "%s %.2f/%.2f" % (k, v[2]["inclination"], v[2]["heading"]) for k, v in results.items()
            if k in ("ahrs9",) + tuple(TUNING) + (PEER,))), flush=True)
        for label, (is_ours, is9, err, us) in results.items():
            entry = totals.setdefault(label, [is_ours, is9, {m: [] for m in fusion.METRICS}, []])
            for m in fusion.METRICS:
                entry[2][m].append(err[m])
            entry[3].append(us)
    mean = {label: (v[0], v[1], {m: float(np.mean(v[2][m])) for m in fusion.METRICS}, float(np.mean(v[3])))
            for label, v in totals.items()}
    fusion.print_table("BROAD, mean over %d trials, shipped defaults (home turf: chosen on these trials)"
                       % len(paths), mean)
    peer = totals[PEER][2]
    held_out = {}
    for name, grid in TUNING.items():
        if tuned is None or name in tuned:
            held_out[name] = run_leave_one_out(paths, names, name, grid)
    defaults = {label: {"ours": v[0], "inclination": v[2]["inclination"],
                        "heading": v[2]["heading"] if v[1] else None, "us_under_load": v[3]}
                for label, v in mean.items()}
    return {"trials": names, "defaults": defaults, "peer": PEER,
            "leave_one_out": print_comparison(names, held_out, peer)}


def run_leave_one_out(paths, trial_names, name, grid):
    """Tunes `name` over `grid` on each fold's eight trials, scores the ninth; prints the picks and
    returns [(incl, heading, chosen settings)] per held-out trial."""
    configs = grid_settings(grid)
    print("\n== BROAD leave-one-out: %s tuned over %s on eight trials (lowest mean total error), scored on "
          "the ninth" % (name, ", ".join("%s %s" % (k, list(v)) for k, v in sorted(grid.items()))),
          flush=True)
    flat = _parallel(_score, [(name, settings, p) for settings in configs for p in paths])
    scores = [flat[c * len(paths):(c + 1) * len(paths)] for c in range(len(configs))]
    picks = leave_one_out(scores)
    for held, best, err in picks:
        print("   %-36s chosen on the other eight: %s" % (
            trial_names[held], ", ".join("%s=%g" % kv for kv in sorted(configs[best].items()))))
    return [(err["inclination"], err["heading"], configs[best]) for _, best, err in picks]


def print_comparison(trial_names, held_out, peer):
    """Each held-out trial: every tuned estimator beside vqf (inclination, heading), wins marked '<'.
    Returns {name: {"grid", "trials": [...], "mean", "ratio", "wins"}} and the peer's per-trial figures."""
    names = list(held_out)
    print("\n== BROAD leave-one-out, each held-out trial: ours (tuned on the other eight) vs %s (defaults), "
          "inclination / heading RMS [deg]; '<' ours lower" % PEER)
    print("   %-36s %s   %15s" % ("held-out trial", " ".join("%17s" % n for n in names), PEER))
    for t, trial in enumerate(trial_names):
        cells = []
        for n in names:
            incl, head = held_out[n][t][:2]
            cells.append("%6.2f%s/%6.2f%s" % (incl, "<" if incl < peer["inclination"][t] else " ",
                                              head, "<" if head < peer["heading"][t] else " "))
        print("   %-36s %s   %7.2f/%-7.2f" % (trial, " ".join("%17s" % c for c in cells),
                                              peer["inclination"][t], peer["heading"][t]))
    vqf_incl, vqf_head = np.mean(peer["inclination"]), np.mean(peer["heading"])
    means = " ".join("%17s" % ("%6.3f /%6.3f " % tuple(np.mean([v[:2] for v in held_out[n]], axis=0)))
                     for n in names)
    print("   %-36s %s   %7.3f/%-7.3f" % ("mean", means, vqf_incl, vqf_head))
    for n in names:
        incl = [v[0] for v in held_out[n]]
        head = [v[1] for v in held_out[n]]
        print("   %s (leave-one-out) inclination %s, heading %s" % (n, _spread(incl), _spread(head)))
        print("      ratio %s / %s: inclination %.3f, heading %.3f; wins %d/%d trials in inclination, "
              "%d/%d in heading" % (
            n, PEER, np.mean(incl) / vqf_incl, np.mean(head) / vqf_head,
            sum(a < b for a, b in zip(incl, peer["inclination"])), len(incl),
            sum(a < b for a, b in zip(head, peer["heading"])), len(head)))
    print("   %s (defaults)       inclination %s, heading %s" % (PEER, _spread(peer["inclination"]),
                                                                   _spread(peer["heading"])))
    out = {PEER: {"trials": [{"trial": trial, "inclination": peer["inclination"][t],
                              "heading": peer["heading"][t]} for t, trial in enumerate(trial_names)],
                  "mean": {"inclination": vqf_incl, "heading": vqf_head},
                  "std": {"inclination": float(np.std(peer["inclination"])),
                          "heading": float(np.std(peer["heading"]))}}}
    for n in names:
        rows = []
        for t, trial in enumerate(trial_names):
            incl, head, chosen = held_out[n][t]
            rows.append({"trial": trial, "chosen": chosen, "inclination": incl, "heading": head,
                         "peer_inclination": peer["inclination"][t], "peer_heading": peer["heading"][t],
                         "wins_inclination": incl < peer["inclination"][t],
                         "wins_heading": head < peer["heading"][t]})
        incl = float(np.mean([r["inclination"] for r in rows]))
        head = float(np.mean([r["heading"] for r in rows]))
        worst = max(rows, key=lambda r: r["inclination"] + r["heading"])
        picked = [r["chosen"] for r in rows]
        out[n] = {"grid": {k: list(v) for k, v in TUNING[n].items()}, "trials": rows,
                  "mean": {"inclination": incl, "heading": head},
                  "std": {"inclination": float(np.std([r["inclination"] for r in rows])),
                          "heading": float(np.std([r["heading"] for r in rows]))},
                  "worst": worst, "chosen_for_every_trial": picked[0] if picked.count(picked[0]) == len(
                      picked) else None,
                  "peer_mean": {"inclination": vqf_incl, "heading": vqf_head},
                  "ratio": {"inclination": incl / vqf_incl, "heading": head / vqf_head},
                  "wins": {"inclination": sum(r["wins_inclination"] for r in rows),
                           "heading": sum(r["wins_heading"] for r in rows)}}
    return out
