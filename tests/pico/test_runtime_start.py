"""The Pico runtime's start: the start-up-only modules it drops, the gains' compact tables, the
configuration's attribute bags, and the board's I2C timeout."""

import json
import sys
import types
from array import array

from sbmb.control.gains import SHIPPED_GAINS

from sbmb.hal.pico_board import i2c_timeout_us
from sbmb.params import load_params
from sbmb.pico.bundle import runtime_modules
from sbmb.pico.config import Config, config_data
from sbmb.pico.runtime import FLOAT_CODE, STARTUP_ONLY, compact, forget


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


def test_compact_makes_each_list_of_floats_an_array_of_the_same_numbers():
    data = {"k": [0.1, -2.5, 1e-7], "rows": [[1.0, 2.0], [3.0, 0.30000000000000004]], "ints": [1, 2],
            "names": ["lean", "rate"], "mixed": [1.0, 2], "empty": [], "n": 3.5, "deep": {"x": [4.25]}}
    out = compact(json.loads(json.dumps(data)))
    assert FLOAT_CODE == "d"  # CPython's floats are doubles: the arrays hold them exactly
    assert type(out["k"]) is array and out["k"].typecode == "d" and list(out["k"]) == data["k"]
    assert type(out["rows"]) is list and [list(r) for r in out["rows"]] == data["rows"]
    assert all(type(r) is array for r in out["rows"]) and list(out["deep"]["x"]) == [4.25]
    for key in ("ints", "names", "mixed", "empty"):  # only lists of floats: an int stays an int
        assert type(out[key]) is list and out[key] == data[key]
    assert out["n"] == 3.5


def test_compact_shipped_gains_hold_every_number():
    with open(SHIPPED_GAINS) as f:
        raw = json.load(f)
    with open(SHIPPED_GAINS) as f:
        out = compact(json.load(f))

    def same(a, b):
        if isinstance(a, dict):
            return set(a) == set(b) and all(same(a[k], b[k]) for k in a)
        if isinstance(a, list):
            return len(a) == len(b) and all(same(x, y) for x, y in zip(a, b))
        return a == b and type(a) is type(b)

    assert type(out["capture"]["lean_max_rad"][0]) is array
    assert same(raw, json.loads(json.dumps(out, default=list)))


def test_the_pico_configuration_keeps_no_json_and_gives_the_same_dict():
    params = load_params()
    config = Config(json.loads(json.dumps(config_data(params))))
    assert config.as_dict() == json.loads(json.dumps(params.as_dict()))  # lists for tuples, as on the Pico
    assert not [v for v in vars(config).values() if isinstance(v, dict)]  # only the attribute bags
    assert config.loop.rate_hz == params.loop.rate_hz
