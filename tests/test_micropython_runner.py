from micropython_runner import run_micropython


def test_runner_uses_real_micropython_and_sees_src():
    out = run_micropython("import sys\nimport sbmb.core.clock as c\nprint(sys.implementation.name, "
                          "c.VirtualClock().now_us())")
    assert out.split() == ["micropython", "0"]
