"""Bike configuration: a TOML file checked against a schema, with the thesis prototype as default.

`load_params(path=None)` returns a `Params` whose sections are attribute bags (`p.bike.l1_m`).
Every error names the file, the key and what was expected.
"""

import math
import os

from sbmb import checks
from sbmb.core.supervisor import SETTINGS as SUPERVISOR_SETTINGS
from sbmb.core.supervisor import settings_refusal
from sbmb.errors import ConfigError
from sbmb.tomlfile import read_toml

DEFAULT_CONFIG = os.path.join(os.path.dirname(os.path.abspath(__file__)), "data", "bike.toml")
PI_BOARD_FILE = os.path.join(os.path.dirname(os.path.abspath(__file__)), "data", "boards", "pi.toml")

_POSITIVE = ("> 0", lambda v: v > 0)
_NON_NEGATIVE = (">= 0", lambda v: v >= 0)
_ANY = (None, lambda v: True)


_ABOVE_GROUND = ("< 0 (z points down: a height above the ground is negative)", lambda v: v < 0)
_STEER_TILT = ("between -pi/2 and pi/2", lambda v: -math.pi / 2 < v < math.pi / 2)


def _between(lo, hi):
    """lo < v <= hi"""
    return ("in (%g, %g]" % (lo, hi), lambda v: lo < v <= hi)


def _within(lo, hi):
    """lo <= v <= hi"""
    return ("in [%g, %g]" % (lo, hi), lambda v: lo <= v <= hi)


def _each(lo, hi):
    """every element of a vector or matrix within lo ... hi"""
    def check(v):
        items = [x for row in v for x in row] if v and isinstance(v[0], tuple) else list(v)
        return all(lo <= x <= hi for x in items)
    return ("every element in [%g, %g]" % (lo, hi), check)


def _one_of(*choices):
    return ("one of %s" % ", ".join(repr(c) for c in choices), lambda v: v in choices)


