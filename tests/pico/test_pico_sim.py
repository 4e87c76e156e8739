"""`sbmb pico sim`: the default bundle boots on the shipped MicroPython firmware in the emulated RP2040,
arms at the board file's loop rate and balances the simulated bike through the pins from 3 deg, and its
figures come back (a short run: the emulator runs a few million cycles a second)."""

import json

from sbmb.cli import main
from sbmb.commands.pico_sim import JSON_KEYS


def test_the_default_pico_bundle_arms_and_recovers_and_reports_its_own_step_times(capsys):
    # 2 s after the release: the lean from 3 deg is caught and back within the settling band; not armed
    # (the loop's rate too fast for the chip: the supervisor refuses) the bike falls and this fails.
    code = main(["pico", "sim", "--duration", "2", "--json"])
    m = json.loads(capsys.readouterr().out)
    assert tuple(m) == JSON_KEYS
    assert m["recovered"] and code == 0
    assert m["max_abs_lean_deg"] < 5.0  # caught well inside the ~5.2 deg the motor can recover
    assert m["firmware"] == "Raspberry Pi Pico with RP2040 1.28.0"
    assert m["simulated_s"] >= 2.0  # the run's periods after the release (overruns stretch them)
    steps = m["step_us"]
    assert 0 < steps["mean"] <= steps["p99"] <= steps["max"]  # the Pico's own ticks_us, each period
    assert 0 < m["heap_free_min_bytes"]
