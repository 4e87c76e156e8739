"""Estimators by name, for `--filter NAME` options."""

from sbmb.errors import ConfigError
from sbmb.fusion.complementary import ComplementaryFilter
from sbmb.fusion.kalman2 import Kalman2

ESTIMATORS = {
    "complementary": ComplementaryFilter,
    "kalman2": Kalman2,
}


def make_estimator(name, **settings):
    """A new estimator of the given name; ConfigError names the known ones."""
    if name not in ESTIMATORS:
        raise ConfigError("unknown estimator %r (known: %s)" % (name, ", ".join(sorted(ESTIMATORS))))
    return ESTIMATORS[name](**settings)
