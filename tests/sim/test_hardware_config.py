"""Every [actuator], [battery] and [timing] key is checked: one line naming the file, the key and what
was expected; values that must hold between keys too."""

import pytest

from sbmb.errors import ConfigError
from sbmb.params import _CODE_DEFAULTS, DEFAULT_CONFIG, SCHEMA, load_params

# key -> a value of the right type that is out of range (or not one of the choices)
OUT_OF_RANGE = {
    "actuator": {
        "driver": "l298n", "pwm_generator": "pigpio", "pwm_frequency_hz": 0.0, "decay": "mixed",
        "dead_time_us": -1.0, "high_side_drop_v": -0.1, "low_side_drop_v": 12.0, "clamp_diode_v": -1.0,
        "drop_slope_ohm": -0.5, "continuous_current_a": 0.0, "peak_current_a": -1.2,
        "thermal_resistance_c_per_w": 0.0, "thermal_time_constant_s": -30.0, "shutdown_temp_c": 400.0,
        "recovery_temp_c": -60.0, "ambient_temp_c": 200.0, "quiescent_w": -0.2,
    },
    "battery": {
        "model": "nimh", "cells_series": 0, "cells_parallel": 101, "cell_capacity_ah": 0.0,
        "cell_resistance_ohm": -0.1, "wiring_ohm": 11.0, "state_of_charge": 1.2, "load_w": -3.0,
    },
    "timing": {
        "i2c_clock_hz": -400000.0, "i2c_overhead_us": -25.0, "imu_dlpf_hz": 44, "imu_sample_rate_hz": 2000.0,
        "imu_read": "mean",
        "compute_us": -1.0, "bridge_baud": -9600, "actuation_delay_us": 2e6,
    },
}
NEW_SECTIONS = ("battery", "timing")
NEW_ACTUATOR_KEYS = tuple(k for k in SCHEMA["actuator"] if k not in ("supply_voltage_v", "pwm_max"))


def write(tmp_path, text):
    path = tmp_path / "bike.toml"
    path.write_text(text)
    return str(path)


def with_value(section, key, value):
    with open(DEFAULT_CONFIG) as f:
        lines = f.read().splitlines()
    start = lines.index("[%s]" % section)
    for i in range(start + 1, len(lines)):
        if lines[i].split("=")[0].strip() == key:
            lines[i] = "%s = %s" % (key, _toml(value))
            return "\n".join(lines) + "\n"
        if lines[i].startswith("["):
            break
    if key in _CODE_DEFAULTS.get(section, {}):  # bike.toml leaves it to its code default: set it
        lines.insert(start + 1, "%s = %s" % (key, _toml(value)))
        return "\n".join(lines) + "\n"
    raise AssertionError("%s.%s is not in bike.toml" % (section, key))


def _toml(value):
    return '"%s"' % value if isinstance(value, str) else repr(value)


def test_every_new_key_has_a_bad_value_here():
    assert set(OUT_OF_RANGE["actuator"]) == set(NEW_ACTUATOR_KEYS)
    for section in NEW_SECTIONS:
        assert set(OUT_OF_RANGE[section]) == set(SCHEMA[section])


@pytest.mark.parametrize("section,key", [(s, k) for s in OUT_OF_RANGE for k in OUT_OF_RANGE[s]])
def test_out_of_range_is_named(tmp_path, section, key):
    path = write(tmp_path, with_value(section, key, OUT_OF_RANGE[section][key]))
    with pytest.raises(ConfigError, match=r"^%s: %s\.%s = .* is not physical: expected "
                       % (path, section, key)) as e:
        load_params(path)
    assert "\n" not in str(e.value)


@pytest.mark.parametrize("section,key", [(s, k) for s in OUT_OF_RANGE for k in OUT_OF_RANGE[s]])
def test_wrong_type_is_named(tmp_path, section, key):
    kind = SCHEMA[section][key][0]
    wrong = 3 if kind is str else "fast" if kind is float else 1.5
    path = write(tmp_path, with_value(section, key, wrong))
    expected = {str: "a string", float: "a number", int: "an integer"}[kind]
    with pytest.raises(ConfigError, match=r"^%s: %s\.%s: expected %s, got " % (path, section, key, expected)):
        load_params(path)


@pytest.mark.parametrize("section,key,value",
                         [("actuator", "dead_time_us", "nan"), ("battery", "load_w", "inf"),
                          ("timing", "compute_us", "-inf")])
def test_non_finite_is_named(tmp_path, section, key, value):
    text = with_value(section, key, 0.0).replace("%s = 0.0" % key, "%s = %s" % (key, value))
    with pytest.raises(ConfigError, match=r"%s\.%s: expected a finite number" % (section, key)):
        load_params(write(tmp_path, text))


@pytest.mark.parametrize("key,value,expected", [
    ("recovery_temp_c", 170.0, "below actuator.shutdown_temp_c"),
    ("ambient_temp_c", 140.0, "below actuator.recovery_temp_c"),
    ("continuous_current_a", 2.0, "at most actuator.peak_current_a"),
])
def test_relations_between_keys(tmp_path, key, value, expected):
    path = write(tmp_path, with_value("actuator", key, value))
    with pytest.raises(ConfigError, match=r"actuator\.%s = %r is not physical: expected %s"
                       % (key, value, expected)):
        load_params(path)


def test_a_bike_file_without_the_new_sections_gets_the_shipped_hardware(tmp_path):
    with open(DEFAULT_CONFIG) as f:
        text = f.read()
    # [actuator] with only supply_voltage_v and pwm_max, no [battery] and no [timing]: a bike file of before.
    old_style = text[: text.index("[imu]")].split("# The H-bridge:")[0] + "\n" + text[text.index("[imu]"):]
    assert "\n[battery]" not in old_style and "\n[timing]" not in old_style and "\ndriver" not in old_style
    p = load_params(write(tmp_path, old_style))
    shipped = load_params()
    assert p.actuator.driver == shipped.actuator.driver == "l293d"
    assert p.battery.as_dict() == shipped.battery.as_dict() and p.timing.as_dict() == shipped.timing.as_dict()
