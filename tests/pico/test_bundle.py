"""`sbmb pico bundle`: the folder a Pico needs, every input checked on the desk."""

import json
import os

import pytest

from sbmb.boards import board_path
from sbmb.cli import main
from sbmb.pico.bundle import runtime_modules, write_bundle


def test_bundle_holds_main_the_checked_files_and_the_runtime_as_mpy(tmp_path, capsys):
    out = tmp_path / "bundle"
    assert main(["pico", "bundle", "--out", str(out)]) == 0
    names = sorted(os.listdir(out))
    assert names == ["bike.json", "board.json", "gains.json", "lib", "main.py", "run.json"]
    assert "sbmb.pico.runtime" in (out / "main.py").read_text()
    run = json.loads((out / "run.json").read_text())
    assert run == {"controller": "lqr-fast", "filter": "kalman2", "duration_s": None}  # no test stand: X arms
    mpy = [os.path.join(d, f) for d, _, fs in os.walk(out / "lib") for f in fs]
    assert len(mpy) == len(runtime_modules(("sbmb.pico.runtime", "sbmb.fusion.kalman2")))
    for path in mpy:
        with open(path, "rb") as f:
            head = f.read(4)
        assert head[:2] == b"M\x06"  # .mpy version 6: what MicroPython 1.28 loads
        assert head[2] >> 2 in (0, 4)  # bytecode only, or native code for armv6m (the RP2040's Cortex-M0+)
    assert "bytes" in capsys.readouterr().out


def test_runtime_closure_has_the_loop_and_not_the_design_code():
    modules = runtime_modules(("sbmb.pico.runtime", "sbmb.fusion.kalman2"))
    for needed in ("sbmb.core.balance", "sbmb.core.supervisor", "sbmb.hal.mpu9250", "sbmb.hal.bluetooth",
                   "sbmb.control.gains", "sbmb.fusion.kalman2", "sbmb.hal.machine_io"):
        assert needed in modules
    for offline in ("sbmb.control.gain_design", "sbmb.params", "sbmb.sim.board", "sbmb.fusion.ahrs"):
        assert offline not in modules


SHIPPED_GAINS = os.path.join(os.path.dirname(__file__), "..", "..", "src", "sbmb", "data", "gains",
                             "bike.json")


def test_the_bundle_runs_the_board_files_loop_rate_with_gains_and_imu_rate_for_it(tmp_path):
    from sbmb.pico.rate import read_board

    out = tmp_path / "bundle"
    write_bundle(str(out))
    _config, shipped, rate = read_board("pico")
    assert rate < 100.0  # what the Pico holds, not the Pi's 100 Hz
    assert json.loads((out / "bike.json").read_text())["sections"]["loop"]["rate_hz"] == rate
    assert json.loads((out / "gains.json").read_text())["model"]["loop.rate_hz"] == rate
    board = json.loads((out / "board.json").read_text())
    assert "loop" not in board  # the rate reaches the Pico in bike.json only
    assert board["imu"]["sample_rate_hz"] <= 4 * rate < shipped["imu"]["sample_rate_hz"]
    assert 1000 % board["imu"]["sample_rate_hz"] == 0  # 1 kHz / SMPLRT_DIV


def test_a_copy_of_the_board_file_and_rate_hz_choose_another_rate(tmp_path):
    board = tmp_path / "my-pico.toml"
    board.write_text(open(board_path("pico")).read().replace("\nrate_hz = 20\n", "\nrate_hz = 100\n"))
    write_bundle(str(tmp_path / "a"), board=str(board))  # the shipped gains are the 100 Hz loop's
    assert json.loads((tmp_path / "a" / "board.json").read_text())["imu"]["sample_rate_hz"] == 200
    assert json.loads((tmp_path / "a" / "gains.json").read_text()) == json.load(open(SHIPPED_GAINS))
    write_bundle(str(tmp_path / "b"), gains=SHIPPED_GAINS, rate_hz=100)
    assert json.loads((tmp_path / "b" / "bike.json").read_text())["sections"]["loop"]["rate_hz"] == 100.0


