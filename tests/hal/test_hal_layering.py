"""The runtime hal layer holds drivers and board code only: no build tools, no subprocesses, no paths
into the source tree (the simavr harness lives in sbmb.sim), and each MPU-9250 fact in one table."""

import os
import re

import sbmb.hal

HAL = os.path.dirname(sbmb.hal.__file__)


def hal_sources():
    for root, _dirs, files in os.walk(HAL):
        for name in files:
            if name.endswith(".py"):
                path = os.path.join(root, name)
                yield os.path.relpath(path, HAL), open(path).read()


def test_no_subprocess_make_or_checkout_paths_in_hal():
    for name, text in hal_sources():
        assert "subprocess" not in text, name
        assert ('"make"' not in text
                and "firmware/arduino" not in text.replace("firmware/arduino/sbmb_bridge", "")), name


def test_full_scale_tables_and_the_asa_formula_live_in_imu_frames_only():
    """16384 LSB/g (the +-2 g sensitivity) and 131 LSB/(deg/s), and the ASA formula (ASA - 128) / 256 + 1."""
    for name, text in hal_sources():
        if name == "imu_frames.py":
            continue
        assert not re.search(r"\b16384\b|\b131\.0\b|\b8192\.0\b|\b65\.5\b", text), name
        assert "- 128) / 256" not in text, name
    import sbmb.sim

    for name in ("emulated_mpu9250", "imu_model"):  # the sources (on a compiled build __file__ is its .so)
        text = open(os.path.join(os.path.dirname(sbmb.sim.__file__), name + ".py")).read()
        assert not re.search(r"\b16384\.0\b|\b131\.0\b", text) and "- 128) / 256" not in text, name