# section -> key -> (kind, required, check). kind: float, int, str, "vec2", "vec3", "vec4", "mat3".
# Required keys are the bike's physical, unit-bearing values; the rest fall back to DEFAULT_CONFIG, or
# to None (derived from other values) where DEFAULT_CONFIG leaves them out.
SCHEMA = {
    # Ranges: wide enough for any bike one can carry (the prototype sits near their middle), narrow
    # enough that the design and the simulation stay finite.
    "bike": {
        "l1_m": (float, True, _between(0.0, 10.0)),
        "l2_m": (float, True, _within(0.0, 10.0)),
        "m1_kg": (float, True, _between(0.0, 1000.0)),
        "m2_kg": (float, True, _between(0.0, 1000.0)),
        "m3_kg": (float, True, _within(0.0, 1000.0)),
        "i1_kg_m2": (float, True, _within(0.0, 1000.0)),
        "i2_kg_m2": (float, True, _between(1e-9, 1000.0)),
        "i3_kg_m2": (float, True, _within(0.0, 1000.0)),
        "g_m_s2": (float, True, _within(1.0, 100.0)),
    },
    # The riding model's four bodies (sbmb.control.whipple): axes of Meijaard et al. 2007, x forward,
    # z down, origin at the rear contact point. Optional: a file without them gets the prototype's
    # estimate, and `sbmb model` warns when that disagrees with [bike].
    "geometry": {
        "wheelbase_m": (float, False, _POSITIVE),
        "trail_m": (float, False, _ANY),
        "steer_axis_tilt_rad": (float, False, _STEER_TILT),
        "rear_wheel_radius_m": (float, False, _POSITIVE),
        "rear_wheel_mass_kg": (float, False, _POSITIVE),
        "rear_wheel_ixx_kg_m2": (float, False, _NON_NEGATIVE),
        "rear_wheel_iyy_kg_m2": (float, False, _NON_NEGATIVE),
        "rear_frame_x_m": (float, False, _ANY),
        "rear_frame_z_m": (float, False, _ABOVE_GROUND),
        "rear_frame_mass_kg": (float, False, _POSITIVE),
        "rear_frame_ixx_kg_m2": (float, False, _NON_NEGATIVE),
        "rear_frame_iyy_kg_m2": (float, False, _NON_NEGATIVE),
        "rear_frame_izz_kg_m2": (float, False, _NON_NEGATIVE),
        "rear_frame_ixz_kg_m2": (float, False, _ANY),
        "front_frame_x_m": (float, False, _ANY),
        "front_frame_z_m": (float, False, _ABOVE_GROUND),
        "front_frame_mass_kg": (float, False, _POSITIVE),
        "front_frame_ixx_kg_m2": (float, False, _NON_NEGATIVE),
        "front_frame_iyy_kg_m2": (float, False, _NON_NEGATIVE),
        "front_frame_izz_kg_m2": (float, False, _NON_NEGATIVE),
        "front_frame_ixz_kg_m2": (float, False, _ANY),
        "front_wheel_radius_m": (float, False, _POSITIVE),
        "front_wheel_mass_kg": (float, False, _POSITIVE),
        "front_wheel_ixx_kg_m2": (float, False, _NON_NEGATIVE),
        "front_wheel_iyy_kg_m2": (float, False, _NON_NEGATIVE),
    },
    "motor": {
        "nominal_voltage_v": (float, True, _between(0.0, 1000.0)),
        "free_run_speed_rpm": (float, True, _between(0.0, 1e6)),
        "free_run_current_a": (float, True, _within(0.0, 1000.0)),
        "stall_current_a": (float, True, _between(1e-6, 1e4)),
        "stall_torque_kg_cm": (float, True, _between(0.0, 1e5)),
        "resistance_ohm": (float, False, _between(1e-6, 1e6)),
        "torque_constant_from": (str, False, _one_of("back_emf", "stall_torque")),
        "inductance_h": (float, False, _between(0.0, 10.0)),
        "viscous_friction_n_m_s": (float, False, _within(0.0, 100.0)),
        "static_friction_n_m": (float, False, _within(0.0, 100.0)),
    },
    "actuator": {
        "supply_voltage_v": (float, True, _between(0.0, 1000.0)),
        "pwm_max": (int, False, _within(1, 65535)),
        "driver": (str, False, _one_of("l293d", "ideal")),
        "pwm_generator": (str, False, _one_of("pi-hardware", "gpiozero", "nano-fast", "nano-phase-correct")),
        "pwm_frequency_hz": (float, False, _POSITIVE),
        "decay": (str, False, _one_of("fast", "slow")),
        "dead_time_us": (float, False, _within(0.0, 100000.0)),
        "high_side_drop_v": (float, False, _within(0.0, 10.0)),
        "low_side_drop_v": (float, False, _within(0.0, 10.0)),
        "clamp_diode_v": (float, False, _within(0.0, 10.0)),
        "drop_slope_ohm": (float, False, _within(0.0, 100.0)),
        "continuous_current_a": (float, False, _POSITIVE),
        "peak_current_a": (float, False, _POSITIVE),
        "thermal_resistance_c_per_w": (float, False, _POSITIVE),
        "thermal_time_constant_s": (float, False, _POSITIVE),
        "shutdown_temp_c": (float, False, _within(-50.0, 300.0)),
        "recovery_temp_c": (float, False, _within(-50.0, 300.0)),
        "ambient_temp_c": (float, False, _within(-50.0, 150.0)),
        "quiescent_w": (float, False, _NON_NEGATIVE),
    },
    "battery": {
        "model": (str, False, _one_of("li-ion", "ideal")),
        "cells_series": (int, False, _within(1, 100)),
        "cells_parallel": (int, False, _within(1, 100)),
        "cell_capacity_ah": (float, False, _POSITIVE),
        "cell_resistance_ohm": (float, False, _within(0.0, 10.0)),
        "wiring_ohm": (float, False, _within(0.0, 10.0)),
        "state_of_charge": (float, False, _within(0.0, 1.0)),
        "load_w": (float, False, _within(0.0, 1000.0)),
    },
    "timing": {
        "i2c_clock_hz": (float, False, _within(0.0, 3.4e6)),
        "i2c_overhead_us": (float, False, _within(0.0, 100000.0)),
        "imu_dlpf_hz": (int, False, _one_of(0, 250, 184, 92, 41, 20, 10, 5)),
        "imu_sample_rate_hz": (float, False, ("0, between 3.90625 and 1000, or 8000",
                                              lambda v: v == 0 or 3.90625 <= v <= 1000 or v == 8000)),
        "imu_read": (str, False, _one_of("fifo", "newest")),
        "compute_us": (float, False, _within(0.0, 1e6)),
        "bridge_baud": (int, False, _within(0, 2000000)),
        "actuation_delay_us": (float, False, _within(0.0, 1e6)),
    },
    # The drive motor on the rear wheel and the bike's forward motion (sbmb.control.drive).
    "drive": {
        "nominal_voltage_v": (float, False, _POSITIVE),
        "free_run_speed_rpm": (float, False, _POSITIVE),
        "free_run_current_a": (float, False, _NON_NEGATIVE),
        "stall_current_a": (float, False, _POSITIVE),
        "gear_ratio": (float, False, _POSITIVE),
        "rotor_inertia_kg_m2": (float, False, _NON_NEGATIVE),
        "rolling_resistance": (float, False, _NON_NEGATIVE),
    },
    # How the rider's commands (RC app) become the setpoint and the drive voltage (sbmb.control.ride).
    "ride": {
        "top_speed_m_s": (float, False, _POSITIVE),
        "accel_m_s2": (float, False, _POSITIVE),
        "steer_rate_deg_s": (float, False, _POSITIVE),
        "speed_gain_v_s_m": (float, False, _NON_NEGATIVE),
        "speed_integral_gain_v_m": (float, False, _NON_NEGATIVE),
        "speed_check_tolerance": (float, False, _within(0.01, 10.0)),
    },
    "imu": {
        "height_m": (float, False, _within(0.0, 10.0)),
        "accel_full_scale_g": (int, False, _one_of(2, 4, 8, 16)),
        "gyro_full_scale_dps": (int, False, _one_of(250, 500, 1000, 2000)),
    },
    "sensor_model": {
        "accel_noise_ug_per_rt_hz": (float, False, _within(0.0, 1e5)),
        "gyro_noise_dps_per_rt_hz": (float, False, _within(0.0, 10.0)),
        "mag_noise_ut": (float, False, _within(0.0, 1000.0)),
        "gyro_bias_dps": ("vec3", False, _each(-100.0, 100.0)),
        "gyro_bias_walk_dps_per_rt_s": (float, False, _within(0.0, 10.0)),
        "accel_bias_m_s2": ("vec3", False, _each(-20.0, 20.0)),
        "accel_scale": ("vec3", False, _each(0.1, 10.0)),
        "misalignment_deg": ("vec3", False, _each(-90.0, 90.0)),
        "mag_field_ut": ("vec3", False, _each(-1000.0, 1000.0)),
        "mag_hard_iron_ut": ("vec3", False, _each(-5000.0, 5000.0)),
        "mag_soft_iron": ("mat3", False, _each(-10.0, 10.0)),
    },
    "sim": {
        "plant": (str, False, _one_of("3state", "4state")),
        "ride_physics_rate_hz": (float, False, _POSITIVE),
    },
    "loop": {
        "rate_hz": (float, False, _within(1.0, 10000.0)),
        "physics_rate_hz": (float, False, _within(10.0, 1e6)),
        "calibration_s": (float, False, _within(0.0, 60.0)),
        "spin_tail_us": (int, False, _within(0, 5000)),
    },
    "supervisor": None,  # filled below from sbmb.core.supervisor.SETTINGS, their one declaration
    "controller": {
        "lqr_q": ("vec3", False, _each(1e-12, 1e12)),
        "lqr_r": (float, False, _between(0.0, 1e12)),
        "fast_lqr_q": ("vec3", False, _each(1e-12, 1e12)),
        "riding_lqr_q": ("vec4", False, _ANY),
        "riding_lqr_r": ("vec2", False, _ANY),
        "riding_max_speed_m_s": (float, False, _POSITIVE),
        "riding_speed_step_m_s": (float, False, _POSITIVE),
        "riding_steer_fade_speed_m_s": (float, False, _NON_NEGATIVE),
        "riding_max_turn_lean_deg": (float, False, ("between 0 and 60", lambda v: 0 < v <= 60)),
        "riding_turn_time_constant_s": (float, False, _within(0.0, 10.0)),
    },
    # The steering servo (sbmb.control.steer_servo): steer angle = linkage_ratio x (servo angle - centre),
    # + = right; its lag and slew rate are the riding plant's truth and the riding design's model.
    "steer_servo": {
        "centre_angle_deg": (float, False, _ANY),
        "min_angle_deg": (float, False, _ANY),
        "max_angle_deg": (float, False, _ANY),
        "time_constant_s": (float, False, _POSITIVE),
        "max_rate_deg_s": (float, False, _POSITIVE),
        "linkage_ratio": (float, False, ("> 0", lambda v: v > 0)),
        "stall_torque_n_m": (float, False, _POSITIVE),
    },
}


