"""The benchmark's metrics (BROAD's definitions), the peers' frame mappings, and the bench's messages."""

import json
import math
import os

import numpy as np
import pytest

from fusion_data import dataset
from numbers_close import assert_close
from benchmarks import fusion_peers
from sbmb.sim import fusion_metrics, quat_np
from sbmb.cli import main
from sbmb.fusion import quaternion as quat


def test_metrics_are_broads_no_heading_offset_removed():
    rng = np.random.default_rng(0)
    truth = np.array([quat.normalize(tuple(q)) for q in rng.normal(size=(200, 4))])
    heading_offset = np.array(quat.from_rotation_vector(0.0, 0.0, 0.3))  # about the world's vertical
    tilt = np.array(quat.from_rotation_vector(math.radians(3.0), 0.0, 0.0))  # world x: an inclination error
    est = quat_np.multiply(heading_offset, truth)
    err = fusion_metrics.errors(est, truth, np.ones(200, bool))  # degrees; acos near 1 limits to ~1e-6
    assert err["heading"] == pytest.approx(math.degrees(0.3), abs=1e-9) and err["inclination"] < 1e-5
    assert err["total"] == pytest.approx(math.degrees(0.3), abs=1e-6)
    est = quat_np.multiply(tilt, truth)
    err = fusion_metrics.errors(est, truth, np.ones(200, bool))
    assert abs(err["inclination"] - 3.0) < 1e-9 and err["heading"] < 1e-5


def test_metrics_count_only_masked_rows_and_skip_unseen_truth():
    truth = np.tile([1.0, 0.0, 0.0, 0.0], (10, 1))
    est = truth.copy()
    est[:5] = quat.from_rotation_vector(0.0, 0.0, 0.1)  # heading error only in the first half
    truth[7] = np.nan  # markers not seen
    mask = np.arange(10) >= 2
    err = fusion_metrics.errors(est, truth, mask)
    # rows 2..9 count, row 7 drops out: 3 of 7 rows have 0.1 rad
    assert err["heading"] == pytest.approx(math.degrees(0.1) * math.sqrt(3 / 7), rel=1e-9)


@pytest.mark.parametrize("label",
                         ["vqf 9D", "imufusion 9D", "ahrs EKF 9D", "ahrs Madgwick 9D", "ahrs Mahony 6D"])
def test_peer_frame_mappings_on_noise_free_rotation(label):
    data = dataset("rotation3d", 100.0, noise=False, moving=False, duration_s=8.0)
    prepare = dict((p[0], p[2]) for p in fusion_peers.PEERS)[label]
    q, us = fusion_peers.run(prepare, data)
    err = fusion_metrics.errors(q, data["quat"], data["t"] >= 2.0)
    assert err["inclination"] < 1.0 and us > 0  # a wrong mapping is tens of degrees
    if "9D" in label:
        assert err["heading"] < 5.0


