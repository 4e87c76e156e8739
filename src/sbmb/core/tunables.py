"""Tunable parameters: what the live view and the RC link's line protocol may change while the bike runs.

A tunable has a name (`group.key`, lower case, letters from `NAME_CHARS` so that a phone terminal can
type it between RC-app characters), a unit, a range [lo, hi] and three values:

- `value`: the one last requested;
- `applied`: the one the loop runs with (set in the loop thread when the change is swapped in);
- `saved`: the one a restart loads (the overlay file's, else the configuration's `default`).

Its state is `pending` (requested, not yet swapped in), `applied` (running, not saved) or `saved`.
The overlay is a TOML file of the values that differ from the configuration, with the controller it
belongs to (`controller_name`); `overlay_text()` writes it, `load_overlay(data, path)` checks a parsed one.
A change swapped into the loop is logged as text (`format_change`, the telemetry row's `param_change`)
that `sbmb replay` reads back (`parse_changes`). This module only holds and checks values:
`sbmb.live.tuning.Tuner` moves them into the loop. MicroPython-safe.
"""

from sbmb import checks
from sbmb.core.messages import CHANGE_SEPARATOR
from sbmb.errors import ConfigError, UserError

SAVED = "saved"
PENDING = "pending"
APPLIED = "applied"

NAME_CHARS = "abcdefghijklmnopqrstuvwyz0123456789._"  # no "x": the RC app's disarm character


class Tunable:
    """One parameter. `apply(value)` puts a value into the running controller (loop thread only);
    `redesign`: a change needs new gains computed first (an LQR weight)."""

    def __init__(self, name, default, unit, lo, hi, apply, help="", redesign=False):
        for c in name:
            if c not in NAME_CHARS:
                raise ValueError("tunable name %r: %r is not one of %r" % (name, c, NAME_CHARS))
        # the default is the running controller's value (its gains file's, or the configuration's)
        checks.number(default, "%s: the controller's value (from its gains or the configuration)" % name, lo,
                      hi)
        self.name = name
        self.default = default
        self.unit = unit
        self.lo = lo
        self.hi = hi
        self.apply = apply
        self.help = help
        self.redesign = redesign
        self.value = self.applied = self.saved = default
        self.requested = 0  # requests made; the loop sets applied_request when it swaps one in
        self.applied_request = 0
        self.applied_at_s = None  # monotonic time of the last swap (for the round-trip benchmark)
        self.error = ""  # why the last request was refused after it was accepted (a failed redesign)

    def state(self):
        if self.applied_request != self.requested:
            return PENDING
        return SAVED if same(self.applied, self.saved) else APPLIED

    def as_dict(self):
        return {"name": self.name, "value": self.value, "unit": self.unit, "min": self.lo, "max": self.hi,
                "state": self.state(), "applied_value": self.applied, "saved_value": self.saved,
                "default": self.default, "error": self.error, "help": self.help}


class Tunables:
    """The registry, in the order tunables were added. `controller`: the controller they belong to."""

    def __init__(self, controller):
        self.controller = controller
        self._items = []
        self._by_name = {}
        self._rules = []

    def add(self, tunable):
        if tunable.name in self._by_name:
            raise ValueError("tunable %s added twice" % tunable.name)
        self._items.append(tunable)
        self._by_name[tunable.name] = tunable
        return tunable

    def __iter__(self):
        return iter(self._items)

    def names(self):
        return [t.name for t in self._items]

    def get(self, name):
        t = self._by_name.get(name)
        if t is None:
            raise UserError("unknown parameter %r (known: %s)" % (name, ", ".join(self.names())))
        return t

    def check(self, name, value):
        """The value as a float if it is a finite number (not text, not a bool) in range; UserError
        saying why not otherwise."""
        t = self.get(name)
        number = checks.number(value, name)
        if not t.lo <= number <= t.hi:
            raise UserError("%s: %s %s is out of range [%s, %s]"
                            % (name, fmt(number), t.unit, fmt(t.lo), fmt(t.hi)))
        return number

    def add_rule(self, names, rule):
        """A check of several tunables together (gains that must balance as a set): rule(values, changed)
        gets the names' values in order and the names being changed, and returns "" or why not."""
        for name in names:
            self.get(name)
        self._rules.append((tuple(names), rule))

    def check_together(self, changes):
        """UserError from the first rule that {name: value} breaks, the other tunables at their last
        requested value."""
        for names, rule in self._rules:
            if changes and not any(n in changes for n in names):
                continue
            values = [changes[n] if n in changes else self._by_name[n].value for n in names]
            refusal = rule(values, [n for n in names if n in changes])
            if refusal:
                raise UserError(refusal)

    def parse(self, name, text):
        """check() of a value typed as text (the line protocol)."""
        self.get(name)
        return self.check(name, checks.parse_number(text, name))

    def changed(self):
        """{name: applied value} of the tunables whose applied value differs from the configuration's."""
        return {t.name: t.applied for t in self._items if not same(t.applied, t.default)}

    def overlay_text(self):
        """The overlay TOML of the applied values that differ from the configuration."""
        lines = ["# sbmb tunables overlay: written by `sbmb run` (live view POST /params/save, or `save` on",
                 "# the RC link) and read by `sbmb run --tunables` at start. Delete it to get the",
                 "# configuration's values back.",
                 'controller_name = "%s"' % self.controller]
        group = None
        for name, value in self.changed().items():
            g, key = name.split(".", 1)
            if g != group:
                lines.append("")
                lines.append("[%s]" % g)
                group = g
            lines.append("%s = %r" % (key, value))
        return "\n".join(lines) + "\n"

    def load_overlay(self, data, path):
        """[(tunable, value)] from a parsed overlay, checked; ConfigError naming the file and key."""
        if "controller_name" not in data:
            raise ConfigError('%s: no controller_name = "..." (the controller this overlay was saved for)'
                              % path)
        if data["controller_name"] != self.controller:
            raise ConfigError("%s: controller_name = %r: the overlay was saved for that controller, this run "
                              "uses %r: pass another --tunables file or delete this one"
                              % (path, data.get("controller_name"), self.controller))
        changes = []
        for group, table in data.items():
            if group == "controller_name":
                continue
            if not isinstance(table, dict):
                raise ConfigError("%s: %s must be a table of parameters" % (path, group))
            for key, value in table.items():
                name = group + "." + key
                if name not in self._by_name:
                    raise ConfigError("%s: unknown parameter %s (known: %s)"
                                      % (path, name, ", ".join(self.names())))
                try:
                    changes.append((self._by_name[name], self.check(name, value)))
                except UserError as exc:
                    raise ConfigError("%s: %s" % (path, exc)) from None
        return changes


def format_change(name, old, new, source):
    """One change as the log records it: `NAME=NEW (was OLD, by SOURCE)`, the numbers exact (repr)."""
    return "%s=%r (was %r, by %s)" % (name, new, old, source)


def parse_changes(text):
    """[(name, new value)] from a row's `param_change` text (changes joined by CHANGE_SEPARATOR);
    ValueError naming the part that is not a change."""
    out = []
    for part in text.split(CHANGE_SEPARATOR):
        name, eq, rest = part.partition("=")
        if not eq or not name:
            raise ValueError("%r is not NAME=VALUE (was OLD, by SOURCE)" % part)
        out.append((name.strip(), float(rest.split(" ")[0])))
    return out


def same(a, b):
    """Equal to within float rounding (a gain redesigned from the default weights is the default gain)."""
    return abs(a - b) <= 1e-9 * max(1.0, abs(a), abs(b))


def fmt(value):
    return "%.6g" % value
