"""BROAD in `sbmb bench fusion`: the nine trials scored as BROAD's evaluation does, and leave-one-out.

Scoring (sbmb.sim.fusion_metrics): inclination and heading RMS over the movement phases, no
heading offset removed, NaN truth left out; the mean over trials is BROAD's figure (vqf 0.79 / 2.30
in ../shared/data/broad/README.md).
Tuning kept apart from scoring: for each estimator of TUNING and each trial, the settings of its
grid with the lowest mean total error (BROAD's TAGP criterion) over the other eight trials are
chosen, then refined around that fold's own pick (`refinements`: per axis halfway to each neighbour
or a step beyond an edge, in every combination) on the same eight, and scored on that trial; the
nine held-out scores give the mean and spread. The same two stages on all nine trials give the
defaults' pick ("all_nine"): inertial9's shipped defaults (inertial6's too) are that pick
(tests/fusion/test_fusion_bench.py holds them to the recorded figure), so their "defaults" row on
these trials is home turf, and the leave-one-out rows estimate how they do on trials they never
saw. ahrs9's defaults are hand-tuned on these trials and the synthetic sets (also home turf); its
all-nine pick is printed, not shipped: ahrs9 is also an estimator of the simulated rides (`sbmb ride
--filter ahrs9`, the lean-error comparison of `sbmb bench ride`), and `bike` inherits its settings
but a few. vqf runs at its defaults (its author's recommendation) in the same run.
"""

import itertools
import math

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
# estimator -> the coarse grid it is tuned over, per fold (each axis in geometric steps; refined around
# each fold's pick). inertial9: the inclination's low-pass, the gyro scale/axis learning (fast turns) and
# the heading correction's time constant, the one setting that trades magnetic noise against gyro drift.
TUNING = {
    "ahrs9": {"acc_noise": (0.08, 0.16, 0.32, 0.64), "mag_noise": (1.0, 2.0, 4.0)},
    "inertial9": {"acc_tau": (2.5, 3.5, 5.0), "gyro_matrix_tau": (5.0, 10.0, 20.0),
                  "mag_tau": (9.0, 18.0, 36.0)},
}


def grid_settings(grid):
    names = sorted(grid)
    return [dict(zip(names, values)) for values in itertools.product(*(grid[n] for n in names))]


def _between(a, b):
    """The geometric midpoint of two grid values, to three significant digits."""
    return float("%.3g" % math.sqrt(a * b))


def refinements(grid, pick):
    """Settings around `pick` (a point of `grid`): every combination of, per axis, the pick's value or
    halfway (geometrically) to a neighbour, or one step beyond where the pick is at the axis's edge."""
    options = []
    names = sorted(grid)
    for name in names:
        values = sorted(grid[name])
        i = values.index(pick[name])
        near = [pick[name]]
        for j in (i - 1, i + 1):
            if len(values) < 2:
                break
            if 0 <= j < len(values):
                near.append(_between(values[i], values[j]))
            else:
                step = values[1] / values[0] if j < 0 else values[-1] / values[-2]
                near.append(float("%.3g" % (values[i] / step if j < 0 else values[i] * step)))
        options.append(near)
    return [dict(zip(names, v)) for v in itertools.product(*options) if dict(zip(names, v)) != pick]


def pick_on(scores, allowed, trials):
    """The config of `allowed` (indices into scores[config][trial]) with the lowest mean total error
    over `trials` (the first such on a tie)."""
    allowed = list(allowed)
    totals = np.array([[scores[c][t]["total"] for t in trials] for c in allowed])
    return allowed[int(np.argmin(totals.mean(axis=1)))]


def leave_one_out(scores, candidates=None):
    """scores[config][trial] = errors dict. For each trial: the config with the lowest mean total error
    over the other trials, and its errors on that trial. candidates[trial]: the config indices that
    trial's fold chooses from (default: all). Returns [(trial index, config index, errors)]."""
    n_configs, n_trials = len(scores), len(scores[0])
    out = []
    for held in range(n_trials):
        train = [t for t in range(n_trials) if t != held]
        best = pick_on(scores, range(n_configs) if candidates is None else candidates[held], train)
        out.append((held, best, scores[best][held]))
    return out


def _around(grid, configs, pick):
    """Config indices of `pick` (an index) and its refinements, the new ones appended to configs."""
    own = [pick]
    for setting in refinements(grid, configs[pick]):
        if setting not in configs:
            configs.append(setting)
        own.append(configs.index(setting))
    return own


