"""The calibration file: versioned, human-readable JSON, written atomically.

{
  "format": "sbmb-calibration", "version": 1,
  "sensor": "<identity of the IMU>", "updated_utc": "2026-12-14T16:40:00Z",
  "gyro":  {"date_utc": ..., "kind": "static_average", "bias_rad_s": [x, y, z], "quality": {...}},
  "accel": {"date_utc": ..., "kind": "full", "B_m_s2": [x, y, z], "M": [[...], [...], [...]],
            "gravity_m_s2": 9.81, "quality": {...}},
  "mag":   {"date_utc": ..., "kind": "full", "b_ut": [x, y, z], "A": [[...], [...], [...]],
            "field_strength_ut": 48.1, "quality": {...}}
}
Vectors and matrices are in the body frame FRD. Each `sbmb calibrate` run replaces one section and
keeps the others; a file that belongs to another sensor is never overwritten.
"""

import datetime
import json
import math
import os

from sbmb.atomic import write_text_atomic
from sbmb.calibration.apply import FILE_FORMAT, FILE_VERSION, calibration_from_dict
from sbmb.errors import ConfigError

SECTION_KINDS = {
    "gyro": ("static_average",),
    "accel": ("hard_iron", "diagonal", "full"),
    "mag": ("hard_iron", "diagonal", "full"),
}


def utc_now():
    return datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%dT%H:%M:%SZ")


def gyro_section(result, date_utc):
    return {"date_utc": date_utc, "kind": "static_average", "bias_rad_s": _floats(result.bias),
            "quality": result.quality}


def accel_section(result, date_utc):
    return {"date_utc": date_utc, "kind": result.kind, "B_m_s2": _floats(result.bias),
            "M": [_floats(row) for row in result.matrix], "gravity_m_s2": float(result.gravity_m_s2),
            "quality": result.quality}


def mag_section(result, date_utc):
    return {"date_utc": date_utc, "kind": result.kind, "b_ut": _floats(result.hard_iron),
            "A": [_floats(row) for row in result.soft_iron],
            "field_strength_ut": float(result.field_strength_ut), "quality": result.quality}


def _floats(values):
    return [float(v) for v in values]


def read_calibration_file(path, sensor=None):
    """The decoded, fully validated file contents (dict); ConfigError naming the file and field."""
    try:
        with open(path, encoding="utf-8") as f:
            text = f.read()
    except (OSError, UnicodeDecodeError) as exc:
        raise ConfigError("%s: cannot read calibration file (%s)" % (path, exc))
    try:
        data = json.loads(text)
    except json.JSONDecodeError as exc:
        raise ConfigError("%s: corrupt calibration file: line %d column %d: %s"
                          % (path, exc.lineno, exc.colno, exc.msg))
    calibration_from_dict(data, path, sensor)
    for name, kinds in SECTION_KINDS.items():
        section = data.get(name)
        if section is None:
            continue
        if section.get("kind") not in kinds:
            raise ConfigError("%s: %s.kind is %r, expected one of %s"
                              % (path, name, section.get("kind"), ", ".join(kinds)))
        if not isinstance(section.get("date_utc"), str):
            raise ConfigError("%s: %s.date_utc must be the date of the calibration (a string), got %r"
                              % (path, name, section.get("date_utc")))
        if not (section.get("quality") is None or isinstance(section.get("quality"), dict)):
            raise ConfigError("%s: %s.quality must be an object or null" % (path, name))
    return data


def save_section(path, sensor, name, section):
    """Stores one section (gyro, accel or mag) in the file at `path`, keeping the others."""
    if os.path.exists(path):
        data = read_calibration_file(path)
        if data["sensor"] != sensor:
            raise ConfigError("%s: holds the calibration of sensor %r, not %r; choose another --out"
                              % (path, data["sensor"], sensor))
    else:
        data = {"format": FILE_FORMAT, "version": FILE_VERSION, "sensor": sensor}
    data[name] = section
    data["updated_utc"] = section["date_utc"]
    write_text_atomic(path, format_json(data) + "\n")


def format_json(value, indent=""):
    """JSON with one key per line and each vector or matrix row on one line."""
    inner = indent + "  "
    if isinstance(value, dict):
        if not value:
            return "{}"
        items = ["%s%s: %s" % (inner, json.dumps(k), format_json(v, inner)) for k, v in value.items()]
        return "{\n" + ",\n".join(items) + "\n" + indent + "}"
    if isinstance(value, list) and value and all(isinstance(v, list) for v in value):
        rows = [inner + format_json(v, inner) for v in value]
        return "[\n" + ",\n".join(rows) + "\n" + indent + "]"
    if isinstance(value, float) and not math.isfinite(value):
        raise ValueError("cannot store %r in a calibration file" % value)
    if isinstance(value, list):
        return "[" + ", ".join(format_json(v, inner) for v in value) + "]"
    return json.dumps(value)
