"""The optional compiled build of the simulation's hot modules (tools/build_fast.py), for offline commands.

The build compiles the same .py files with Cython into its own folder (default: the checkout's
build/compiled), beside a stamp (stamp.json) that holds each module's source SHA-256. `enable()` puts
a finder first on sys.meta_path that loads a module from that folder only when the .py the import
system would load has exactly that hash, and only for this interpreter's extension suffix; any other
module, an edited one above all, is imported from its .py as always. So a stale build can slow a run
down, never change what it computes. The bike's runtime never calls this (`sbmb run`, the Pico).

`SBMB_COMPILED=1` (or `sbmb --compiled`) turns it on for a command; `enable()` sets it, so that the
worker processes a sweep spawns (sbmb.sim.parallel) use the same build.
"""

import hashlib
import importlib
import importlib.machinery
import importlib.util
import json
import os
import sys

ENV = "SBMB_COMPILED"
STAMP = "stamp.json"
DEFAULT_DIR = os.path.join(os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__)))),
                           "build", "compiled")


def source_hash(path):
    """SHA-256 (hex) of a file's bytes."""
    with open(path, "rb") as f:
        return hashlib.sha256(f.read()).hexdigest()


def ext_suffix():
    """This interpreter's suffix for extension modules (".cpython-311-x86_64-linux-gnu.so")."""
    return importlib.machinery.EXTENSION_SUFFIXES[0]


class CompiledFinder:
    """Meta-path finder: the build's module when its source is unchanged, else nothing (the normal
    import goes on). `stale`: the modules refused because their .py changed since the build; `held`:
    those refused because a module whose extension types they use (their stamp's "needs") is not
    loaded, or cannot be loaded, from the build."""

    def __init__(self, build_dir, modules):
        self.build_dir = build_dir
        self.modules = modules  # name -> {"file": path in build_dir, "sha256": of the .py, "needs": [...]}
        self.stale = []
        self.held = []

    def _so(self, name, path):
        """The build's extension of module name (found on path) if its .py is unchanged, else None."""
        entry = self.modules.get(name)
        if entry is None:
            return None
        spec = importlib.machinery.PathFinder.find_spec(name, path)
        if spec is None or not (spec.origin or "").endswith(".py"):
            return None
        if source_hash(spec.origin) != entry["sha256"]:
            if name not in self.stale:
                self.stale.append(name)
            return None
        so = os.path.join(self.build_dir, entry["file"])
        return so if os.path.isfile(so) else None

    def _usable(self, name, seen=()):
        """True when module name is, or will be, imported from this build, with what it needs."""
        module = sys.modules.get(name)
        if module is not None:
            origin = getattr(getattr(module, "__spec__", None), "origin", None) or ""
            return origin == os.path.join(self.build_dir, self.modules.get(name, {}).get("file", "?"))
        if name in seen or name not in self.modules:
            return False
        package = importlib.import_module(name.rpartition(".")[0])  # an sbmb package: as its import would
        if self._so(name, getattr(package, "__path__", None)) is None:
            return False
        return all(self._usable(need, seen + (name,)) for need in self.modules[name].get("needs", ()))

    def find_spec(self, name, path=None, target=None):
        so = self._so(name, path)
        if so is None:
            return None
        if not all(self._usable(need, (name,)) for need in self.modules[name].get("needs", ())):
            if name not in self.held:
                self.held.append(name)
            return None
        loader = importlib.machinery.ExtensionFileLoader(name, so)
        return importlib.util.spec_from_file_location(name, so, loader=loader)


def read_stamp(build_dir):
    """The build's stamp, or None when there is no build for this interpreter."""
    try:
        with open(os.path.join(build_dir, STAMP)) as f:
            stamp = json.load(f)
    except (OSError, ValueError):
        return None
    if stamp.get("ext_suffix") != ext_suffix() or not isinstance(stamp.get("modules"), dict):
        return None
    return stamp


def finder():
    """The installed CompiledFinder, or None."""
    for f in sys.meta_path:
        if isinstance(f, CompiledFinder):
            return f
    return None


def enable(build_dir=None):
    """Install the finder for the build in build_dir (default: $SBMB_COMPILED if it is a folder, else
    the checkout's build/compiled). Returns it, or None when there is no usable build. Modules already
    imported stay as they are."""
    present = finder()
    if present is not None:
        return present
    if build_dir is None:
        value = os.environ.get(ENV, "")
        build_dir = value if os.path.isdir(value) else DEFAULT_DIR
    build_dir = os.path.abspath(build_dir)
    stamp = read_stamp(build_dir)
    if stamp is None:
        return None
    f = CompiledFinder(build_dir, stamp["modules"])
    sys.meta_path.insert(0, f)
    os.environ[ENV] = build_dir  # spawned workers (sbmb.sim.parallel) enable the same build
    return f


def requested():
    """True when the environment asks for the compiled build ($SBMB_COMPILED set, not 0)."""
    return os.environ.get(ENV, "0") not in ("", "0")


def enable_if_requested():
    """enable() when requested(); the finder or None."""
    return enable() if requested() else None


def loaded():
    """The names of the sbmb modules imported from a compiled build, sorted."""
    return sorted(name for name, m in list(sys.modules.items())
                  if name.startswith("sbmb.")
                  and isinstance(getattr(getattr(m, "__spec__", None), "loader", None),
                                 importlib.machinery.ExtensionFileLoader))


def describe():
    """One line: whether this process runs compiled modules, how many, and which were stale."""
    f = finder()
    names = loaded()
    if f is None and not names:
        return "pure Python (no compiled build in use)"
    where = f.build_dir if f else "?"
    if f is not None and f.build_dir == DEFAULT_DIR:
        where = os.path.join("build", "compiled")
    text = "%d modules compiled (the build in %s)" % (len(names), where)
    if f is not None and f.stale:
        text += "; as Python (source changed since the build): %s" % ", ".join(sorted(f.stale))
    if f is not None and f.held:
        text += "; as Python (a module whose types they use runs as Python): %s" % ", ".join(sorted(f.held))
    return text