def tune_leave_one_out(grid, score_all):
    """Two-stage tuning: each fold picks from the coarse grid on its training trials, then from that
    pick and its refinements, on the same trials; and the same two stages on all trials (the
    defaults' pick). score_all(configs) -> scores[config][trial], called for configs not yet scored.
    Returns (configs, fold picks as leave_one_out's, the folds' coarse picks' config indices,
    (all trials' pick, its coarse pick, the pick's errors per trial)), picks as config indices."""
    configs = grid_settings(grid)
    scores = score_all(configs)
    everyone = range(len(scores[0]))
    coarse = [best for _, best, _ in leave_one_out(scores)]
    coarse_all = pick_on(scores, range(len(scores)), everyone)
    candidates = [_around(grid, configs, best) for best in coarse]
    candidates_all = _around(grid, configs, coarse_all)
    scores = scores + (score_all(configs[len(scores):]) if len(configs) > len(scores) else [])
    best = pick_on(scores, candidates_all, everyone)
    return configs, leave_one_out(scores, candidates), coarse, (best, coarse_all, scores[best])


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
    """Prints the BROAD tables and returns their figures ({"defaults", "leave_one_out", "all_nine"});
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
    held_out, picks_all = {}, {}
    for name, grid in TUNING.items():
        if tuned is None or name in tuned:
            held_out[name], picks_all[name] = run_leave_one_out(paths, names, name, grid)
    defaults = {label: {"ours": v[0], "inclination": v[2]["inclination"],
                        "heading": v[2]["heading"] if v[1] else None, "us_under_load": v[3]}
                for label, v in mean.items()}
    return {"trials": names, "defaults": defaults, "peer": PEER,
            "leave_one_out": print_comparison(names, held_out, peer), "all_nine": picks_all}


def run_leave_one_out(paths, trial_names, name, grid):
    """Tunes `name` over `grid` on each fold's eight trials, scores the ninth, and on all nine (the
    defaults' pick); prints the picks. Returns ([(incl, heading, chosen settings, coarse pick)] per
    held-out trial, all_nine(...))."""
    print("\n== BROAD leave-one-out: %s tuned over %s on eight trials (lowest mean total error), then "
          "refined around each fold's pick on the same eight, scored on the ninth"
          % (name, ", ".join("%s %s" % (k, list(v)) for k, v in sorted(grid.items()))), flush=True)

    def score_all(configs):
        flat = _parallel(_score, [(name, settings, p) for settings in configs for p in paths])
        return [flat[c * len(paths):(c + 1) * len(paths)] for c in range(len(configs))]

    configs, picks, coarse, (best_all, coarse_all, errors_all) = tune_leave_one_out(grid, score_all)
    for (held, best, err), first in zip(picks, coarse):
        print("   %-36s chosen on the other eight: %s (coarse grid: %s)" % (
            trial_names[held], _settings(configs[best]), _settings(configs[first])))
    chosen = all_nine(trial_names, configs[best_all], configs[coarse_all], errors_all)
    print("   the defaults' pick, the same two stages on all %d trials: %s (coarse grid: %s); on these "
          "trials (home turf) inclination %.3f, heading %.3f" % (
              len(trial_names), _settings(chosen["chosen"]), _settings(chosen["coarse_pick"]),
              chosen["inclination"], chosen["heading"]))
    return [(err["inclination"], err["heading"], configs[best], configs[first]) for (_, best, err), first
            in zip(picks, coarse)], chosen


def all_nine(trial_names, chosen, coarse, errors):
    """The JSON of the pick on all trials: its settings, its coarse pick, its errors per trial and their
    means (home turf: chosen on these trials)."""
    return {"chosen": chosen, "coarse_pick": coarse,
            "trials": [{"trial": t, "inclination": float(e["inclination"]), "heading": float(e["heading"])}
                       for t, e in zip(trial_names, errors)],
            "inclination": float(np.mean([e["inclination"] for e in errors])),
            "heading": float(np.mean([e["heading"] for e in errors]))}


def _settings(settings):
    return ", ".join("%s=%g" % kv for kv in sorted(settings.items()))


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
            incl, head, chosen = held_out[n][t][:3]
            coarse = held_out[n][t][3] if len(held_out[n][t]) > 3 else chosen
            rows.append({"trial": trial, "chosen": chosen, "coarse_pick": coarse,
                         "inclination": incl, "heading": head,
                         "peer_inclination": peer["inclination"][t], "peer_heading": peer["heading"][t],
                         "wins_inclination": incl < peer["inclination"][t],
                         "wins_heading": head < peer["heading"][t]})
        incl = float(np.mean([r["inclination"] for r in rows]))
        head = float(np.mean([r["heading"] for r in rows]))
        worst = max(rows, key=lambda r: r["inclination"] + r["heading"])
        picked = [r["chosen"] for r in rows]
        grid = TUNING.get(n, {})
        at_edge = {k: sum(r["chosen"][k] <= min(v) or r["chosen"][k] >= max(v) for r in rows)
                   for k, v in grid.items() if k in rows[0]["chosen"]}
        out[n] = {"grid": {k: list(v) for k, v in grid.items()}, "trials": rows, "at_grid_edge": at_edge,
                  "refined": sum(r["chosen"] != r["coarse_pick"] for r in rows),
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
