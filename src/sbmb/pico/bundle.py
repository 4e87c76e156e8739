"""`sbmb pico bundle`: the folder a Pico needs (desk side, CPython).

    main.py            starts sbmb.pico.runtime
    run.json           controller, filter, duration (none: until reset)
    bike.json          the bike configuration, checked here (sbmb.pico.config), its loop at the board
                       file's [loop] rate_hz (sbmb.pico.rate)
    board.json         the pico board file, checked here (sbmb.hal.pico_board), the IMU's sample rate
                       capped to the loop's
    gains.json         the gains for that configuration and rate, checked here
    calibration.json   the IMU calibration, when given
    lib/sbmb/...       the runtime's modules compiled with mpy-cross (-march=armv6m: the RP2040's
                       Cortex-M0+) to .mpy, the bytecode version MicroPython 1.28 loads

The modules are the import closure of sbmb.pico.runtime and of the chosen estimator's module (every
`import sbmb...` in them, also those inside functions), found in the sources, so nothing the loop needs
is left behind; the Pico loads only those it imports.
"""

import ast
import json
import os
import shutil
import subprocess

from sbmb.atomic import write_text_atomic
from sbmb.errors import UserError
from sbmb.fusion.sources import SOURCES
from sbmb.pico.config import config_data
from sbmb.pico.rate import prepare

SRC = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))  # the sbmb package
ROOT_MODULE = "sbmb.pico.runtime"
MAIN_PY = "import sbmb.pico.runtime\nsbmb.pico.runtime.main()\n"
MPY_ARCH = "armv6m"
# The estimators that never read the magnetometer: their bundles turn the AK8963 off ([imu] mag = false in
# board.json), so that no period spends its part of the IMU read on it (~0.4 ms of the ~2.9 ms the
# emulated RP2040 takes for the read), nor faults on a magnetometer nothing uses.
MAG_FREE = ("accel", "complementary", "kalman2")


def _bike_data(params):
    """The configuration for the Pico, named by its file's name only: the desk's path means nothing on
    the board, and the same bundle comes out of every checkout."""
    data = config_data(params)
    data["source"] = os.path.basename(str(data["source"]))
    return data


def module_path(name):
    """The source file of an sbmb module or package, or None when there is none."""
    rel = os.path.join(*name.split(".")[1:]) if "." in name else ""
    for candidate in (os.path.join(SRC, rel + ".py"), os.path.join(SRC, rel, "__init__.py")):
        if os.path.isfile(candidate):
            return candidate
    return None


def _imports(path):
    names = []
    for node in ast.walk(ast.parse(open(path).read(), path)):
        if isinstance(node, ast.Import):
            names += [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom) and node.module and not node.level:
            names.append(node.module)
            names += [node.module + "." + a.name for a in node.names]  # a module imported from its package
    return [n for n in names if n == "sbmb" or n.startswith("sbmb.")]


def runtime_modules(roots=(ROOT_MODULE,)):
    """Every sbmb module the roots may import, packages included, sorted."""
    seen, todo = set(), list(roots)
    while todo:
        name = todo.pop()
        if name in seen or module_path(name) is None:
            continue
        seen.add(name)
        parts = name.split(".")
        todo += [".".join(parts[:k]) for k in range(1, len(parts))]  # the packages above it
        todo += _imports(module_path(name))
    return sorted(seen)


def compile_module(name, out_dir, mpy_cross=None):
    """name's source compiled to out_dir/lib/<path>.mpy; returns the written path."""
    if mpy_cross is None:
        try:
            from mpy_cross import mpy_cross
        except (ImportError, SystemExit):
            raise UserError("mpy-cross is not installed: pip install 'sbmb[pico]' (mpy-cross 1.28, the .mpy "
                            "version MicroPython 1.28 loads)")
    src = module_path(name)
    rel = os.path.relpath(src, os.path.dirname(SRC))[:-3] + ".mpy"
    out = os.path.join(out_dir, "lib", rel)
    os.makedirs(os.path.dirname(out), exist_ok=True)
    proc = subprocess.run([mpy_cross, "-march=" + MPY_ARCH, "-o", out, "-s", rel[:-4] + ".py", src],
                          capture_output=True, text=True)
    if proc.returncode != 0:
        raise RuntimeError("mpy-cross failed on %s:\n%s" % (src, proc.stderr))
    return out


def write_bundle(out_dir, controller="lqr-fast", estimator="kalman2", config=None, board="pico", gains=None,
                 calibration=None, duration_s=None, run_extra=None, rate_hz=None, prepared=None):
    """Writes the folder; returns {"files": n, "bytes": total, "modules": n}. Every input is checked here
    (one line naming the file and field), so the Pico only reads files the desk has accepted. The loop
    runs at `rate_hz` or the board file's `[loop] rate_hz` (sbmb.pico.rate.prepare: the configuration,
    gains and board file for that rate); `prepared`: a PicoRun already made (instead of `config`, `board`,
    `gains`, `rate_hz`)."""
    if prepared is None:
        prepared = prepare(config, gains, board, rate_hz)
    params, gains_data, board_config = prepared.params, prepared.gains, prepared.board
    if estimator in MAG_FREE:
        board_config = dict(board_config, imu=dict(board_config.get("imu", {}), mag=False))
    run = {"controller": controller, "filter": estimator, "duration_s": duration_s}
    if calibration:
        from sbmb.calibration.apply import load_calibration

        load_calibration(calibration, sensor="%s:MPU-9250" % board_config.get("name", "pico"))
        run["calibration"] = "calibration.json"
    run.update(run_extra or {})
    if os.path.isdir(os.path.join(out_dir, "lib")):
        shutil.rmtree(os.path.join(out_dir, "lib"))
    os.makedirs(out_dir, exist_ok=True)
    files = {
        "main.py": MAIN_PY,
        "run.json": json.dumps(run),
        "bike.json": json.dumps(_bike_data(params)),
        "board.json": json.dumps(dict((k, v) for k, v in board_config.items() if k != "_path")),
        "gains.json": json.dumps(gains_data),
    }
    if calibration:
        files["calibration.json"] = open(calibration).read()
    for name, text in files.items():
        write_text_atomic(os.path.join(out_dir, name), text)
    modules = runtime_modules((ROOT_MODULE, SOURCES[estimator][0]))  # the estimator is imported by name
    for name in modules:
        compile_module(name, out_dir)
    return folder_size(out_dir, len(modules))


def folder_size(out_dir, modules):
    n = total = 0
    for d, _dirs, names in os.walk(out_dir):
        for f in names:
            n += 1
            total += os.path.getsize(os.path.join(d, f))
    return {"files": n, "bytes": total, "modules": modules}
