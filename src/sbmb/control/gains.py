"""The gains file: controller gains designed offline (sbmb design) with the model they came from.

Runtime half, MicroPython-safe: `load_gains` reads and checks a file (every required entry, the
capture table, the riding table), `check_gains` refuses gains made for another model, naming the
first value that differs, and `gains_for_run` refuses gains that cannot balance the believed model
(sbmb.control.stability) or a capture table beyond what the motor can do (sbmb.control.capture_limit);
`SHIPPED_GAINS` is where the default bike's gains ship (None under MicroPython, which has no os.path: a
Pico reads the gains file its bundle holds). Designing them (python-control) is
`sbmb.control.gain_design`, never done when the bike boots.
"""

import builtins
import json

from sbmb.checks import matrix, numbers
from sbmb.core.failsafe import check_capture_table
from sbmb.errors import ConfigError

GAINS_VERSION = 2
try:
    from os.path import abspath, dirname, join
except ImportError:  # MicroPython
    SHIPPED_GAINS = None
else:
    SHIPPED_GAINS = join(dirname(dirname(abspath(__file__))), "data", "gains", "bike.json")
_TOO_DEEP = getattr(builtins, "RecursionError", RuntimeError)  # MicroPython raises RuntimeError

# What the design depends on: whole configuration sections, or (section, key) for single keys.
# ([actuator]: only what the controller assumes; the driver's model is the simulated bike's, not the
# design's.)
MODEL_KEYS = ("bike", "motor", ("actuator", "supply_voltage_v"), ("actuator", "pwm_max"), "controller",
              ("loop", "rate_hz"), "geometry", ("steer_servo", "time_constant_s"))

# The form of the design model; a change to it makes every earlier gains file stale.
DESIGN_MODEL = "lean inertia It - I2 (wheel spin inertia apart), 3-state, ZOH at the loop rate"

# Gains entries every file must have: name -> length of its list of numbers.
REQUIRED_VECTORS = {"lqr": 3, "lqr_discrete": 3, "lqr_fast_discrete": 3}


def model_fingerprint(params):
    """{"section.key": value} of every configuration value the design depends on (JSON types)."""
    data = params.as_dict()
    fingerprint = {"design.model": DESIGN_MODEL}
    for entry in MODEL_KEYS:
        section, only = (entry, None) if isinstance(entry, str) else entry
        for key, value in sorted(data.get(section, {}).items()):
            if only is None or key == only:
                fingerprint["%s.%s" % (section, key)] = _jsonable(value)
    return fingerprint


def _jsonable(value):
    if isinstance(value, (list, tuple)):
        return [_jsonable(v) for v in value]
    return value


def check_gains(gains, params, path):
    """Raises ConfigError unless `gains` were designed for this configuration's model."""
    designed_for = gains.get("model", {})
    now = model_fingerprint(params)
    for key in sorted(set(designed_for) | set(now)):
        if designed_for.get(key) != now.get(key):
            raise ConfigError(
                "%s: gains designed for another bike (%s = %r there, %r in %s); design gains for this "
                "configuration: sbmb design --config %s --out GAINS.json, then pass --gains GAINS.json"
                % (path, key, designed_for.get(key), now.get(key), params.source, params.source))


def load_gains(path):
    """A gains file, checked for its version and every required entry (finite numbers)."""
    try:
        with open(path) as f:
            gains = json.load(f)
    except OSError as exc:
        raise ConfigError("%s: cannot read gains file: %s" % (path, exc)) from None
    except (ValueError, _TOO_DEEP) as exc:  # UnicodeDecodeError is a ValueError
        raise ConfigError("%s: not a valid gains file (JSON): %s" % (path, exc)) from None
    return check_gains_file(gains, path)


def check_gains_file(gains, path):
    """gains (a parsed gains file, or the gains a log recorded) if it has the version and every entry
    the controllers and the supervisor read, of the right kinds; ConfigError naming path otherwise."""
    if not isinstance(gains, dict) or gains.get("version") != GAINS_VERSION:
        version = gains.get("version") if isinstance(gains, dict) else None
        raise ConfigError("%s: gains version %r, expected %r (design it again: sbmb design)"
                          % (path, version, GAINS_VERSION))
    if not isinstance(gains.get("model"), dict):
        raise ConfigError("%s: no \"model\" the gains were designed for (design it again: sbmb design)"
                          % path)
    for key, n in REQUIRED_VECTORS.items():
        numbers(gains.get(key), n, "%s: %s" % (path, key))
    try:
        check_capture_table(gains.get("capture"), "capture")
    except ConfigError as exc:
        raise ConfigError("%s: %s (the capture region the supervisor's cut-off needs; design it again: sbmb "
                          "design)" % (path, exc)) from None
    if "riding" in gains:
        check_riding_table(gains["riding"], "%s: riding" % path)
    return gains


def check_riding_table(riding, where):
    """The riding entry: wheel_lqr_discrete 3 numbers; speeds_m_s finite numbers, strictly increasing;
    lqr_discrete one 2 x 5 matrix of numbers (wheel voltage and servo rows on the runtime vector) per
    speed. ConfigError naming `where` and the first thing wrong."""
    if not isinstance(riding, dict):
        raise ConfigError("%s: expected an object, got %r" % (where, riding))
    numbers(riding.get("wheel_lqr_discrete"), 3, where + ".wheel_lqr_discrete")
    speeds = riding.get("speeds_m_s")
    if not isinstance(speeds, list) or not speeds:
        raise ConfigError("%s.speeds_m_s: expected a list of speeds in m/s, got %r" % (where, speeds))
    speeds = numbers(speeds, len(speeds), where + ".speeds_m_s")
    for k in range(1, len(speeds)):
        if not speeds[k] > speeds[k - 1]:
            raise ConfigError("%s.speeds_m_s: must increase strictly, got %r after %r at [%d]"
                              % (where, speeds[k], speeds[k - 1], k))
    table = riding.get("lqr_discrete")
    if not isinstance(table, list) or len(table) != len(speeds):
        raise ConfigError("%s.lqr_discrete: expected one gain matrix per speed (%d), got %s"
                          % (where, len(speeds), "%d"
                             % len(table) if isinstance(table, list) else repr(table)))
    for k in range(len(table)):
        matrix(table[k], 2, 5, "%s.lqr_discrete[%d] (at %g m/s)" % (where, k, speeds[k]))


def save_gains(path, gains):
    """Writes the gains file atomically."""
    from sbmb.atomic import write_text_atomic

    try:
        write_text_atomic(path, json.dumps(gains, indent=2) + "\n")
    except OSError as exc:
        raise ConfigError("%s: cannot write the gains file: %s" % (path, exc)) from None


def gains_for_run(params, path=None):
    """The gains `sbmb run` uses: the given file, or the shipped default bike's; refused when designed
    for another model, when a set of gains cannot balance the believed model, or when the capture
    table is beyond what the motor can recover."""
    from sbmb.control.capture_limit import capture_refusal
    from sbmb.control.plant_constants import PlantConstants
    from sbmb.control.stability import check_gains_balance

    where = path or SHIPPED_GAINS
    gains = load_gains(where)
    check_gains(gains, params, where)
    check_gains_balance(gains, params, where)
    refusal = capture_refusal(gains["capture"], PlantConstants(params), "capture")
    if refusal:
        raise ConfigError("%s: %s" % (where, refusal))
    return gains
