"""Builds the firmware, the simavr harness and the host frame-parser test once per session, outside the
source tree. These tests need the Debian packages of tools/test.sh (gcc-avr, avr-libc,
arduino-core-avr, simavr, libsimavr-dev); they fail, never skip, when those are missing."""

import os
import subprocess

import pytest

from sbmb.sim.simavr_harness import FIRMWARE_DIR, Harness, build_firmware

HERE = os.path.dirname(os.path.abspath(__file__))


@pytest.fixture(scope="session")
def firmware(tmp_path_factory):
    build = str(tmp_path_factory.mktemp("firmware"))
    paths = build_firmware(build)
    paths["build"] = build
    host = os.path.join(build, "frame_vectors")
    subprocess.run(["gcc", "-O2", "-Wall", "-I", os.path.join(FIRMWARE_DIR, "sbmb_bridge"),
                    os.path.join(HERE, "frame_vectors.c"),
                    os.path.join(FIRMWARE_DIR, "sbmb_bridge", "frame.c"), "-o", host], check=True)
    paths["frame_vectors"] = host
    return paths


@pytest.fixture
def harness(firmware):
    h = Harness(firmware["harness"], firmware["bridge"])
    yield h
    h.close()
