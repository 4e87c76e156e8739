"""The Pico runtime's start: the start-up-only modules it drops, and the board's I2C timeout."""

import sys
import types

from sbmb.hal.pico_board import i2c_timeout_us
from sbmb.pico.runtime import STARTUP_ONLY, forget
from sbmb.pico.bundle import runtime_modules


def test_forget_drops_the_module_and_its_package_attribute(monkeypatch):
    package, module = types.ModuleType("pkg_x"), types.ModuleType("pkg_x.loader")
    package.loader = module
    monkeypatch.setitem(sys.modules, "pkg_x", package)
    monkeypatch.setitem(sys.modules, "pkg_x.loader", module)
    assert forget(("pkg_x.loader", "pkg_x.never_loaded")) == 1
    assert "pkg_x.loader" not in sys.modules and not hasattr(package, "loader")
    assert sys.modules["pkg_x"] is package


def test_startup_only_modules_are_bundled_modules():
    """A module renamed or moved would silently stay in the Pico's heap: each name must be one the
    bundle ships (the calibration loader only when a bundle has a calibration)."""
    bundled = set(runtime_modules())
    assert set(STARTUP_ONLY) <= bundled
    assert "sbmb.core.supervisor" not in STARTUP_ONLY and "sbmb.errors" not in STARTUP_ONLY


def test_the_i2c_timeout_outlasts_the_longest_fifo_burst_and_not_the_default():
    for freq in (100000, 400000, 1000000):
        burst_us = 512 * 9 * 1e6 / freq
        assert burst_us < i2c_timeout_us(freq) <= burst_us + 2000
    assert i2c_timeout_us(400000) < 50000 / 3  # MicroPython's default 50 ms, of which 4 tries outlast the WDT
