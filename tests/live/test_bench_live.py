"""`sbmb bench live` runs end to end (shortest phases, websockets clients) and prints every figure; the
figures themselves are the benchmark's business, not the test's."""

import json
import os
import re
import subprocess
import sys


def test_bench_live_prints_every_figure(tmp_path):
    sbmb = os.path.join(os.path.dirname(sys.executable), "sbmb")
    argv = [sbmb, "bench", "live", "--client", "websockets", "--clients", "0,1,3", "--pairs", "1", "--phase",
            "2", "--round-trips", "3"]
    out = subprocess.run(argv, capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    text = out.stdout
    for pattern in (r"\n0\s+\d+\s+\d+\s+\d+\s+\d+\s+\d+\.\d ms\s+1\.00 ",
                    r"\n1\s+\d+(\s+\d+){3}\s+\d+\.\d ms",
                    r"\n3\s+\d+(\s+\d+){3}\s+\d+\.\d ms\s+\d+\.\d\d\s+\d+\.\d%\s+\d+\.\d%\s+\d+\.\d",
                    r"longest gap with 3 clients: \d+\.\d ms \(target < 50 ms: (met|NOT met)\)",
                    r"WebSocket link: \d+\.\d kB/s with one client, 25 rows/s sent",
                    r"direct value \(balance\.target_deg\)\s+\d+\.\d\d",
                    r"LQR weight \(lqr\.q_lean, redesign\)\s+\d+\.\d\d"):
        assert re.search(pattern, text), (pattern, text)
    out = subprocess.run(argv + ["--json"], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    figures = json.loads(out.stdout)
    assert set(figures["clients"]) == {"0", "1", "3"}
    assert set(figures["clients"]["3"]["wall_lateness_us"]) == {"p50", "p99", "max"}
    assert figures["clients"]["3"]["rows_s_slowest_client"] > 0 and figures["most"]["clients"] == 3
