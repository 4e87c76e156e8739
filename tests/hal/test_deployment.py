"""Deployment files: the systemd unit's command line is valid for `sbmb run`; the installer's steps."""

import argparse
import os
import re
import shlex
import subprocess

from sbmb.commands import run as run_command

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
UNIT = os.path.join(REPO, "tools", "systemd", "sbmb.service")
INSTALLER = os.path.join(REPO, "tools", "install-pi.sh")


def unit_exec_start():
    text = open(UNIT).read().replace("\\\n", " ")  # systemd joins a line ending in a backslash to the next
    return re.search(r"^ExecStart=(.*)$", text, re.M).group(1)


def test_unit_runs_sbmb_run_with_valid_arguments():
    argv = shlex.split(unit_exec_start())
    assert argv[:2] == ["/opt/sbmb/venv/bin/sbmb", "run"]
    argv = [a for a in argv[2:] if a != "$SBMB_ARGS"]
    parser = argparse.ArgumentParser(exit_on_error=False)
    run_command.add_arguments(parser)
    args = parser.parse_args(argv + ["--calibration", "/etc/sbmb/calibration.json"])  # as in sbmb.env
    assert args.board == "/etc/sbmb/pi.toml" and args.config == "/etc/sbmb/bike.toml"
    assert all("{time}" in path for path in args.log)


def test_unit_stops_with_sigterm_and_restarts_only_on_failure():
    text = open(UNIT).read()
    assert "KillSignal=SIGTERM" in text and "Restart=on-failure" in text
    assert "SupplementaryGroups=i2c gpio dialout" in text
    assert run_command.EXIT_FAULT != 0  # so a run that ends on a latched fault counts as a failure


def test_installer_dry_run_lists_every_step():
    out = subprocess.run(["bash", INSTALLER, "--dry-run", "--enable"], capture_output=True, text=True,
                         check=True).stdout
    for words in ("do_i2c 0", "do_serial_hw 0", "do_serial_cons 1", "i2c_arm_baudrate=400000", "disable-bt",
                  "python3-lgpio", "[pi,design]", "usermod -a -G i2c,gpio,dialout sbmb", "/etc/sbmb/pi.toml",
                  "/etc/systemd/system/sbmb.service", "systemctl enable sbmb.service", "journalctl -u sbmb"):
        assert words in out, words


def test_installer_refuses_unknown_options():
    proc = subprocess.run(["bash", INSTALLER, "--frobnicate"], capture_output=True, text=True)
    assert proc.returncode == 2 and "unknown option --frobnicate" in proc.stderr


def test_unit_runs_the_loop_at_a_real_time_priority_its_limit_allows():
    """The loop's SCHED_FIFO priority and the watchdog's one above it, within the unit's LimitRTPRIO."""
    parser = argparse.ArgumentParser(exit_on_error=False)
    run_command.add_arguments(parser)
    args = parser.parse_args([a for a in shlex.split(unit_exec_start())[2:] if a != "$SBMB_ARGS"])
    limit = int(re.search(r"^LimitRTPRIO=(\d+)$", open(UNIT).read(), re.M).group(1))
    assert args.realtime_priority is not None and args.realtime_priority + 1 <= limit
