"""`sbmb identify` end to end on the simulated board: the JSON document, IDENTIFIED.toml usable as
--config, its gains file, the plot; bad input is one clear line."""

import io
import json
import os
import sys

import pytest

from sbmb.cli import main
from sbmb.control.gains import check_gains, load_gains
from sbmb.errors import ConfigError
from sbmb.identify.bikefile import render
from sbmb.params import DEFAULT_CONFIG, load_params

from identify_bikes import TRUE_CHANGES

KEYS = {"A", "B", "std_A", "std_B", "parameters", "fit", "experiments"}


@pytest.fixture(scope="module")
def true_toml(tmp_path_factory):
    path = tmp_path_factory.mktemp("truth") / "TRUE.toml"
    values = {tuple(k.split("__")): v for k, v in TRUE_CHANGES.items()}
    path.write_text(render(open(DEFAULT_CONFIG).read(), values, {}, [], {}))
    return str(path)


def test_identify_writes_a_bike_file_its_gains_and_the_json(true_toml, tmp_path, capsys):
    out = str(tmp_path / "mine.toml")
    code = main(["identify", "--board", "sim", "--plant-config", true_toml, "--encoder", "--out", out,
                 "--json",
                 "--plot", "--spin-s", "6", "--coast-s", "8", "--balance-s", "12", "--sweep-s", "10",
                 "--drops", "1", "--seed", "5"])
    assert code == 0
    doc = json.loads(capsys.readouterr().out)
    assert set(doc) == KEYS
    assert len(doc["A"]) == 3 and all(len(row) == 3 for row in doc["A"]) and len(doc["B"]) == 3
    assert doc["A"][0] == [0.0, 1.0, 0.0] and doc["A"][2][0] == -doc["A"][1][0] and doc["B"][0] == 0.0
    assert doc["std_A"][1][0] > 0.0 and doc["std_B"][2] > 0.0
    params = doc["parameters"]
    assert {"lean_a_per_s2", "wheel_to_lean_inertia", "wheel_gain_rad_s2_per_v", "wheel_damping_per_s",
            "static_friction_rad_s2", "input_delay_s"} <= set(params)
    assert (params["lean_a_per_s2"]["value"] == pytest.approx(doc["A"][1][0])
            and params["lean_a_per_s2"]["identified"])
    fit = doc["fit"]
    assert fit["input_voltage"] == "measured" and set(fit["cross_validation"]) == {"identified", "believed"}
    assert (fit["cross_validation"]["identified"]["gyro_rad_s"]
            < fit["cross_validation"]["believed"]["gyro_rad_s"])
    assert any("inductance" in text for text in fit["not_separable"])
    assert [e["kind"] for e in doc["experiments"]] == ["wheel", "balance", "drop", "locked-drop"]
    assert [p["name"] for p in doc["experiments"][1]["phases"]] == ["settle", "prbs", "sweep", "chirp"]
    entries = fit["entries"]
    assert set(entries) == {"A21", "A23", "A31", "A33", "B2", "B3"} and fit["interval_sigmas"] == 3.0
    assert (entries["A21"]["value"] == pytest.approx(doc["A"][1][0])
            and entries["B3"]["value"] == pytest.approx(doc["B"][2]))
    low, high = entries["B2"]["interval"]
    assert low < entries["B2"]["value"] < high and entries["B2"]["identified"]
    assert (fit["not_identified"] == []
            and params["lean_a_per_s2"]["interval"][0] < params["lean_a_per_s2"]["value"])
    assert fit["config"] == out and fit["gains"] == str(tmp_path / "mine.gains.json")
    assert os.path.getsize(str(tmp_path / "mine.png")) > 10000
    identified = load_params(out)
    gains = load_gains(fit["gains"])
    check_gains(gains, identified, fit["gains"])  # designed for the identified bike ...
    with pytest.raises(ConfigError, match="gains designed for another bike"):
        check_gains(gains, load_params(), fit["gains"])  # ... and refused for the believed one
    assert (main(["sim", "--config", out, "--duration", "2", "--push", "0", "--no-plot", "--out",
                  str(tmp_path / "sim")]) == 0)


@pytest.mark.parametrize("args, message", [
    (["--board", "pi", "--plant-config", "x.toml"],
     "--plant-config and --encoder describe the simulated bike"),
    (["--amplitude", "5"], "--amplitude 5 deg: expected more than 0 and at most 3 deg"),
    (["--board", "pi", "--input-voltage", "measured"], "cannot measure its motor's voltage"),
    (["--out", "/proc/sbmb/mine.toml"], "/proc/sbmb/mine.toml: cannot write there"),
    (["--out", "{tmp}/x.toml", "--plot", "{tmp}/no/such/p.png"], "p.png: cannot write there"),
])
def test_bad_options_are_one_clear_line(args, message, capsys, tmp_path):
    assert main(["identify"] + [a.replace("{tmp}", str(tmp_path)) for a in args]) == 2
    err = capsys.readouterr().err
    assert message in err and "Traceback" not in err and len(err.strip().splitlines()) == 1


@pytest.mark.parametrize("args, message", [
    (["--drops", "11"], "argument --drops: expected a whole number from 0 to 10, got '11'"),
    (["--sweep-s", "-1"], "argument --sweep-s: expected a time of 0 ... 1e+06 s, got -1"),
])
def test_bad_numbers_are_argparses_usage_and_one_error_line(args, message, capsys):
    with pytest.raises(SystemExit) as done:
        main(["identify"] + args)
    err = capsys.readouterr().err
    assert done.value.code == 2 and "Traceback" not in err
    assert err.strip().splitlines()[-1] == "sbmb identify: error: " + message


def test_on_a_real_board_it_waits_for_the_user_and_models_the_input(tmp_path, capsys, monkeypatch):
    """A board that is not the simulated bike (here a stand of our own, the simulation behind it): the
    wheel experiment needs an encoder it has not, each experiment waits for Enter (--yes: not), and the
    fit's input is the PWM through the configured driver model."""
    board = tmp_path / "stand.toml"
    board.write_text('name = "stand"\nfactory = "sbmb.sim.board:open_sim_board"\n[sim]\nhold_s = '
                     '1.0\nlean_deg = 1.0\n')
    argv = ["identify", "--board", str(board), "--out", str(tmp_path / "mine.toml"), "--balance-s", "8",
            "--sweep-s", "0", "--drops", "0"]
    monkeypatch.setattr(sys, "stdin", io.StringIO(""))
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert "Hold the bike upright" in err and "run sbmb identify in a terminal, or pass --yes" in err
    assert not os.path.exists(tmp_path / "mine.toml")
    assert main(argv + ["--yes", "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["fit"]["input_voltage"] == "model"
    wheel, balance = doc["experiments"]
    assert wheel["note"].startswith("skipped: the board has no wheel encoder") and wheel["samples"] == 0
    assert balance["stop_reason"] == "experiment complete"
    notes = doc["fit"]["notes"]
    assert any("no wheel encoder" in n for n in notes)
    assert (any("not identified without the sweep" in n for n in notes)
            and any("without drops" in n for n in notes))
    # balancing alone: r and D not identified, their intervals at least the prior's (100 % of the belief)
    assert doc["fit"]["not_identified"] == ["wheel_to_lean_inertia", "wheel_damping_per_s"]
    for name in doc["fit"]["not_identified"]:
        assert doc["parameters"][name]["std"] >= doc["parameters"][name]["believed"] * (1 - 1e-9)
    load_params(str(tmp_path / "mine.toml"))
