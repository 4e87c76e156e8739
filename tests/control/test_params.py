import os

import pytest

from sbmb.errors import ConfigError
from sbmb.params import DEFAULT_CONFIG, load_params


def write(tmp_path, text):
    path = tmp_path / "bike.toml"
    path.write_text(text)
    return str(path)


def default_text():
    with open(DEFAULT_CONFIG) as f:
        return f.read()


def test_default_is_the_thesis_prototype():
    p = load_params()
    assert ((p.bike.l1_m, p.bike.l2_m, p.bike.m1_kg, p.bike.m2_kg,
             p.bike.m3_kg) == (0.03, 0.04, 0.5, 0.1, 0.08))
    assert (p.bike.i1_kg_m2, p.bike.i2_kg_m2, p.bike.i3_kg_m2) == (1e-4, 46.263e-4, 0.004)
    assert ((p.motor.free_run_speed_rpm, p.motor.stall_current_a,
             p.motor.stall_torque_kg_cm) == (1363.0, 0.9, 0.8))
    assert p.motor.torque_constant_from == "back_emf"


def test_unknown_key_is_named(tmp_path):
    path = write(tmp_path, default_text().replace("l1_m = 0.03", "l1_m = 0.03\nl1_mm = 30"))
    with pytest.raises(ConfigError, match=r"bike\.toml: unknown key bike\.l1_mm \(expected one of: l1_m"):
        load_params(path)


def test_unknown_section_is_named(tmp_path):
    with pytest.raises(ConfigError, match=r"unknown section \[wheels\]"):
        load_params(write(tmp_path, default_text() + "\n[wheels]\nn = 2\n"))


def test_wrong_type_is_named(tmp_path):
    path = write(tmp_path, default_text().replace("m1_kg = 0.5", 'm1_kg = "half a kilo"'))
    with pytest.raises(ConfigError, match=r"bike\.m1_kg: expected a number, got 'half a kilo'"):
        load_params(path)


def test_missing_unit_bearing_value_is_named(tmp_path):
    path = write(tmp_path, default_text().replace("i2_kg_m2 = 46.263e-4", ""))
    with pytest.raises(ConfigError, match=r"bike\.i2_kg_m2 is missing \(a number value is required\)"):
        load_params(path)


@pytest.mark.parametrize("old,new,key", [
    ("m2_kg = 0.1", "m2_kg = -0.1", "bike.m2_kg = -0.1 is not physical: expected in (0, 1000"),
    ("stall_current_a = 0.9", "stall_current_a = 0.0", "motor.stall_current_a = 0.0 is not physical"),
    ("# resistance_ohm = 6.667", "resistance_ohm = 0.0",
     "motor.resistance_ohm = 0.0 is not physical: expected in (1e-06, 1e"),
    ('torque_constant_from = "back_emf"', 'torque_constant_from = "guess"',
     "one of 'back_emf', 'stall_torque'"),
])
def test_non_physical_values_are_named(tmp_path, old, new, key):
    text = default_text()
    assert old in text
    with pytest.raises(ConfigError, match=key.replace(".", r"\.").replace("(", r"\(")):
        load_params(write(tmp_path, text.replace(old, new)))


def test_syntax_error_names_the_file(tmp_path):
    path = write(tmp_path, "[bike\nl1_m = 1")
    with pytest.raises(ConfigError, match="not valid TOML"):
        load_params(path)
    with pytest.raises(ConfigError, match="no such configuration file"):
        load_params(os.path.join(str(tmp_path), "absent.toml"))


def test_optional_sections_fall_back_to_defaults(tmp_path):
    text = default_text()
    bike_and_motor = text[: text.index("[imu]")]
    p = load_params(write(tmp_path, bike_and_motor))
    assert p.loop.rate_hz == 100.0 and p.controller.lqr_q == (10.0, 1.0, 1.0)
