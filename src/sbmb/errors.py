"""Errors a user can act on. The CLI prints them without a traceback and exits 2."""


class UserError(Exception):
    """A problem the user can fix: a bad file, field, option or byte, named in the message."""


class ConfigError(UserError):
    """A configuration file or setting is wrong; the message names the file and key."""


class SensorFault(Exception):
    """A sensor stopped answering or answers nonsense; the supervisor stops the motors."""
