"""apply.py under the real MicroPython unix port: loads the thesis file, applies it, refuses bad files."""

import os

from micropython_runner import ROOT, run_micropython

THESIS_FILE = os.path.join(ROOT, "src", "sbmb", "data", "thesis_calibration.json")
# as the script names it, relative to the checkout's root where it runs: one string wherever it was cloned
THESIS_IN_ROOT = os.path.relpath(THESIS_FILE, ROOT)

SCRIPT = """
from sbmb.calibration.apply import load_calibration, calibration_from_dict
from sbmb.core.messages import ImuSample
from sbmb.errors import ConfigError
cal = load_calibration(%r)
out = cal.apply(ImuSample(0.25, (0.5, -0.25, 0.125), (1.0, -2.0, 9.5), (30.0, -5.0, 40.0)))
print(repr(out.t)); print(repr(out.gyr)); print(repr(out.acc)); print(repr(out.mag))
print(cal.apply(ImuSample(0.0, (0.0, 0.0, 0.0), (0.0, 0.0, -9.81), None)).mag)
for bad in ({"format": "sbmb-calibration", "version": 7, "sensor": "s"}, [1, 2]):
    try:
        calibration_from_dict(bad, "bad.json")
    except ConfigError as exc:
        print("error:", exc)
try:
    load_calibration(%r, sensor="pi:MPU-9250")
except ConfigError as exc:
    print("error:", exc)
"""


def test_apply_under_micropython_matches_cpython():
    from sbmb.calibration.apply import load_calibration
    from sbmb.core.messages import ImuSample

    lines = run_micropython(SCRIPT % (THESIS_IN_ROOT, THESIS_IN_ROOT)).splitlines()
    cal = load_calibration(THESIS_FILE)
    out = cal.apply(ImuSample(0.25, (0.5, -0.25, 0.125), (1.0, -2.0, 9.5), (30.0, -5.0, 40.0)))
    assert float(lines[0]) == 0.25
    assert eval(lines[1]) == out.gyr
    assert eval(lines[2]) == out.acc        # same operations in the same order: the same doubles
    assert eval(lines[3]) == out.mag
    assert lines[4] == "None"
    assert lines[5] == "error: bad.json: calibration file version 7 is unknown; this sbmb reads version 1"
    assert lines[6] == "error: bad.json: expected a JSON object at the top level"
    assert (lines[7].startswith("error: ")
            and "is for sensor 'thesis:MPU-9250', not for 'pi:MPU-9250'" in lines[7])