def test_bench_without_broad_data_says_where_it_looked(tmp_path, capsys):
    assert main(["bench", "fusion", "--data", str(tmp_path)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and str(tmp_path) in err and "SBMB_BROAD_DIR" in err


def test_bench_without_the_peers_says_what_to_install(monkeypatch, capsys):
    import importlib.util
    real = importlib.util.find_spec
    monkeypatch.setattr(importlib.util, "find_spec", lambda name,
                        *a: None if name == "vqf" else real(name, *a))
    assert main(["bench", "fusion", "--quick"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "vqf" in err and "pip install" in err


def test_leave_one_out_never_picks_with_the_held_out_trial():
    """Config 1 is far better on trial 2, a little worse on the others. Scoring trial 2 uses config 0,
    chosen on the others without it; every other trial, with trial 2 among its training set, gets
    config 1 (the mean there favours it)."""
    from benchmarks.fusion_broad import leave_one_out
    totals = [[1.0, 1.0, 9.0, 1.0], [1.5, 1.5, 0.1, 1.5]]
    scores = [[{"total": v, "tag": (c, t)} for t, v in enumerate(row)] for c, row in enumerate(totals)]
    picks = leave_one_out(scores)
    assert [(held, best) for held, best, _ in picks] == [(0, 1), (1, 1), (2, 0), (3, 1)]
    assert [err["tag"] for _, _, err in picks] == [(1, 0), (1, 1), (0, 2), (1, 3)]


def test_find_folder_uses_the_option_then_the_environment(tmp_path, monkeypatch):
    from sbmb import broad
    from sbmb.errors import UserError
    (tmp_path / (broad.TRIALS[0] + ".mat")).write_bytes(b"")
    assert broad.find_folder(str(tmp_path)) == str(tmp_path)
    monkeypatch.setenv(broad.ENV, str(tmp_path))
    assert broad.find_folder(None) == str(tmp_path)
    monkeypatch.setenv(broad.ENV, str(tmp_path / "none"))
    with pytest.raises(UserError, match="SBMB_BROAD_DIR"):
        broad.find_folder(None)


def test_broad_only_without_broad_is_refused_in_one_line(capsys):
    assert main(["bench", "fusion", "--broad-only", "--quick"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "--broad-only" in err


def test_the_comparison_marks_wins_per_trial_and_means_over_the_held_out_trials(capsys):
    from benchmarks.fusion_broad import print_comparison
    held_out = {"inertial9": [(0.5, 3.0, {"acc_tau": 3.0}), (1.0, 1.0, {"acc_tau": 2.5})]}
    peer = {"inclination": [0.6, 0.9], "heading": [2.0, 2.0]}
    out = print_comparison(["a", "b"], held_out, peer)["inertial9"]
    assert ([(r["wins_inclination"],
              r["wins_heading"]) for r in out["trials"]] == [(True, False), (False, True)])
    assert out["wins"] == {"inclination": 1, "heading": 1} and out["trials"][1]["chosen"] == {"acc_tau": 2.5}
    assert abs(out["peer_mean"]["inclination"] - 0.75) < 1e-12
    assert abs(out["mean"]["inclination"] - 0.75) < 1e-12 and abs(out["ratio"]["heading"] - 1.0) < 1e-12
    assert "0.50</  3.00 " in capsys.readouterr().out


def test_json_is_the_tables_figures_alone_on_stdout(monkeypatch, capsys):
    """--json: stdout is one JSON document with every estimator's figures (ours, the peers, the bike filter
    with each speed); the tables go to stderr."""
    from benchmarks import fusion

    monkeypatch.setattr(fusion, "SETTLE_S", 1.0)
    monkeypatch.setattr(fusion, "cost_table", lambda seconds: {"ahrs9": 1.0})
    real = fusion.synthetic_imu.make_dataset
    monkeypatch.setattr(fusion.synthetic_imu, "make_dataset",
                        lambda name, rate, duration_s=None, **kw: real(name, rate, duration_s=3.0, **kw))
    assert main(["bench", "fusion", "--json", "--quick"]) == 0
    captured = capsys.readouterr()
    figures = json.loads(captured.out)
    ride = figures["ride"]["100 Hz"]["estimators"]
    assert {"ahrs9", "vqf 9D", "ahrs EKF 9D", "bike, speed encoder", "bike, speed none"} <= set(ride)
    assert ride["ahrs9"]["ours"] and not ride["vqf 9D"]["ours"] and ride["ahrs6"]["heading"] is None
    assert ride["vqf 9D"]["heading"] == ride["vqf 9D"]["heading"] > 0.0  # a number, not NaN
    speeds = figures["ride"]["100 Hz"]["bike_speeds"]
    assert [row["speed"] for row in speeds] == [label for label, _, _ in fusion.RIDE_SPEEDS]
    assert speeds[0]["roll"] == ride["bike, speed encoder"]["roll"]
    assert "magnet 100 Hz" in figures["sets"] and figures["broad"] is None
    assert "synthetic bike ride" in captured.err


def test_refinements_go_halfway_to_each_neighbour_and_a_step_beyond_an_edge_in_every_combination():
    from benchmarks.fusion_broad import refinements
    grid = {"a": (2.0, 4.0, 8.0), "b": (1.0, 3.0)}
    near = refinements(grid, {"a": 8.0, "b": 1.0})
    assert len(near) == 8 and {"a": 8.0, "b": 1.0} not in near
    assert ({(c["a"], c["b"]) for c in near}
            == {(a, b) for a in (5.66, 8.0, 16.0) for b in (0.333, 1.0, 1.73)} - {(8.0, 1.0)})


def test_two_stage_tuning_refines_past_the_edge_and_never_looks_at_the_held_out_trial():
    """Trials 1-3 are best at a = 15 (off the coarse grid's top, 8): their folds' refinement reaches 16.
    Trial 0 is best at a = 2; whatever its scores, the fold that holds it out picks as before."""
    from benchmarks.fusion_broad import tune_leave_one_out

    def run(best_of_trial_0):
        def score_all(configs):
            best = (best_of_trial_0, 15.0, 15.0, 15.0)
            return [[{"total": abs(c["a"] - b), "tag": (c["a"], t)} for t, b in enumerate(best)]
                    for c in configs]
        configs, picks, coarse, _ = tune_leave_one_out({"a": (2.0, 4.0, 8.0)}, score_all)
        return [configs[best]["a"] for _, best, _ in picks], [configs[c]["a"] for c in coarse], picks

    chosen, coarse, picks = run(2.0)
    assert coarse == [8.0, 8.0, 8.0, 8.0] and chosen == [16.0, 16.0, 16.0, 16.0]
    assert picks[0][2]["tag"] == (16.0, 0)  # the held-out trial scored with its fold's pick
    for other in (15.0, 1000.0, -1000.0):
        assert run(other)[0][0] == 16.0


def test_the_defaults_pick_is_the_two_stages_on_all_trials_scoring_each_config_once():
    """On all four trials the coarse pick is a = 4 (mean 2.5), its refinement 5.66 beats it (2.125).
    a = 16, a refinement only the fold without trial 0 tried (from its coarse pick 8), is better
    still on all four (2.0) but lies outside the all-trials search: the pick stays 5.66."""
    from benchmarks.fusion_broad import all_nine, tune_leave_one_out
    totals = {2.0: (5, 5, 5, 5), 4.0: (1, 3, 3, 3), 8.0: (9, 2, 2, 2), 2.83: (5, 5, 5, 5),
              5.66: (1, 2.5, 2.5, 2.5), 16.0: (8, 0, 0, 0)}
    scored = []

    def score_all(configs):
        scored.extend(c["a"] for c in configs)
        return [[{"total": v, "inclination": v / 2, "heading": t} for t, v in enumerate(totals[c["a"]])]
                for c in configs]

    configs, picks, coarse, (best, coarse_all, errors) = tune_leave_one_out({"a": (2.0, 4.0, 8.0)},
                                                                              score_all)
    assert [configs[b]["a"] for _, b, _ in picks] == [16.0, 5.66, 5.66, 5.66]
    assert configs[coarse_all]["a"] == 4.0 and configs[best]["a"] == 5.66
    assert [e["total"] for e in errors] == [1, 2.5, 2.5, 2.5]
    assert sorted(scored) == sorted(totals)  # each config scored once: shared by the folds and all trials
    chosen = all_nine(["w", "x", "y", "z"], configs[best], configs[coarse_all], errors)
    assert chosen["chosen"] == {"a": 5.66} and chosen["coarse_pick"] == {"a": 4.0}
    assert abs(chosen["inclination"] - 1.0625) < 1e-12 and abs(chosen["heading"] - 1.5) < 1e-12
    assert [t["trial"] for t in chosen["trials"]] == ["w", "x", "y", "z"]


@pytest.mark.parametrize("name", ["inertial9", "inertial6"])
def test_the_shipped_defaults_are_the_recorded_all_nine_pick(name):
    """inertial9's defaults (inertial6 shares them) are what the two-stage tuning chose on all nine BROAD
    trials in the recorded figure: a default changed without re-tuning, or a re-tuning not shipped, fails."""
    from benchmarks.fusion_broad import TUNING
    from sbmb.fusion.registry import estimator_class
    repo = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
    with open(os.path.join(repo, "docs", "figures", "fusion_broad.json"), encoding="utf-8") as f:
        chosen = json.load(f)["output"]["all_nine"]["inertial9"]["chosen"]
    assert set(chosen) == set(TUNING["inertial9"])
    settings = estimator_class(name).SETTINGS
    assert_close({k: settings[k][0] for k in chosen}, chosen, rel=1e-12)
