"""Boards are data: a TOML file names the factory that builds the board and holds its settings.

`open_board("sim" | "pi" | "bridge" | PATH, **options)` reads `src/sbmb/data/boards/NAME.toml` (or the
file at PATH), imports its `factory = "module:function"` and calls `function(board_config, **options)`.
The factory must be one of the project's own boards (FACTORIES): a board file is configuration, never
a way to run arbitrary code.
The object returned follows the board contract of docs/architecture.md.
"""

import importlib
import os

from sbmb.errors import ConfigError
from sbmb.tomlfile import read_toml

BOARDS_DIR = os.path.join(os.path.dirname(os.path.abspath(__file__)), "data", "boards")
FACTORIES = ("sbmb.sim.board:open_sim_board", "sbmb.hal.pi_board:open_pi_board",
             "sbmb.hal.bridge.board:open_bridge_board", "sbmb.hal.pico_board:open_pico_board")


def board_names():
    return sorted(f[:-5] for f in os.listdir(BOARDS_DIR) if f.endswith(".toml"))


def board_path(name_or_path):
    """The TOML file of a board given by name (one of board_names()) or by path."""
    if os.path.sep in name_or_path or name_or_path.endswith(".toml"):
        return name_or_path
    path = os.path.join(BOARDS_DIR, name_or_path + ".toml")
    if not os.path.exists(path):
        raise ConfigError("unknown board %r (known: %s, or a path to a board TOML)"
                          % (name_or_path, ", ".join(board_names())))
    return path


def load_board_config(name_or_path):
    path = board_path(name_or_path)
    config = read_toml(path, "board file")
    factory = config.get("factory")
    if factory not in FACTORIES:
        raise ConfigError('%s: factory = %r is not one of sbmb\'s boards (%s)'
                          % (path, factory, ", ".join(FACTORIES)))
    config["_path"] = path
    return config


def open_board(name_or_path, **options):
    config = load_board_config(name_or_path)
    module_name, func_name = config["factory"].split(":", 1)
    try:
        factory = getattr(importlib.import_module(module_name), func_name)
    except (ImportError, AttributeError) as exc:
        raise ConfigError("%s: factory %r cannot be loaded: %s"
                          % (config["_path"], config["factory"], exc)) from None
    return factory(config, **options)


def imu_identity(name_or_path):
    """The identity calibration files carry for a board's IMU: "<board name>:MPU-9250"; the board's
    `name` key, so `--board pi` and `--board /etc/sbmb/pi.toml` name the same sensor."""
    return "%s:MPU-9250" % load_board_config(name_or_path).get("name", name_or_path)
