import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

import pytest

from sbmb import compiled

# `SBMB_COMPILED=1 pytest ...`: the tests run on the compiled build (tools/build_fast.py), which must pass
# them as Python does; without it they run as Python (tests/test_compiled.py checks the build apart).
if compiled.requested() and compiled.enable() is None:
    raise pytest.UsageError("SBMB_COMPILED is set but there is no compiled build: python tools/build_fast.py")


@pytest.fixture(autouse=True, scope="session")
def _own_config_home(tmp_path_factory):
    """The live view's token file (and any other per-user file) goes to a temporary folder, never the
    home of whoever runs the tests; subprocesses inherit it."""
    os.environ["XDG_CONFIG_HOME"] = str(tmp_path_factory.mktemp("config"))
