#!/usr/bin/env python3
"""Builds the optional compiled build of the simulation's hot modules: the same src/sbmb .py files,
compiled by Cython in pure-Python mode (types only from the augmenting .pxd files in tools/fast_pxd, if
any), into build/compiled with a stamp of each source's SHA-256 (sbmb.compiled loads a module only
while its .py still has that hash). Offline only: the bike's runtime never loads it.

Usage: .venv/bin/python tools/build_fast.py [--out DIR] [--jobs N] [--modules NAME ...] [--check]
Then: `sbmb --compiled sim ...` (or SBMB_COMPILED=1). Needs Cython (pip install 'sbmb[compiled]'), a C
compiler, a C++17 one (the CSV log's text: tools/fast_pxd/cxx_csv_text.pxd) and Python's headers. Only
changed modules are rebuilt.
"""

import argparse
import hashlib
import json
import os
import re
import shutil
import sys
import sysconfig

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
SRC = os.path.join(REPO, "src")
PXD = os.path.join(REPO, "tools", "fast_pxd")
sys.path.insert(0, SRC)

from sbmb import compiled  # noqa: E402  (this checkout's, not an installed one)

# The modules a simulated period runs through, measured one group at a time with `sbmb bench
# sim_speed` (docs/simulation.md).
MODULES = (
    # the simulated board, plant, actuators, battery and IMU model
    "sbmb.sim.board", "sbmb.sim.timing", "sbmb.core.clock", "sbmb.sim.plant", "sbmb.sim.winding",
    "sbmb.control.model", "sbmb.sim.riding_plant", "sbmb.control.whipple", "sbmb.sim.actuators",
    "sbmb.sim.battery", "sbmb.control.actuator_model", "sbmb.sim.imu_model", "sbmb.sim.kinematics",
    "sbmb.hal.saturation",
    # the loop: controllers, supervisor, failsafes, telemetry row, CSV
    "sbmb.control.driver_model", "sbmb.control.state_feedback", "sbmb.control.pid", "sbmb.control.riding",
    "sbmb.control.ride", "sbmb.control.wheel_speed", "sbmb.control.speed_estimate", "sbmb.control.drive",
    "sbmb.control.steer_servo", "sbmb.control.controllers",
    "sbmb.core.supervisor", "sbmb.core.failsafe", "sbmb.core.watchdog", "sbmb.core.arming",
    "sbmb.core.finite", "sbmb.core.stop", "sbmb.core.balance", "sbmb.core.telemetry", "sbmb.core.loop",
    "sbmb.core.messages", "sbmb.assembly", "sbmb.logs.sinks", "sbmb.hal.imu_frames",
    # the estimators but the error-state AHRS and its matrix helpers (sbmb ride's: compiled, any of them
    # made the ride slower); the quaternion helpers typed (untyped, they made it slower too)
    "sbmb.fusion.quaternion", "sbmb.fusion.kalman2", "sbmb.fusion.tilt", "sbmb.fusion.samples",
    "sbmb.fusion.settings", "sbmb.fusion.sources", "sbmb.fusion.registry", "sbmb.fusion.complementary",
    "sbmb.fusion.accel_tilt", "sbmb.fusion.gyro_integration", "sbmb.fusion.lowpass", "sbmb.fusion.inertial",
    "sbmb.fusion.compass", "sbmb.fusion.quaternion_complementary",
)
# Python's semantics kept: annotations are not types, ** and / as in Python; no fused multiply-add,
# so each float operation rounds as CPython's does (bit for bit, on any machine); the C math functions
# tools/fast_pxd/pymath.pxd calls are the C library's, as Python's math module calls them (not folded
# into constants, no sin and cos merged into one sincos).
DIRECTIVES = {"language_level": 3, "annotation_typing": False, "binding": True}
CFLAGS = ["-O2", "-ffp-contract=off"] + ["-fno-builtin-" + f for f in ("sin", "cos", "tan", "tanh", "exp",
                                                                       "log", "sincos")]


def source_of(name):
    return os.path.join(SRC, *name.split(".")) + ".py"


def pxd_of(name):
    path = os.path.join(PXD, *name.split(".")) + ".pxd"
    return path if os.path.isfile(path) else None


def needs_of(name):
    """The modules whose extension types name's .pxd cimports (`from sbmb.X cimport ...`)."""
    if not pxd_of(name):
        return []
    with open(pxd_of(name)) as f:
        return sorted(set(m.group(1) for m in re.finditer(r"^\s*from\s+(sbmb(?:\.\w+)+)\s+cimport\b",
                                                          f.read(), re.M)))


def shared_sources():
    """The .pxd files in tools/fast_pxd that are no module's (pymath.pxd), which any module's may cimport,
    and the C++ headers they include."""
    return sorted(os.path.join(PXD, f) for f in os.listdir(PXD) if f.endswith((".pxd", ".h")))


def is_cxx(name):
    """True when name's .pxd cimports a C++ kernel (tools/fast_pxd/cxx_*.pxd): it is compiled as C++."""
    if not pxd_of(name):
        return False
    with open(pxd_of(name)) as f:
        return re.search(r"^\s*cimport\s+cxx_\w+", f.read(), re.M) is not None


