"""Lazy sub-commands: a registry {name: (module, one-line help)} whose modules are imported only when
their command runs, so one broken or uninstallable command never stops the others (`sbmb run` above all).

A module provides `add_arguments(parser)` and `run(args) -> int`; a module that groups sub-commands of
its own (`sbmb bench NAME`) provides `SUBCOMMANDS`, a registry of the same shape, and `SUBCOMMAND_KEY`,
the attribute its run function finds the chosen one's run under.
"""

import importlib

from sbmb.errors import UserError


class LoadError(UserError):
    """A command that cannot be loaded; `what` names it ("sbmb bench ride")."""

    def __init__(self, what, message):
        UserError.__init__(self, message)
        self.what = what

# The package that brings a missing third-party module, and the extra that installs it.
EXTRA_OF = {
    "numpy": "design", "scipy": "design", "control": "design", "threadpoolctl": "design", "filterpy": "test",
    "matplotlib": "plot",
    "vqf": "bench", "imufusion": "bench", "ahrs": "bench", "mpu9250": "bench",
    "smbus2": "pi", "gpiozero": "pi", "lgpio": "pi",
}


def load_module(what, module_name):
    """The module behind a command; a missing module or dependency is a one-line UserError."""
    try:
        return importlib.import_module(module_name)
    except ModuleNotFoundError as exc:
        missing = (exc.name or "").split(".")[0]
        if module_name == exc.name or module_name.startswith((exc.name or "?") + "."):
            raise LoadError(what, "not available in this install (module %s missing)" % module_name) from None
        extra = EXTRA_OF.get(missing)
        hint = "pip install 'sbmb[%s]'" % extra if extra else "pip install %s" % missing
        raise LoadError(what, "needs the Python package %r, which is not installed: %s"
                        % (missing, hint)) from None


def add_parsers(subparsers, registry, argv, run_key, what):
    """One sub-parser per registry entry (help only); the one argv names also gets its module's
    arguments and its run function under run_key. argv: the arguments after the parent's name."""
    chosen, rest = chosen_name(argv, registry)
    for name, (module_name, help_text) in registry.items():
        parser = subparsers.add_parser(name, help=help_text, description=help_text)
        if name != chosen:
            continue
        module = load_module("%s %s" % (what, name), module_name)
        module.add_arguments(parser)
        parser.set_defaults(**{run_key: module.run})
        nested = getattr(module, "SUBCOMMANDS", None)
        if nested is not None:
            sub = parser.add_subparsers(dest=module.SUBCOMMAND_KEY.strip("_"), metavar=name.upper(),
                                        required=True)
            add_parsers(sub, nested, rest, module.SUBCOMMAND_KEY, "%s %s" % (what, name))


def chosen_name(argv, registry):
    """(the first argument, if it names a registry entry, else None; the arguments after it). Options
    before it take no values."""
    for i, arg in enumerate(argv):
        if not arg.startswith("-"):
            return (arg if arg in registry else None), argv[i + 1:]
    return None, []
