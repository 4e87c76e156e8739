"""Real telemetry logs for the bad-input corpus, and the damage done to them.

`logs()` runs the balancing loop on the simulated board for a moment (in-process, once) and returns
the CSV log, its settings file and an MCAP log written in small chunks (so a cut leaves complete
chunks before it), as bytes. The helpers damage them the ways a disk, a kill or a hand edit does.
"""

import csv
import io
import json
import os
import random
import tempfile

_LOGS = []


def logs():
    """{"csv": bytes, "meta": bytes, "mcap": bytes} of one short run (cached)."""
    if not _LOGS:
        _LOGS.append(_record())
    return _LOGS[0]


def _record():
    from sbmb.commands.run import ride
    from sbmb.control.controllers import make_controller
    from sbmb.control.gains import gains_for_run
    from sbmb.fusion.registry import make_bike_estimator
    from sbmb.logs.mcap_log import McapLog
    from sbmb.logs.meta import run_metadata
    from sbmb.logs.sinks import close_all, open_log
    from sbmb.params import load_params
    from sbmb.sim.board import SimBoard

    params = load_params()
    gains = gains_for_run(params)
    board = SimBoard(params, hold_until_s=params.loop.calibration_s)
    board.scripted_arm_s = 0.0
    meta = run_metadata("run", params, "lqr-fast", "kalman2", gains, board="sim")
    with tempfile.TemporaryDirectory() as folder:
        paths = os.path.join(folder, "run.csv"), os.path.join(folder, "run.mcap")
        sinks = [open_log(paths[0], meta), McapLog(paths[1], meta, chunk_bytes=4096)]
        try:
            ride(board, params, make_bike_estimator("kalman2", params),
                 make_controller("lqr-fast", params, gains), sinks, duration_s=0.3)
        finally:
            close_all(sinks)
        out = {}
        for key, path in (("csv", paths[0]), ("meta", os.path.join(folder, "run.meta.json")),
                          ("mcap", paths[1])):
            with open(path, "rb") as f:
                out[key] = f.read()
    return out


def cut(data, fraction):
    """The first `fraction` of the bytes (a kill while writing)."""
    return data[:int(len(data) * fraction)]


def flipped(data, seed, n=3):
    """n bytes replaced by random ones at seeded places (a damaged disk)."""
    rng = random.Random(seed)
    out = bytearray(data)
    for _ in range(n):
        out[rng.randrange(len(out))] = rng.randrange(256)
    return bytes(out)


def _table(data):
    rows = list(csv.reader(io.StringIO(data.decode())))
    return rows[0], rows[1:]


def _text(header, rows):
    out = io.StringIO()
    writer = csv.writer(out, lineterminator="\n")
    writer.writerow(header)
    writer.writerows(rows)
    return out.getvalue().encode()


def without_column(data, name):
    header, rows = _table(data)
    k = header.index(name)
    return _text(header[:k] + header[k + 1:], [r[:k] + r[k + 1:] for r in rows])


def with_cell(data, name, text, row=5):
    """The CSV with the cell of column `name` in data row `row` (every row: None) set to text."""
    header, rows = _table(data)
    k = header.index(name)
    for i, r in enumerate(rows):
        if row is None or i == row:
            r[k] = text
    return _text(header, rows)


def meta_with(data, **changes):
    meta = json.loads(data)
    meta.update(changes)
    return json.dumps(meta).encode()


def mcap_with(records, meta=None):
    """An MCAP file written with the mcap package's writer: `records` [(topic, schema name, schema
    bytes, message bytes)], `meta` the sbmb metadata record's text (None: none)."""
    from mcap.writer import Writer

    out = io.BytesIO()
    writer = Writer(out)
    writer.start(profile="", library="sbmb-tests")
    if meta is not None:
        writer.add_metadata("sbmb", {"json": meta})
    channels = {}
    for k, (topic, schema_name, schema, message) in enumerate(records):
        if topic not in channels:
            sid = writer.register_schema(name=schema_name, encoding="jsonschema", data=schema)
            channels[topic] = writer.register_channel(topic=topic, message_encoding="json", schema_id=sid)
        writer.add_message(channels[topic], log_time=k * 10_000_000, data=message,
                           publish_time=k * 10_000_000)
    writer.finish()
    return out.getvalue()


TELEMETRY_SCHEMA = json.dumps({"type": "object", "properties": {"t_s": {"type": "number"},
                                                               "t_us": {"type": "integer"}}}).encode()
