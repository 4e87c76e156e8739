"""The MCAP log read back with the mcap package's own reader, in the shape Foxglove expects."""

import json
import shutil

import pytest
from mcap.reader import make_reader

from sbmb.core.telemetry import UNITS, column_order
from sbmb.errors import UserError
from sbmb.logs.mcap_log import ATTITUDE_TOPIC, EVENTS_TOPIC, TELEMETRY_TOPIC, McapLog
from sbmb.logs.reader import read_log


def messages(path):
    with open(path, "rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        out = [(schema, channel, message) for schema, channel, message in reader.iter_messages()]
        metadata = {m.name: m.metadata for m in reader.iter_metadata()}
    return summary, out, metadata


def test_mcap_reader_reads_every_row_with_loop_clock_timestamps(sim_logs):
    summary, out, metadata = messages(sim_logs.mcap)
    telemetry = [(c, m) for s, c, m in out if c.topic == TELEMETRY_TOPIC]
    assert (len(telemetry) == len(sim_logs.rows)
            == summary.statistics.channel_message_counts[telemetry[0][0].id])
    for (channel, message), row in zip(telemetry, sim_logs.rows):
        assert message.log_time == message.publish_time == row["t_us"] * 1000  # the loop's clock, ns
        assert json.loads(message.data) == {k: v for k, v in row.items() if v is not None}
    times = [m.log_time for _, m in telemetry]
    assert times == sorted(times) and times[0] == 0  # monotonic from the loop's start, not wall time
    recorded = json.loads(metadata["sbmb"]["json"])
    assert recorded["controller"] == "lqr-fast" and recorded["gains"] == sim_logs.result.gains


def test_channels_are_json_with_json_schemas_foxglove_can_use(sim_logs):
    _, out, _ = messages(sim_logs.mcap)
    by_topic = {}
    for schema, channel, message in out:
        by_topic.setdefault(channel.topic, (schema, channel, []))[2].append(json.loads(message.data))
    assert set(by_topic) == {TELEMETRY_TOPIC, ATTITUDE_TOPIC, EVENTS_TOPIC}
    for schema, channel, _ in by_topic.values():
        assert channel.message_encoding == "json" and schema.encoding == "jsonschema"
        assert json.loads(schema.data)["type"] == "object"
    schema, _, rows = by_topic[TELEMETRY_TOPIC]
    props = json.loads(schema.data)["properties"]
    assert list(props) == list(column_order(sim_logs.rows[0]))
    assert (props["lean_deg"] == {"type": "number", "description": "deg"}
            and props["state"]["type"] == "string")
    assert props["pwm"]["type"] == "integer" and all(props[k]["description"] == UNITS[k] for k in props)
    schema, _, transforms = by_topic[ATTITUDE_TOPIC]
    assert schema.name == "foxglove.FrameTransform"
    assert transforms[0]["parent_frame_id"] == "world" and transforms[0]["child_frame_id"] == "ned"
    bike = transforms[1:]
    assert len(bike) == len(sim_logs.rows) and all(t["parent_frame_id"] == "ned" for t in bike)
    assert set(bike[5]) == {"timestamp", "parent_frame_id", "child_frame_id", "translation", "rotation"}
    assert set(bike[5]["rotation"]) == set("xyzw") and set(bike[5]["timestamp"]) == {"sec", "nsec"}
    assert bike[5]["rotation"]["w"] == sim_logs.rows[5]["qw"]
    schema, _, events = by_topic[EVENTS_TOPIC]
    assert schema.name == "foxglove.Log"
    assert [e["message"] for e in events] == ["state calibrating", "state armed"]


def test_the_fall_is_an_error_event(fall_logs):
    _, out, _ = messages(fall_logs.mcap)
    events = [json.loads(m.data) for s, c, m in out if c.topic == EVENTS_TOPIC]
    assert events[-1]["level"] == 4 and events[-1]["message"].startswith("state fault: fell")


def test_a_killed_writer_leaves_every_complete_chunk_readable(tmp_path, sim_logs):
    path = str(tmp_path / "killed.mcap")
    log = McapLog(path, {"source": "test"}, chunk_bytes=20000)
    for row in sim_logs.rows:
        log.write(row)
    # no close(): as if killed; what is on disk is what the flushes put there
    copy = str(tmp_path / "copy.mcap")
    shutil.copy(path, copy)
    read = read_log(copy)
    assert 0 < len(read.rows) <= len(sim_logs.rows)  # equal when the last row happened to close a chunk
    assert read.rows == [{k: r.get(k) for k in read.columns} for r in sim_logs.rows[:len(read.rows)]]
    smallest_row = min(len(json.dumps({k: v for k, v in r.items() if v is not None})) for r in sim_logs.rows)
    assert len(sim_logs.rows) - len(read.rows) <= 20000 // smallest_row + 1  # at most the chunk being filled
    log.close()


def test_non_finite_values_are_left_out_of_the_json(tmp_path):
    path = str(tmp_path / "nan.mcap")
    log = McapLog(path)
    log.write({"t_us": 0, "t_s": 0.0, "state": "armed", "fault": "acc NaN", "lean_deg": float("nan")})
    log.close()
    (row,) = read_log(path).rows
    assert row["lean_deg"] is None and row["fault"] == "acc NaN"


def test_without_the_mcap_package_the_message_says_how_to_get_it(tmp_path, monkeypatch):
    import builtins

    real_import = builtins.__import__

    def no_mcap(name, *a, **kw):
        if name.startswith("mcap"):
            raise ImportError(name)
        return real_import(name, *a, **kw)

    monkeypatch.setattr(builtins, "__import__", no_mcap)
    with pytest.raises(UserError, match=r"MCAP logs need the mcap package: pip install mcap"):
        McapLog(str(tmp_path / "x.mcap"))


def test_every_message_validates_against_its_channels_json_schema(sim_logs, fall_logs):
    from jsonschema import Draft202012Validator

    for logs in (sim_logs, fall_logs):
        _, out, _ = messages(logs.mcap)
        validators = {}
        for schema, channel, message in out:
            if schema.id not in validators:
                body = json.loads(schema.data)
                Draft202012Validator.check_schema(body)
                validators[schema.id] = Draft202012Validator(body)
            errors = list(validators[schema.id].iter_errors(json.loads(message.data)))
            assert errors == [], (channel.topic, errors[0].message)
        assert len(validators) == 3


def _fields(schema):
    """{name: nested fields or None} of a JSON schema object."""
    return {k: _fields(v) if v.get("type") == "object" else None for k, v in schema["properties"].items()}


def _proto_fields(descriptor):
    """The same from Foxglove's own protobuf schema; time stamps are {sec, nsec} in Foxglove's JSON."""
    out = {}
    for f in descriptor.fields:
        if f.message_type is None:
            out[f.name] = None
        elif f.message_type.full_name == "google.protobuf.Timestamp":
            out[f.name] = {"sec": None, "nsec": None}
        else:
            out[f.name] = _proto_fields(f.message_type)
    return out


def test_foxglove_schemas_have_foxglove_s_own_fields():
    """Checked against Foxglove's published schemas (foxglove-schemas-protobuf), an independent source."""
    from foxglove_schemas_protobuf.FrameTransform_pb2 import FrameTransform
    from foxglove_schemas_protobuf.Log_pb2 import Log

    from sbmb.logs.mcap_log import FRAME_TRANSFORM_SCHEMA, LOG_SCHEMA

    assert FRAME_TRANSFORM_SCHEMA["title"] == FrameTransform.DESCRIPTOR.full_name
    assert _fields(FRAME_TRANSFORM_SCHEMA) == _proto_fields(FrameTransform.DESCRIPTOR)
    assert LOG_SCHEMA["title"] == Log.DESCRIPTOR.full_name
    assert _fields(LOG_SCHEMA) == _proto_fields(Log.DESCRIPTOR)
    levels = {v.name: v.number for v in Log.DESCRIPTOR.enum_types_by_name["Level"].values}
    assert LOG_SCHEMA["properties"]["level"]["enum"] == sorted(levels.values())
    from sbmb.logs import mcap_log

    assert (mcap_log.LOG_INFO, mcap_log.LOG_ERROR) == (levels["INFO"], levels["ERROR"])