def _supervisor_schema():
    """The [supervisor] keys ({key: (kind, required, rule)}) and their defaults, as
    sbmb.core.supervisor.SETTINGS declares them."""
    keys, defaults = {}, {}
    for name, (default, bounds, _meaning) in SUPERVISOR_SETTINGS.items():
        rule = _between(bounds[0], bounds[1]) if len(bounds) == 3 else _within(bounds[0], bounds[1])
        keys[name] = (type(default), False, rule)
        defaults[name] = default
    return keys, defaults


SCHEMA["supervisor"], _supervisor_defaults = _supervisor_schema()


def _pi_imu_timing():
    """The chip's settings the simulated Pi runs with: the shipped Pi board file's [imu] (what its driver
    sets on the bike), so that the simulation and the bike have them from one place."""
    imu = read_toml(PI_BOARD_FILE).get("imu", {})
    return {"imu_dlpf_hz": imu["dlpf_hz"], "imu_sample_rate_hz": float(imu["sample_rate_hz"]),
            "imu_read": imu["read"]}


# section -> key -> default declared in code or another shipped file (bike.toml leaves them out)
_CODE_DEFAULTS = {"supervisor": _supervisor_defaults, "timing": _pi_imu_timing()}


class Section:
    """Attribute access to one section's values."""

    def __init__(self, name, values):
        self._name = name
        self.__dict__.update(values)

    def as_dict(self):
        return {k: v for k, v in self.__dict__.items() if not k.startswith("_")}


