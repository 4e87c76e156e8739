import json
import subprocess
import sys

import pytest

from sbmb import __version__, cli
from sbmb.cli import COMMANDS, main
from sbmb.commands.bench import SUBCOMMANDS as BENCHES
from sbmb.control.gains import SHIPPED_GAINS, load_gains

OFFLINE_STACK = ("numpy", "scipy", "matplotlib", "control", "filterpy")
COMMAND_HELPERS = ("sbmb.commands.loader", "sbmb.commands.arguments")  # shared by the commands, not commands


def sbmb(*args):
    return subprocess.run([sys.executable, "-m", "sbmb", *args], capture_output=True, text=True, timeout=300)


def test_every_command_has_help():
    out = sbmb("--help")
    assert out.returncode == 0
    for name, (module, help_text) in COMMANDS.items():
        assert help_text in " ".join(out.stdout.split()), name
        r = sbmb(name, "--help")
        assert r.returncode == 0 and "usage: sbmb " + name in r.stdout, name


def test_every_benchmark_has_help():
    for name in BENCHES:
        r = sbmb("bench", name, "--help")
        assert r.returncode == 0 and "usage: sbmb bench " + name in r.stdout, name


def test_version_and_module_entry_point():
    r = sbmb("--version")
    assert r.returncode == 0 and r.stdout.strip() == "sbmb " + __version__


def test_commands_load_lazily_and_run_needs_no_offline_stack():
    """`sbmb run --help` imports only the run command, and none of the design/plot/benchmark libraries."""
    probe = ("import sys; from sbmb.cli import main\n"
             "try:\n    main(['run', '--help'])\nexcept SystemExit:\n    pass\n"
             "print(sorted(m for m in sys.modules if m.startswith('sbmb.commands.') and m not in %r or "
             "m.split('.')[0] in %r))" % (COMMAND_HELPERS, OFFLINE_STACK))
    r = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, timeout=60)
    assert r.returncode == 0, r.stderr
    assert r.stdout.strip().splitlines()[-1] == "['sbmb.commands.run']"


def test_a_broken_command_breaks_only_itself(monkeypatch, capsys):
    monkeypatch.setitem(COMMANDS, "broken",
                        ("sbmb.tests_no_such_module", "a command whose module is missing"))
    assert main(["broken"]) == 2
    assert (capsys.readouterr().err == "sbmb broken: error: not available in this install (module "
            "sbmb.tests_no_such_module missing)\n")
    with pytest.raises(SystemExit) as done:
        main(["sim", "--help"])
    assert done.value.code == 0 and "usage: sbmb sim" in capsys.readouterr().out


