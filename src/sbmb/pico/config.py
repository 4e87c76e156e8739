"""The bike configuration as the Pico reads it: the desk's checked `Params` written as JSON by the
bundle (`config_data`), read back into attribute bags (`Config`) with the same `as_dict()`, so the gains
check (sbmb.control.gains.check_gains) compares the same values on both. MicroPython-safe.

Only the attribute bags are kept, not the JSON's dicts: their keys are heap strings beside the attribute
names, which would stay on the Pico's heap for every collection to scan."""


class Section:
    def __init__(self, values):
        for key in values:
            setattr(self, key, values[key])


class Config:
    """`source`: where it came from; one Section per section, every key (None: derived at run time)."""

    def __init__(self, data):
        self.source = data["source"]
        sections = data["sections"]
        for name in sections:
            setattr(self, name, Section(sections[name]))

    def as_dict(self):
        """As sbmb.params.Params.as_dict(): the values given or defaulted, None left out."""
        out = {}
        for name, section in self.__dict__.items():
            if isinstance(section, Section):
                values = section.__dict__
                out[name] = dict((k, values[k]) for k in values if values[k] is not None)
        return out


def config_data(params):
    """The JSON-ready data of a Params (every section's every key, None included)."""
    return {"source": params.source,
            "sections": dict((name, getattr(params, name).as_dict()) for name in params.as_dict())}
