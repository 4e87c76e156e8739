import os
import subprocess
import sys

from micropython_runner import SRC, run_micropython

SCRIPT = os.path.join(os.path.dirname(os.path.abspath(__file__)), "closed_loop_script.py")


def test_loop_controllers_and_filters_run_under_micropython_as_under_cpython():
    with open(SCRIPT) as f:
        source = f.read()
    mpy = run_micropython(source).split("\n")
    cpy = subprocess.run([sys.executable, SCRIPT], capture_output=True, text=True,
                         env=dict(os.environ, PYTHONPATH=SRC), check=True).stdout.split("\n")
    assert [l.split()[:3] for l in mpy if l] == [["lqr-fast", "armed", "550"], ["pid", "armed", "550"]]
    for m_line, c_line in zip(mpy, cpy):
        m_vals, c_vals = m_line.split()[3:], c_line.split()[3:]
        for m, c in zip(m_vals, c_vals):
            assert abs(float(m) - float(c)) <= 1e-6 * max(1.0, abs(float(c))), (m_line, c_line)
    final_lean_deg = float(mpy[0].split()[3])
    assert abs(final_lean_deg) < 0.5  # the bike was balanced, released at 4 deg