def test_a_missing_dependency_names_the_extra(tmp_path, monkeypatch, capsys):
    (tmp_path / "sbmb_fake_cmd.py").write_text("import matplotlib_not_installed_here\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    monkeypatch.setitem(COMMANDS, "fake", ("sbmb_fake_cmd", "x"))
    assert main(["fake"]) == 2
    err = capsys.readouterr().err
    assert "sbmb fake: error: needs the Python package 'matplotlib_not_installed_here'" in err


@pytest.mark.parametrize("flags, level", [((), 30), (("-v",), 20), (("-vv",), 10), (("-q",), 40),
                                         (("-qq",), 40)])
def test_log_levels(flags, level):
    args = cli.build_parser(list(flags) + ["sim"]).parse_args(list(flags) + ["sim"])
    assert cli.log_level(args.verbose, args.quiet) == level


def test_sim_json_summary_log_and_plot(tmp_path):
    r = sbmb("sim", "--duration", "6", "--out", str(tmp_path), "--json")
    assert r.returncode == 0, r.stderr
    m = json.loads(r.stdout)
    for key in ("recovered", "max_abs_lean_deg", "settling_time_s", "steady_lean_deg", "rms_voltage_v",
                "overruns"):
        assert key in m
    assert m["recovered"] is True and m["max_abs_lean_deg"] >= 3.0
    assert (m["hardware"]["wheel_driver"]["driver"] == "l293d"
            and 2.0 < m["hardware"]["latency_ms"]["mean"] <= 3.0)
    csv = (tmp_path / "sim.csv").read_text().splitlines()
    documented = ["t_s", "state", "lean_deg", "lean_rate_deg_s", "target_deg", "wheel_speed_est_rad_s", "pwm",
                  # docs/simulation.md: sim.csv's first columns
                  "voltage_v", "true_lean_deg", "true_wheel_speed_rad_s"]
    assert len(csv) == 1 + 701 and csv[0].split(",")[:10] == documented
    assert (tmp_path / "sim.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert (load_gains(str(tmp_path / "gains.json"))["lqr_fast_discrete"]
            == load_gains(SHIPPED_GAINS)["lqr_fast_discrete"])


def test_sim_text_summary_says_what_happened(tmp_path):
    r = sbmb("sim", "--controller", "pid", "--duration", "6", "--out", str(tmp_path), "--no-plot")
    assert r.returncode == 1  # the thesis PID does not survive the push
    assert "recovered        NO" in r.stdout and "fell: lean" in r.stdout


def test_model_json_keys(tmp_path):
    r = sbmb("model", "--json", "--plot", str(tmp_path / "ol.png"))
    assert r.returncode == 0, r.stderr
    d = json.loads(r.stdout)
    for key in ("A", "B", "eigenvalues", "controllable", "observable", "K_lqr", "K_lqr_discrete"):
        assert key in d
    assert d["controllable"] is True and d["observable"]["angle"] is True
    assert d["thesis_eq_5_25"]["B"][1] == pytest.approx(-0.5712, abs=1e-4)  # as the thesis prints it
    assert (d["B"][1] == pytest.approx(-d["derived"]["k_t_n_m_a"]
                                       / (d["derived"]["resistance_ohm"]
                                          * d["derived"]["lean_inertia_kg_m2"])))
    assert (tmp_path / "ol.png").exists()
    # the thesis's I2 and I3 need radii of gyration beyond the wheel axis's 0.07 m height: both warned
    i2, i3 = [w for w in d["warnings"] if "i2_kg_m2" in w], [w for w in d["warnings"] if "i3_kg_m2" in w]
    assert len(i2) == 1 and "0.215 m" in i2[0] and "at most 0.00049 kg m^2" in i2[0]
    assert len(i3) == 1 and "0.224 m" in i3[0] and "at most 0.000392 kg m^2" in i3[0]
    assert "i2_kg_m2" in r.stderr and "measure it on the bike" in r.stderr


def test_model_keeps_quiet_about_inertias_the_geometry_allows(tmp_path):
    from sbmb.params import DEFAULT_CONFIG

    bike = tmp_path / "ring.toml"  # a 0.1 kg ring of 0.06 m radius, a motor of 0.02 m
    bike.write_text(open(DEFAULT_CONFIG).read().replace("i2_kg_m2 = 46.263e-4", "i2_kg_m2 = 3.6e-4")
                    .replace("i3_kg_m2 = 0.004 ", "i3_kg_m2 = 3.2e-5 "))
    r = sbmb("model", "--json", "--config", str(bike))
    assert r.returncode == 0, r.stderr
    warnings = json.loads(r.stdout)["warnings"]  # ([geometry] no longer matches: that one is another check's)
    assert (warnings and not any("radius of gyration" in w for w in warnings)
            and "radius of gyration" not in r.stderr)


def test_envelope_json_keys():
    r = sbmb("envelope", "--controller", "lqr-fast", "--hold", "8", "--tolerance", "0.05", "--json")
    assert r.returncode == 0, r.stderr
    e = json.loads(r.stdout)
    assert set(("controller", "max_lean_deg", "max_lean_noisy_deg", "physical_limit_deg",
                "ideal_physical_limit_deg", "driver", "supply")) <= set(e)
    # With the noise-free IMU the lean can settle off upright in the L293D's low-duty dead zone (noise dithers
    # it).
    assert (e["controller"] == "lqr-fast"
            and 0.95 * e["physical_limit_deg"] < e["max_lean_noisy_deg"] <= e["physical_limit_deg"] + 0.05)
    assert e["max_lean_deg"] <= e["physical_limit_deg"] + 0.05
    # the L293D and the battery cost that much
    assert e["physical_limit_deg"] < 0.8 * e["ideal_physical_limit_deg"]


def test_plant_config_is_the_simulated_bike(tmp_path):
    """--config is what the controller believes, --plant-config the bike: the physical limit is the
    latter's."""
    from sbmb.params import DEFAULT_CONFIG

    truth = tmp_path / "true.toml"
    text = open(DEFAULT_CONFIG).read().replace('driver = "l293d"',
                                               'driver = "ideal"').replace('model = "li-ion"',
                                                                           'model = "ideal"')
    truth.write_text(text)
    r = sbmb("envelope", "--plant-config", str(truth), "--hold", "5", "--tolerance", "0.2", "--json")
    assert r.returncode == 0, r.stderr
    e = json.loads(r.stdout)
    assert e["driver"] == "ideal" and e["physical_limit_deg"] == pytest.approx(e["ideal_physical_limit_deg"])
    r = sbmb("sim", "--plant-config", str(truth), "--duration", "2", "--push", "0", "--out", str(tmp_path),
             "--no-plot")
    assert r.returncode == 0, r.stderr
    assert "simulated bike %s" % truth in r.stdout and "L293D" not in r.stdout
    bad = tmp_path / "bad.toml"
    bad.write_text(text.replace("state_of_charge = 0.5", "state_of_charge = 1.5"))
    r = sbmb("sim", "--plant-config", str(bad), "--duration", "1", "--push", "0", "--out", str(tmp_path))
    assert r.returncode == 2 and "bad.toml: battery.state_of_charge = 1.5 is not physical" in r.stderr


def test_bad_config_is_a_clear_error_not_a_traceback(tmp_path, capsys):
    bad = tmp_path / "bike.toml"
    bad.write_text("[bike]\nl1_m = -1\n")
    assert main(["model", "--config", str(bad)]) == 2
    err = capsys.readouterr().err
    assert "sbmb model: error:" in err and "bike.l1_m = -1.0 is not physical" in err


@pytest.mark.parametrize("argv, words", [
    (["sim", "--duration", "-3"], "argument --duration: expected a duration > 0 s, got -3"),
    (["sim", "--duration", "0"], "argument --duration: expected a duration > 0 s, got 0"),
    (["run", "--board", "sim", "--duration", "nan"],
     "argument --duration: expected a duration > 0 s, got nan"),
    (["sim", "--duration", "1e300"],
     "argument --duration: expected a duration of at most 1e+06 s, got 1e300"),
    (["ride", "--speed", "1e9"], "argument --speed: expected a speed of at most 50 m/s, got 1e9"),
    (["sim", "--duration", "5", "--push-at", "9"], "--push-at 9 s is outside the run (0 to --duration 5 s)"),
    (["sim", "--duration", "2", "--push-at", "3"], "--push-at 3 s is outside the run (0 to --duration 2 s)"),
])
def test_durations_and_push_times_outside_the_run_are_refused(argv, words, capsys):
    if words.startswith("argument"):
        with pytest.raises(SystemExit) as done:
            main(argv)
        assert done.value.code == 2
    else:
        assert main(argv) == 2
    assert words in capsys.readouterr().err


def test_envelope_says_why_a_controller_holds_nothing(capsys):
    assert main(["envelope", "--controller", "pid", "--hold", "60", "--tolerance", "4"]) == 0
    out = capsys.readouterr().out
    assert "ideal sensors      0.000 deg" in out and "pid does not hold even 0.1 deg for 60 s" in out
    assert "no wheel-speed feedback" in out  # the reason is the PID's, and named only for the PID


def test_a_run_shorter_than_the_default_push_time_has_no_push(tmp_path, capsys):
    assert main(["sim", "--duration", "2", "--no-plot", "--json", "--out", str(tmp_path)]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["stop_reason"].startswith("duration") and "push_settling_time_s" not in summary


def test_a_sim_that_falls_reports_no_steady_lean_and_no_push_it_never_reached(tmp_path, capsys):
    assert main(["sim", "--lean", "6", "--no-plot", "--out", str(tmp_path)]) == 1
    out = capsys.readouterr().out
    assert "steady lean      none: it stopped at 0.2" in out and "steady lean      +" not in out
    assert "push 0.05 N m x 0.05 s at 3.0 s (not reached: the run stopped at 0.2" in out