class Params:
    """A validated configuration; `source` is the file it came from."""

    def __init__(self, sections, source):
        self.source = source
        self._sections = sections
        for name, values in sections.items():
            setattr(self, name, Section(name, values))

    def as_dict(self):
        """The values given or defaulted (derived ones, None, left out), as a TOML file would hold them."""
        return {name: {k: v for k, v in values.items() if v is not None}
                for name, values in self._sections.items()}

    def replace(self, **changes):
        """A copy with changes given as section__key=value (checked like a file)."""
        data = self.as_dict()
        for dotted, value in changes.items():
            section, key = dotted.split("__", 1)
            data[section][key] = value
        return Params(_validate(data, self.source + " (modified)", complete=True), self.source)


def load_params(path=None):
    """Loads and checks a configuration file (default: the thesis prototype)."""
    path = DEFAULT_CONFIG if path is None else path
    return Params(_validate(read_toml(path), path), path)


def params_from_dict(data, source):
    """A configuration from the dict `Params.as_dict()` gives (as recorded with a log), checked like a
    file, sections and keys it lacks (recorded by an older sbmb) from the defaults; `source` names it."""
    if not isinstance(data, dict):
        raise ConfigError("%s: the configuration must be a table, got %r" % (source, type(data).__name__))
    return Params(_validate(data, source), source)


def _defaults():
    return read_toml(DEFAULT_CONFIG)


def _validate(data, path, complete=False):
    defaults = None if complete else _defaults()
    sections = {}
    for section in data:
        if section not in SCHEMA:
            raise ConfigError("%s: unknown section [%s] (expected one of: %s)"
                              % (path, section, ", ".join(SCHEMA)))
        if not isinstance(data[section], dict):
            raise ConfigError("%s: [%s] must be a table" % (path, section))
    for section, keys in SCHEMA.items():
        given = data.get(section, {})
        for key in given:
            if key not in keys:
                raise ConfigError(
                    "%s: unknown key %s.%s (expected one of: %s)" % (path, section, key, ", ".join(keys))
                )
        values = {}
        for key, (kind, required, (rule, check)) in keys.items():
            where = "%s: %s.%s" % (path, section, key)
            if key in given:
                value = _typed(given[key], kind, where)
            elif required:
                raise ConfigError("%s is missing (a %s value is required)" % (where, _describe(kind)))
            elif key in _CODE_DEFAULTS.get(section, {}):
                value = _CODE_DEFAULTS[section][key]
            elif complete or key not in defaults.get(section, {}):
                values[key] = None  # optional and derived from other values when absent
                continue
            else:
                value = _typed(defaults[section][key], kind, where)
            if not check(value):
                raise ConfigError("%s = %r is not physical: expected %s" % (where, value, rule))
            values[key] = value
        sections[section] = values
    _check_relations(sections, path)
    _check_rigid_bodies(sections["geometry"], path)
    servo = sections["steer_servo"]
    if (servo["min_angle_deg"] is not None
        and not servo["min_angle_deg"] < servo["centre_angle_deg"] < servo["max_angle_deg"]):
        raise ConfigError("%s: steer_servo.centre_angle_deg = %r must lie between min_angle_deg (%r) and "
                          "max_angle_deg (%r)"
                          % (path, servo["centre_angle_deg"], servo["min_angle_deg"], servo["max_angle_deg"]))
    loop, motor = sections["loop"], sections["motor"]
    if (loop["physics_rate_hz"] is not None and loop["rate_hz"] is not None
        and loop["physics_rate_hz"] < loop["rate_hz"]):
        raise ConfigError("%s: loop.physics_rate_hz = %r must be at least loop.rate_hz = %r"
                          % (path, loop["physics_rate_hz"], loop["rate_hz"]))
    r = (motor["resistance_ohm"] if motor["resistance_ohm"] is not None
         else motor["nominal_voltage_v"] / motor["stall_current_a"])
    if not motor["nominal_voltage_v"] - r * motor["free_run_current_a"] > 0.0:
        raise ConfigError("%s: motor.free_run_current_a = %r leaves no back-EMF at the nominal voltage (R x "
                          "I_free >= U with R = %.3g ohm): expected a free-run current below the stall "
                          "current" % (path, motor["free_run_current_a"], r))
    refusal = settings_refusal(sections["supervisor"], "supervisor.")
    if refusal:
        raise ConfigError("%s: %s" % (path, refusal))
    return sections


