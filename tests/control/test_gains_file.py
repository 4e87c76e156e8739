"""The gains file: designed offline, shipped for the default bike, refused for another model."""

import json
import subprocess
import sys

import pytest

from sbmb.cli import main
from sbmb.control.gain_design import design_gains
from sbmb.control.gains import SHIPPED_GAINS, check_gains, gains_for_run, load_gains
from sbmb.errors import ConfigError
from sbmb.params import load_params

from numbers_close import assert_close

OFFLINE_STACK = ("numpy", "scipy", "matplotlib", "control", "filterpy")


def test_shipped_gains_are_the_default_bikes_current_design():
    """Fails when bike.toml or the design changed without tools/design-default-gains.sh."""
    params = load_params()
    shipped = load_gains(SHIPPED_GAINS)
    check_gains(shipped, params, SHIPPED_GAINS)
    assert_close(shipped, design_gains(params), rel=1e-9)


def test_gains_for_another_model_are_refused_naming_the_value(tmp_path):
    params = load_params()
    other = params.replace(motor__stall_torque_kg_cm=1.2)
    with pytest.raises(ConfigError, match=r"gains designed for another bike \(motor.stall_torque_kg_cm = 0.8 "
                       r"there, 1.2 in"):
        gains_for_run(other)
    path = tmp_path / "other.json"
    assert main(["design", "--out", str(path)]) == 0
    gains_for_run(params, str(path))  # the same model: accepted
    with pytest.raises(ConfigError, match="sbmb design --config"):
        gains_for_run(other, str(path))


def test_a_changed_loop_rate_is_another_model():
    params = load_params()
    with pytest.raises(ConfigError, match="loop.rate_hz = 100.0 there, 200.0"):
        check_gains(load_gains(SHIPPED_GAINS), params.replace(loop__rate_hz=200.0), SHIPPED_GAINS)
    # no model change
    check_gains(load_gains(SHIPPED_GAINS), params.replace(loop__calibration_s=2.0), SHIPPED_GAINS)


def test_design_writes_a_file_run_accepts(tmp_path, capsys):
    out = tmp_path / "g.json"
    assert main(["design", "--out", str(out), "--json"]) == 0
    printed = json.loads(capsys.readouterr().out)
    assert load_gains(str(out)) == printed
    assert printed["lqr_discrete"] == pytest.approx(load_gains(SHIPPED_GAINS)["lqr_discrete"], rel=1e-9)


def test_run_balances_the_sim_board_with_the_offline_stack_unimportable(tmp_path):
    """The bike's runtime: numpy, scipy, matplotlib, python-control and filterpy blocked at import."""
    script = ("import sys\n"
              "for name in %r:\n    sys.modules[name] = None\n"
              "from sbmb.cli import main\n"
              "sys.exit(main(['run', '--board', 'sim', '--duration', '2', '--log', %r]))\n"
              % (OFFLINE_STACK, str(tmp_path / "run.csv")))
    r = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    assert "duration reached" in r.stdout
    rows = (tmp_path / "run.csv").read_text().splitlines()
    assert len(rows) > 250 and rows[-1].split(",")[1] == "armed"