def test_gains_designed_for_another_rate_are_refused_with_one_line_naming_both(tmp_path, capsys):
    assert main(["pico", "bundle", "--out", str(tmp_path / "b"), "--gains", SHIPPED_GAINS]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "designed for a 100 Hz loop, the Pico runs 20 Hz ([loop] rate_hz in " in err[0]
    assert main(["pico", "bundle", "--out", str(tmp_path / "b"), "--gains", SHIPPED_GAINS, "--rate-hz",
                 "25"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "designed for a 100 Hz loop, the Pico runs 25 Hz (--rate-hz)" in err[0]
    assert not os.path.exists(tmp_path / "b")


def test_gains_from_design_at_the_picos_rate_are_the_ones_the_bundle_designs(tmp_path, capsys):
    from numbers_close import assert_close

    path = tmp_path / "g20.json"
    assert main(["design", "--rate-hz", "20", "--out", str(path)]) == 0
    write_bundle(str(tmp_path / "a"), gains=str(path))  # accepted: designed for the board file's rate
    write_bundle(str(tmp_path / "b"))
    ours, own = (json.loads((tmp_path / d / "gains.json").read_text()) for d in "ab")
    assert ours["model"]["loop.rate_hz"] == 20.0
    assert_close(ours, own, rel=1e-9)


def test_a_gains_file_for_another_bike_is_refused_with_one_line(tmp_path, capsys):
    gains = json.load(open(SHIPPED_GAINS))
    gains["model"]["bike.m1_kg"] = 9.0
    bad = tmp_path / "gains.json"
    bad.write_text(json.dumps(gains))
    assert main(["pico", "bundle", "--out", str(tmp_path / "b"), "--gains", str(bad), "--rate-hz",
                 "100"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "bike.m1_kg" in err[0]


@pytest.mark.parametrize("loop, word", [("rate_hz = 0", "[loop] rate_hz"), ("hz = 20", "unknown key 'hz'")])
def test_a_bad_loop_section_is_refused_naming_the_file_and_key(tmp_path, capsys, loop, word):
    board = tmp_path / "my-pico.toml"
    board.write_text(open(board_path("pico")).read().replace("\nrate_hz = 20\n", "\n%s\n" % loop))
    assert main(["pico", "bundle", "--out", str(tmp_path / "b"), "--board", str(board)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and str(board) in err[0] and word in err[0]


def test_a_pin_used_twice_is_refused_naming_both(tmp_path, capsys):
    board = tmp_path / "my-pico.toml"
    board.write_text('name = "pico"\nfactory = "sbmb.hal.pico_board:open_pico_board"\n[wheel_motor]\nin1_pin '
                     '= 4\n')
    assert main(["pico", "bundle", "--out", str(tmp_path / "b"), "--board", str(board)]) == 2
    err = capsys.readouterr().err
    assert "[wheel_motor] in1_pin = 4 is already [i2c] sda_pin" in err


def test_a_board_that_is_not_a_pico_is_refused(tmp_path):
    from sbmb.errors import UserError

    with pytest.raises(UserError, match="not a pico board"):
        write_bundle(str(tmp_path / "b"), board="pi")


def _numbers(estimator):
    """The estimator's state: its attributes that are numbers or sequences of numbers."""
    return dict((k, v) for k, v in vars(estimator).items()
                if isinstance(v, (int, float)) or isinstance(v, (tuple, list))
                and all(isinstance(x, (int, float)) for x in v))


def _after_100_samples(name, params, mag):
    import random

    from sbmb.fusion.sources import make_bike_estimator

    estimator, rnd = make_bike_estimator(name, params), random.Random(1)
    for _ in range(100):
        estimator.update((rnd.gauss(0, 0.1), rnd.gauss(0, 0.1), rnd.gauss(0, 0.1)),
                         (rnd.gauss(0, 0.3), rnd.gauss(0, 0.3), -9.81 + rnd.gauss(0, 0.3)), mag, 0.01, 0.5)
    return _numbers(estimator)


def test_the_magnetometer_is_off_only_for_estimators_that_never_read_it(tmp_path):
    from sbmb.params import load_params
    from sbmb.pico.bundle import MAG_FREE

    params = load_params(None)
    mags = ((20.0, 5.0, -40.0), (-30.0, 10.0, 35.0), None)
    for name in MAG_FREE:  # the same state whatever the magnetometer says, or with none
        states = [_after_100_samples(name, params, mag) for mag in mags]
        assert states[0] and states[0] == states[1] == states[2], name
    states = [_after_100_samples("ahrs9", params, mag) for mag in mags]  # the comparison sees a reader
    assert states[0] != states[1]
    for estimator, mag in (("kalman2", False), ("bike", True)):
        folder = tmp_path / estimator
        write_bundle(str(folder), estimator=estimator)
        board = json.loads((folder / "board.json").read_text())
        assert board["imu"]["mag"] is mag, estimator