def extension(name, extension_class):
    """The setuptools Extension that compiles name (C, or C++17 for a C++ kernel's user)."""
    sources = [os.path.relpath(source_of(name), REPO)]
    if is_cxx(name):
        return extension_class(name, sources, language="c++", include_dirs=[PXD],
                               extra_compile_args=CFLAGS + ["-std=c++17"])
    return extension_class(name, sources, extra_compile_args=CFLAGS)


def build_key(name, source_sha256, cython_version):
    """What the compiled module depends on: its .py, its .pxd and the shared ones, Cython, the directives
    and flags."""
    h = hashlib.sha256()
    for part in (source_sha256,
                 compiled.source_hash(pxd_of(name)) if pxd_of(name) else "",
                 " ".join(compiled.source_hash(p) for p in shared_sources()),
                 " ".join(compiled.source_hash(pxd_of(n)) for n in needs_of(name)),  # their layouts
                 cython_version, json.dumps(DIRECTIVES, sort_keys=True), " ".join(CFLAGS)):
        h.update(part.encode() + b"\0")
    return h.hexdigest()


def _stamp(out):
    return compiled.read_stamp(out) or {"modules": {}}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", default=compiled.DEFAULT_DIR, help="build folder (default: build/compiled)")
    ap.add_argument("--jobs", type=int, default=os.cpu_count() or 1, help="parallel compilers")
    ap.add_argument("--modules", nargs="+", metavar="NAME", default=list(MODULES),
                    help="modules to build (default: the hot modules)")
    ap.add_argument("--check", action="store_true",
                    help="only say whether the build is current (exit 1 if not)")
    args = ap.parse_args(argv)
    for name in args.modules:
        if not os.path.isfile(source_of(name)):
            print("build_fast: --modules: %s: no such module under %s" % (name, SRC), file=sys.stderr)
            return 2
        with open(source_of(name)) as f:
            if "__file__" in f.read():  # compiled, __file__ is the .so in the build, not the package
                print("build_fast: --modules: %s uses __file__, which a compiled build moves" % name,
                      file=sys.stderr)
                return 2
    for name in args.modules:
        missing = [n for n in needs_of(name) if n not in args.modules]
        if missing:
            print("build_fast: --modules: %s uses the types of %s: build them too"
                  % (name, ", ".join(missing)), file=sys.stderr)
            return 2
    try:
        import Cython
        from Cython.Build import cythonize
        from setuptools import Distribution, Extension
    except ImportError as exc:
        print("build_fast: needs %s: pip install 'sbmb[compiled]'" % exc.name, file=sys.stderr)
        return 2
    if not os.path.isfile(os.path.join(sysconfig.get_paths()["include"], "Python.h")):
        print("build_fast: Python.h not found in %s (install the Python development headers)"
              % sysconfig.get_paths()["include"], file=sys.stderr)
        return 2
    cxx = (sysconfig.get_config_var("CXX") or "c++").split()[0]
    needs_cxx = [n for n in args.modules if is_cxx(n)]
    if needs_cxx and shutil.which(cxx) is None:
        print("build_fast: a C++17 compiler is needed for %s (%s not found; Debian: apt-get install g++)"
              % (", ".join(needs_cxx), cxx), file=sys.stderr)
        return 2
    out = os.path.abspath(args.out)
    stamp = _stamp(out)
    hashes = {name: compiled.source_hash(source_of(name)) for name in args.modules}
    keys = {name: build_key(name, hashes[name], Cython.__version__) for name in args.modules}
    todo = [n for n in args.modules if stamp["modules"].get(n, {}).get("key") != keys[n]
            or not os.path.isfile(os.path.join(out, stamp["modules"][n]["file"]))]
    if args.check:
        print("build_fast: %s" % ("current (%d modules)" % len(args.modules) if not todo
                                  else "%d of %d modules to build: %s" % (len(todo), len(args.modules),
                                                                          ", ".join(todo))))
        return 1 if todo else 0
    if todo:
        print("build_fast: compiling %d modules into %s" % (len(todo), out), file=sys.stderr)
        os.chdir(REPO)  # relative sources: the C files go to OUT/c/src/sbmb/...
        extensions = [extension(n, Extension) for n in todo]
        modules = cythonize(extensions, compiler_directives=DIRECTIVES, include_path=[PXD],
                            build_dir=os.path.join(out, "c"), nthreads=args.jobs, quiet=True,
                            force=True)
        dist = Distribution({"ext_modules": modules, "script_args": ["build_ext"]})
        cmd = dist.get_command_obj("build_ext")
        cmd.build_lib = os.path.join(out, "lib")
        cmd.build_temp = os.path.join(out, "tmp")
        cmd.parallel = args.jobs
        cmd.ensure_finalized()
        cmd.run()
    for name in args.modules:
        rel = os.path.join("lib", *name.split(".")) + compiled.ext_suffix()
        stamp["modules"][name] = {"file": rel, "sha256": hashes[name], "key": keys[name],
                                  "needs": needs_of(name)}  # the finder loads it only with them
    stamp.update({"ext_suffix": compiled.ext_suffix(), "cython": Cython.__version__,
                  "python": sys.version.split()[0]})
    tmp = os.path.join(out, compiled.STAMP + ".tmp")
    with open(tmp, "w") as f:
        json.dump(stamp, f, indent=1, sort_keys=True)
    os.replace(tmp, os.path.join(out, compiled.STAMP))
    print("build_fast: %d modules current in %s (%d compiled now); use: sbmb --compiled COMMAND"
          % (len(args.modules), out, len(todo)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
