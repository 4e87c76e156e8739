"""The benchmark's metrics and the peers' frame mappings."""

import math

import numpy as np
import pytest

from fusion_data import dataset
from sbmb.bench import fusion, fusion_metrics, fusion_peers
from sbmb.fusion import quaternion as quat


def test_metrics_split_inclination_and_heading_and_remove_the_heading_offset():
    rng = np.random.default_rng(0)
    truth = np.array([quat.normalize(tuple(q)) for q in rng.normal(size=(200, 4))])
    heading_offset = np.array(quat.from_rotation_vector(0.0, 0.0, 0.3))  # world z: a reference-frame offset
    tilt = np.array(quat.from_rotation_vector(math.radians(3.0), 0.0, 0.0))  # world x: an inclination error
    est = fusion_metrics.quat_multiply(np.tile(heading_offset, (200, 1)), truth)
    err = fusion_metrics.errors(est, truth, np.ones(200, bool))  # degrees; acos near 1 limits to ~1e-6
    assert err["heading"] < 1e-5 and err["inclination"] < 1e-5
    est = fusion_metrics.quat_multiply(np.tile(tilt, (200, 1)), truth)
    err = fusion_metrics.errors(est, truth, np.ones(200, bool))
    assert abs(err["inclination"] - 3.0) < 1e-9 and err["heading"] < 1e-5


@pytest.mark.parametrize("run", [
    lambda d: fusion_peers.run_vqf(d, True),
    lambda d: fusion_peers.run_imufusion(d, True),
    lambda d: fusion_peers.run_ahrs(d, "ekf", False),
], ids=["vqf", "imufusion", "ahrs-ekf"])
def test_peer_frame_mappings_on_noise_free_rotation(run):
    data = dataset("rotation3d", 100.0, noise=False, moving=False, duration_s=8.0)
    q, _ = run(data)
    err = fusion_metrics.errors(q, data["quat"], data["t"] >= 2.0)
    assert err["inclination"] < 0.5 and err["heading"] < 0.5  # a wrong mapping is tens of degrees


def test_bench_skips_broad_with_a_clear_message(tmp_path, capsys):
    fusion.run_broad(str(tmp_path))
    assert "BROAD skipped: no trials in %s" % tmp_path in capsys.readouterr().out
