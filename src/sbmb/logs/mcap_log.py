"""MCAP telemetry sink (Foxglove and PlotJuggler open it).

Channels, all JSON with a JSON-schema (Foxglove lists every field with its unit):
- `/sbmb/telemetry` (schema `sbmb.Telemetry`): one message per loop period, the row's fields (None
  left out);
- `/sbmb/attitude` (`foxglove.FrameTransform`): the attitude estimate as frame `bike_frd` in `ned`, and
  once at start `ned` in Foxglove's z-up `world`, so the 3-D panel shows the bike the right way up;
- `/sbmb/events` (`foxglove.Log`): supervisor state changes and the fault reason (name `supervisor`),
  and each parameter change with its old and new value and source (name `tuning`).
Log and publish times are the loop's own monotonic clock (`t_us`, in ns), never the wall clock at
write. The run's settings go in a metadata record named `sbmb`. Chunks of about `chunk_bytes` are
flushed to the file as they complete, so a kill loses at most the last chunk (zstd-compressed when
the zstandard package is there).
"""

import json
import math

from sbmb.core.telemetry import INTEGER_FIELDS, TEXT_FIELDS, UNITS, column_order
from sbmb.errors import UserError

TELEMETRY_TOPIC = "/sbmb/telemetry"
ATTITUDE_TOPIC = "/sbmb/attitude"
EVENTS_TOPIC = "/sbmb/events"
METADATA_NAME = "sbmb"
DEFAULT_CHUNK_BYTES = 64 * 1024
_SQRT_HALF = math.sqrt(0.5)
# NED expressed in Foxglove's world frame (x forward, y left, z up): x <-> y swapped, z flipped.
_NED_IN_WORLD = {"x": _SQRT_HALF, "y": _SQRT_HALF, "z": 0.0, "w": 0.0}
LOG_INFO, LOG_ERROR = 2, 4  # foxglove.Log levels

_TIME = {"type": "object", "title": "time", "properties": {"sec": {"type": "integer", "minimum": 0},
                                                          "nsec": {"type": "integer", "minimum": 0}}}
_VECTOR3 = {"type": "object", "properties": {k: {"type": "number"} for k in "xyz"}}
_QUATERNION = {"type": "object", "properties": {k: {"type": "number"} for k in "xyzw"}}
FRAME_TRANSFORM_SCHEMA = {
    "title": "foxglove.FrameTransform", "type": "object",
    "properties": {"timestamp": _TIME, "parent_frame_id": {"type": "string"},
                   "child_frame_id": {"type": "string"}, "translation": _VECTOR3, "rotation": _QUATERNION},
}
LOG_SCHEMA = {
    "title": "foxglove.Log", "type": "object",
    "properties": {"timestamp": _TIME, "level": {"type": "integer", "enum": [0, 1, 2, 3, 4, 5]},
                   "message": {"type": "string"}, "name": {"type": "string"}, "file": {"type": "string"},
                   "line": {"type": "integer", "minimum": 0}},
}


def _mcap_writer():
    try:
        from mcap.writer import CompressionType, Writer
    except ImportError:
        raise UserError("MCAP logs need the mcap package: pip install mcap (or log to a .csv file)") from None
    return Writer, CompressionType


def telemetry_schema(columns):
    """JSON schema of the telemetry message for these columns, with units in the descriptions."""
    props = {}
    for name in column_order(columns):
        kind = "string" if name in TEXT_FIELDS else "integer" if name in INTEGER_FIELDS else "number"
        unit = UNITS.get(name, "")
        props[name] = {"type": kind, "description": unit}
    return {"title": "sbmb.Telemetry", "type": "object", "properties": props}


def _stamp(t_ns):
    return {"sec": t_ns // 1000000000, "nsec": t_ns % 1000000000}


class McapLog:
    """A telemetry sink writing MCAP; the schema comes from the first row's keys."""

    def __init__(self, path, metadata=None, chunk_bytes=DEFAULT_CHUNK_BYTES):
        Writer, CompressionType = _mcap_writer()
        try:
            import zstandard  # noqa: F401 (mcap's optional compressor)

            compression = CompressionType.ZSTD
        except ImportError:
            compression = CompressionType.NONE
        self.path = path
        self._file = open(path, "wb")
        self._writer = Writer(self._file, chunk_size=chunk_bytes, compression=compression)
        self._writer.start(profile="", library="sbmb")
        if metadata is not None:
            self._writer.add_metadata(METADATA_NAME, {"json": json.dumps(metadata)})
        self._file.flush()
        self._telemetry = None
        self._sequence = 0
        self._state = None
        self._fault = ""

    def _register(self, columns):
        w = self._writer

        def channel(topic, schema):
            sid = w.register_schema(schema["title"], "jsonschema", json.dumps(schema).encode())
            return w.register_channel(topic, "json", sid)

        self._telemetry = channel(TELEMETRY_TOPIC, telemetry_schema(columns))
        self._attitude = channel(ATTITUDE_TOPIC, FRAME_TRANSFORM_SCHEMA)
        self._events = channel(EVENTS_TOPIC, LOG_SCHEMA)

    def write(self, row):
        t_ns = int(row["t_us"]) * 1000
        if self._telemetry is None:
            self._register(row)
            self._transform(t_ns, "world", "ned", _NED_IN_WORLD)
        self._sequence += 1
        fields = {k: v for k, v in row.items() if v is not None}
        self._writer.add_message(self._telemetry, t_ns, _dumps(fields), t_ns, self._sequence)
        if row.get("qw") is not None:
            self._transform(t_ns, "ned", "bike_frd",
                            {"x": row["qx"], "y": row["qy"], "z": row["qz"], "w": row["qw"]})
        state, fault = row.get("state"), row.get("fault") or ""
        if state != self._state or fault != self._fault:
            text = "state %s" % state + (": %s" % fault if fault else "")
            self._event(t_ns, LOG_ERROR if fault and fault != self._fault else LOG_INFO, text)
            self._state, self._fault = state, fault
        if row.get("param_change"):
            self._event(t_ns, LOG_INFO, row["param_change"], "tuning")
        self._file.flush()  # cheap unless a chunk was completed

    def _transform(self, t_ns, parent, child, rotation):
        msg = {"timestamp": _stamp(t_ns), "parent_frame_id": parent, "child_frame_id": child,
               "translation": {"x": 0.0, "y": 0.0, "z": 0.0}, "rotation": rotation}
        self._writer.add_message(self._attitude, t_ns, _dumps(msg), t_ns, self._sequence)

    def _event(self, t_ns, level, text, name="supervisor"):
        msg = {"timestamp": _stamp(t_ns), "level": level, "message": text, "name": name, "file": "",
               "line": 0}
        self._writer.add_message(self._events, t_ns, _dumps(msg), t_ns, self._sequence)

    def close(self):
        if self._file is not None:
            self._writer.finish()
            self._file.close()
            self._file = None


def _dumps(obj):
    """JSON bytes; a non-finite number (which JSON cannot carry) is left out."""
    text = json.dumps(obj, separators=(",", ":"))
    if "NaN" in text or "Infinity" in text:
        text = json.dumps(_finite_only(obj), separators=(",", ":"))
    return text.encode()


def _finite_only(obj):
    if isinstance(obj, dict):
        return {k: _finite_only(v) for k, v in obj.items()
                if not (isinstance(v, float) and not math.isfinite(v))}
    return obj
