"""`sbmb pico sim`: the bundle boots on the shipped MicroPython firmware in the emulated RP2040, runs its
loop against the simulated bike through the pins, and its figures come back (a short run: the emulator
runs a few million cycles a second)."""

import json

from sbmb.cli import main
from sbmb.commands.pico_sim import JSON_KEYS


def test_the_emulated_pico_runs_its_loop_and_reports_its_own_step_times(capsys):
    # 0.3 s: the emulator is slow, and the step (~16 ms, ~5.6 kB a period) does not fit the 10 ms period
    # yet (issue 22's targets are not reached), so the bike is not armed.
    code = main(["pico", "sim", "--duration", "0.3", "--json"])
    m = json.loads(capsys.readouterr().out)
    assert tuple(m) == JSON_KEYS
    assert code == (0 if m["recovered"] else 1)
    assert m["firmware"] == "Raspberry Pi Pico with RP2040 1.28.0"
    assert m["simulated_s"] >= 0.3  # the run's periods after the release (overruns stretch them)
    steps = m["step_us"]
    assert 0 < steps["mean"] <= steps["p99"] <= steps["max"]  # the Pico's own ticks_us, each period
    assert 0 < m["heap_free_min_bytes"]
