"""Estimator settings: defaults with units, unknown names rejected (MicroPython-safe)."""

from sbmb.checks import typed_like
from sbmb.errors import ConfigError


def resolve_settings(cls, given):
    """Returns the settings dict for estimator class `cls`: its SETTINGS defaults overridden by `given`.

    `cls.SETTINGS` maps name -> (default, "unit — meaning"). An unknown name raises ConfigError that
    names the estimator, the setting and the known ones; a value of the wrong kind, not finite or out of
    range raises too (sbmb.checks).
    """
    known = cls.SETTINGS
    values = {}
    for name in known:
        values[name] = known[name][0]
    for name in given:
        if name not in known:
            raise ConfigError(
                "%s: unknown setting %r (known: %s)" % (cls.__name__, name, ", ".join(sorted(known)))
            )
        values[name] = typed_like(given[name], known[name][0], "%s: setting %r (%s)"
                                  % (cls.__name__, name, known[name][1]))
    return values
