"""Setting values in a TOML file with its comments kept (sbmb.tomledit)."""

import os
import tomllib

import pytest

from sbmb.boards import board_path
from sbmb.errors import ConfigError
from sbmb.tomledit import check_values, set_values, write_values


def test_values_change_in_place_and_every_comment_stays():
    text = open(board_path("pi")).read()
    values = {"imu": {"alignment": ["+x", "-y", "-z"], "address": 0x69}, "wheel_motor": {"reverse": True},
              "steer_servo": {"centre_deg": 95.25, "min_deg": 45.0}}
    out = set_values(text, values)
    check_values(out, values, "pi.toml")
    changed = [(a, b) for a, b in zip(text.splitlines(), out.splitlines()) if a != b]
    assert len(text.splitlines()) == len(out.splitlines()) and len(changed) == 5
    assert ("reverse = false         # true if the motor leads are swapped",
            "reverse = true          # true if the motor leads are swapped") in changed
    assert (("address = 0x68          # 0x69 with AD0 high",
             "address = 0x69          # 0x69 with AD0 high") in changed)
    for old, new in changed:  # each comment in its column
        assert old.partition("#")[2] == new.partition("#")[2] and old.find("#") == new.find("#")
    doc = tomllib.loads(out)
    assert doc["drive_motor"]["reverse"] is False  # the other section's key of the same name is untouched


def test_missing_keys_and_sections_are_added_and_arrays_over_lines_replaced():
    text = 'name = "x"\n[imu]\nalignment = [\n  "-y", # chip y\n  "-x",\n  "-z",\n] # thesis\n\n# end\n'
    out = set_values(text, {"imu": {"alignment": ["+x", "+y", "+z"], "mag": False},
                            "steer_servo": {"reverse": True}})
    assert out == ('name = "x"\n[imu]\nalignment = ["+x", "+y", "+z"] # thesis\nmag = false\n\n# end\n'
                   '\n[steer_servo]\nreverse = true\n')


def test_a_value_that_does_not_come_out_is_refused(tmp_path):
    path = str(tmp_path / "b.toml")
    with pytest.raises(ConfigError, match="did not come out"):
        check_values('[imu]\nalignment = ["+x"]\n', {"imu": {"alignment": ["+x", "+y", "+z"]}}, path)
    write_values("[imu]\naddress = 104\n", {"imu": {"address": 105}}, path)
    assert tomllib.loads(open(path).read())["imu"]["address"] == 105
    assert os.listdir(str(tmp_path)) == ["b.toml"]
