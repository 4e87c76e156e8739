"""IDENTIFIED.toml: a complete bike file whose model is the identified one, the believed file's lines
kept, written atomically."""

import os

import pytest

from sbmb.control.plant_constants import PlantConstants
from sbmb.control.riding_model import standing_consistency
from sbmb.errors import ConfigError
from sbmb.identify.bikefile import HEADER_BEGIN, write_identified
from sbmb.identify.model import GROUP_NAMES, groups_from_constants
from sbmb.params import DEFAULT_CONFIG, load_params

CHANGED = {"lean_a_per_s2": 0.9, "wheel_to_lean_inertia": 0.8, "wheel_gain_rad_s2_per_v": 1.1,
           "wheel_damping_per_s": 1.3, "static_friction_rad_s2": 0.5}


def _groups(params, factors):
    g = groups_from_constants(PlantConstants(params))
    return {k: v * factors.get(k, 1.0) for k, v in g.items()}


def test_the_written_file_gives_the_identified_groups_and_keeps_the_rest(tmp_path):
    believed = load_params()
    groups = _groups(believed, CHANGED)
    out = str(tmp_path / "identified.toml")
    values, notes = write_identified(out, believed, groups, ["# test header"])
    written = load_params(out)
    back = groups_from_constants(PlantConstants(written))
    for name in GROUP_NAMES:
        assert back[name] == pytest.approx(groups[name], rel=1e-5), name
    c, c0 = PlantConstants(written), PlantConstants(believed)
    assert ((c.wheel_inertia_kg_m2, c.resistance_ohm)
            == (c0.wheel_inertia_kg_m2, pytest.approx(c0.resistance_ohm, rel=1e-6)))
    # one motor constant, k_t = k_e, from the identified gain with I2 and R kept
    assert c.k_t_n_m_a == pytest.approx(c.k_e_v_s, rel=1e-12)
    assert c.k_t_n_m_a == pytest.approx(CHANGED["wheel_gain_rad_s2_per_v"] * c0.k_t_n_m_a, rel=1e-6)
    assert written.motor.torque_constant_from == "back_emf"
    stall = written.replace(motor__torque_constant_from="stall_torque")  # the stall torque written agrees
    assert PlantConstants(stall).k_t_n_m_a == pytest.approx(c.k_t_n_m_a, rel=1e-6)
    assert standing_consistency(written)["ok"]  # the riding model follows
    text = open(out).read()
    assert text.startswith(HEADER_BEGIN + "\n# test header\n")
    assert "l1_m = " in text and "# identified (believed 0.03)" in text
    # every line of the believed file that holds no identified value is still there
    kept = [line for line in open(DEFAULT_CONFIG).read().splitlines()
            if not any(line.strip().startswith(key + " ") for _, key in values)]
    lines = text.splitlines()
    assert all(line in lines for line in kept)
    assert os.listdir(str(tmp_path)) == ["identified.toml"]  # no temporary file left beside it
    unchanged = {s: d for s, d in believed.as_dict().items() if s not in ("bike", "motor", "geometry")}
    assert {s: d for s, d in written.as_dict().items() if s in unchanged} == unchanged


def test_a_partial_file_comes_out_complete_and_identifying_again_replaces_the_header(tmp_path):
    partial = tmp_path / "mine.toml"
    required = load_params().as_dict()
    partial.write_text("[bike]\n" + "".join("%s = %r\n" % kv for kv in required["bike"].items())
                       + "[motor]\n" + "".join("%s = %r\n" % (k, required["motor"][k]) for k in
                                               ("nominal_voltage_v", "free_run_speed_rpm",
                                                "free_run_current_a",
                                                "stall_current_a", "stall_torque_kg_cm"))
                       + "[actuator]\nsupply_voltage_v = 6.0\n")
    believed = load_params(str(partial))
    out = str(tmp_path / "identified.toml")
    write_identified(out, believed, _groups(believed, CHANGED), ["# first"])
    text = open(out).read()
    for section, keys in load_params().as_dict().items():
        assert "[%s]" % section in text
        for key in keys:
            assert "\n%s = " % key in text, (section, key)
    again = load_params(out)
    write_identified(out, again, _groups(again, {"lean_a_per_s2": 1.01}), ["# second"])
    text = open(out).read()
    assert text.count(HEADER_BEGIN) == 1 and "# second" in text and "# first" not in text
    assert groups_from_constants(PlantConstants(load_params(out)))["lean_a_per_s2"] == pytest.approx(
        1.01 * 0.9 * groups_from_constants(PlantConstants(load_params()))["lean_a_per_s2"], rel=1e-5)


def test_a_damping_below_the_back_emfs_braking_lowers_the_resistance(tmp_path):
    """A stronger motor (g 1.3 x) whose wheel brakes only 1.2 x as hard: with the believed R its
    back-EMF alone (1.69 x) would brake harder; the lower R that gives both (D = g^2 R I2), no friction."""
    believed = load_params()
    groups = _groups(believed, {"wheel_gain_rad_s2_per_v": 1.3, "wheel_damping_per_s": 1.2})
    out = str(tmp_path / "i.toml")
    _, notes = write_identified(out, believed, groups, [])
    written = load_params(out)
    assert (any("resistance_ohm lowered" in n for n in notes)
            and "# note: the damping is below" in open(out).read())
    assert written.motor.viscous_friction_n_m_s == 0.0
    assert PlantConstants(written).resistance_ohm < PlantConstants(believed).resistance_ohm
    back = groups_from_constants(PlantConstants(written))
    for name in GROUP_NAMES:
        assert back[name] == pytest.approx(groups[name], rel=1e-5), name


def test_a_lean_inertia_no_centre_of_mass_height_gives_scales_the_masses(tmp_path):
    believed = load_params()
    groups = _groups(believed, {"wheel_to_lean_inertia": 5.0})  # J a fifth: below the point masses' inertia
    out = str(tmp_path / "i.toml")
    values, notes = write_identified(out, believed, groups, [])
    assert any("masses scaled" in n for n in notes) and ("bike", "m1_kg") in values
    back = groups_from_constants(PlantConstants(load_params(out)))
    assert back["wheel_to_lean_inertia"] == pytest.approx(groups["wheel_to_lean_inertia"], rel=1e-5)
    assert back["lean_a_per_s2"] == pytest.approx(groups["lean_a_per_s2"], rel=1e-5)


def test_an_unwritable_place_is_a_clear_error(tmp_path):
    believed = load_params()
    with pytest.raises(ConfigError, match="cannot write the identified configuration"):
        write_identified(str(tmp_path / "no" / "such" / "dir.toml"), believed, _groups(believed, {}), [])