def load_geometry(path=None):
    """(geometry Section, g [m/s^2]) of a file that has [geometry] (all its keys) and [bike] g_m_s2: a bike
    configuration or a bicycle without a reaction wheel, such as data/benchmark_bicycle.toml."""
    path = DEFAULT_CONFIG if path is None else path
    data = read_toml(path)
    values = {}
    for section, keys in (("geometry", tuple(SCHEMA["geometry"])), ("bike", ("g_m_s2",))):
        given = data.get(section)
        if not isinstance(given, dict):
            raise ConfigError("%s: a [%s] table is required" % (path, section))
        for key in keys:
            kind, _, (rule, check) = SCHEMA[section][key]
            where = "%s: %s.%s" % (path, section, key)
            if key not in given:
                raise ConfigError("%s is missing (a %s value is required)" % (where, _describe(kind)))
            value = _typed(given[key], kind, where)
            if not check(value):
                raise ConfigError("%s = %r is not physical: expected %s" % (where, value, rule))
            values[key] = value
    g = values.pop("g_m_s2")
    _check_rigid_bodies(values, path)
    return Section("geometry", values), g


def _check_rigid_bodies(geometry, path):
    """A frame's inertia in the xz plane must be positive definite: ixx izz >= ixz^2."""
    for body in ("rear_frame", "front_frame"):
        ixx, izz, ixz = (geometry[body + "_" + k + "_kg_m2"] for k in ("ixx", "izz", "ixz"))
        if ixx * izz < ixz ** 2:
            raise ConfigError("%s: geometry.%s_ixz_kg_m2 = %r is not physical: expected |ixz| <= sqrt(ixx "
                              "izz) = %.6g" % (path, body, ixz, math.sqrt(ixx * izz)))


# Values that must hold between keys: (section, key, other key, test(value, other), expected).
RELATIONS = (
    ("actuator", "recovery_temp_c", "shutdown_temp_c", lambda v, o: v < o, "below actuator.shutdown_temp_c"),
    ("actuator", "ambient_temp_c", "recovery_temp_c", lambda v, o: v < o, "below actuator.recovery_temp_c"),
    ("actuator", "continuous_current_a", "peak_current_a", lambda v, o: v <= o,
     "at most actuator.peak_current_a"),
)


def _check_relations(sections, path):
    for section, key, other, test, expected in RELATIONS:
        values = sections.get(section, {})
        v, o = values.get(key), values.get(other)
        if v is not None and o is not None and not test(v, o):
            raise ConfigError("%s: %s.%s = %r is not physical: expected %s (%r)"
                              % (path, section, key, v, expected, o))


def _describe(kind):
    if kind in _VECTORS:
        return "%d-vector" % _VECTORS[kind]
    return {float: "number", int: "integer", str: "string", "mat3": "3x3 matrix"}[kind]


_VECTORS = {"vec2": 2, "vec3": 3, "vec4": 4}


def _typed(value, kind, where):
    if kind is float:
        return checks.number(value, where)
    if kind is int:
        return checks.integer(value, where)
    if kind is str:
        return checks.string(value, where)
    if kind in _VECTORS:
        return checks.numbers(value, _VECTORS[kind], where)
    return checks.matrix(value, 3, 3, where)
