"""One reader for our telemetry logs, CSV or MCAP (told apart by the MCAP magic bytes).

`read_log(path)` returns a `Log`: `columns`, `rows` (dicts as the loop wrote them: numbers as numbers,
None where a cell was empty or a field left out) and `metadata` (the run's settings, checked by
sbmb.logs.meta.check_metadata; {} when not recorded). Anything that is not one of our logs is a
UserError naming the file, line (or message) and column: every row needs a finite `t_s`, and `t_us`
(the loop's clock, when the log has it) a whole number; a number column holds numbers, a text column
text. A log cut short (the process was killed while writing) reads up to its last complete row (CSV:
the unfinished last line is left out) or chunk (MCAP), and says so in a warning (`Log.cut`).
"""

import csv
import io
import json
import logging
import math
import struct

from sbmb.core.telemetry import INTEGER_FIELDS, TEXT_FIELDS, UNITS
from sbmb.errors import UserError
from sbmb.logs.meta import check_metadata, read_meta

logger = logging.getLogger(__name__)

MCAP_MAGIC = b"\x89MCAP0\r\n"
REQUIRED = ("t_s",)
CLOCK = ("t_s", "t_us")  # every row must have these (when the log has the column)


class Log:
    def __init__(self, path, kind, columns, rows, metadata, cut=""):
        self.path = path
        self.kind = kind
        self.columns = list(columns)
        self.rows = rows
        self.metadata = metadata
        self.cut = cut  # "" or where the log was found cut short

    def has(self, name):
        """True when the column exists and holds at least one value."""
        return name in self.columns and any(r.get(name) is not None for r in self.rows)

    def column(self, name):
        return [r.get(name) for r in self.rows]


def read_log(path):
    try:
        with open(path, "rb") as f:
            magic = f.read(len(MCAP_MAGIC))
    except OSError as exc:
        raise UserError("%s: cannot open the log (%s)" % (path, exc.strerror or exc)) from None
    log = _read_mcap(path) if magic == MCAP_MAGIC else _read_csv(path)
    missing = [c for c in REQUIRED if c not in log.columns]
    if missing:
        raise UserError("%s: not an sbmb telemetry log: no %s column (columns: %s)"
                        % (path, ", ".join(missing), ", ".join(log.columns[:12]) or "none"))
    if not log.rows:
        raise UserError("%s: the log has no rows%s" % (path, " (%s)" % log.cut if log.cut else ""))
    if log.cut:
        logger.warning("%s: %s; the %d rows before it are read", path, log.cut, len(log.rows))
    return log


def _read_csv(path):
    try:
        with open(path, "rb") as f:
            text = f.read().decode("utf-8")
    except OSError as exc:
        raise UserError("%s: cannot read the log (%s)" % (path, exc.strerror or exc)) from None
    except UnicodeDecodeError as exc:
        raise UserError("%s: byte %d is not UTF-8: neither a CSV nor an MCAP file"
                        % (path, exc.start)) from None
    rows = []
    cut = ""
    try:
        lines = list(csv.reader(io.StringIO(text, newline="")))
    except csv.Error as exc:
        raise UserError("%s: not a readable CSV (%s)" % (path, exc)) from None
    if not lines:
        raise UserError("%s: empty file (expected a telemetry CSV header with t_s)" % path)
    if text and not text.endswith("\n") and len(lines) > 1:
        lines.pop()  # the CSV sink writes whole lines: one without its end is where a kill cut it
        cut = "cut short: line %d is unfinished" % (len(lines) + 1)
    header = [h.strip() for h in lines[0]]
    if "t_s" not in header:
        hint = " (an IMU log: sbmb fuse reads it)" if "gyr_x" in header else ""
        raise UserError("%s: not an sbmb telemetry log: line 1 has no t_s column%s" % (path, hint))
    if len(set(header)) != len(header):
        raise UserError("%s: line 1 names a column twice" % path)
    parsers = [_parser(name) for name in header]
    for line, cells in enumerate(lines[1:], start=2):
        if not cells:
            continue
        if len(cells) != len(header):
            raise UserError("%s line %d: %d cells, the header has %d" % (path, line, len(cells), len(header)))
        row = {}
        for name, parse, value in zip(header, parsers, cells):
            row[name] = parse(value, path, line, name)
        _check_clock(row, header, "%s line %d" % (path, line))
        rows.append(row)
    return Log(path, "csv", header, rows, read_meta(path), cut)


def _parser(name):
    if name in TEXT_FIELDS:
        return _text
    if name in INTEGER_FIELDS:
        return _integer
    if name in UNITS:
        return _number
    return _number_or_text


def _text(text, path, line, column):
    return text


def _number(text, path, line, column):
    if text == "":
        return None
    try:
        return float(text)  # nan and inf too: what the loop saw (a sensor's NaN) is kept as it was
    except ValueError:
        raise UserError("%s line %d, column %s: %r is not a number"
                        % (path, line, column, text[:40])) from None


def _integer(text, path, line, column):
    value = _number(text, path, line, column)
    if value is None:
        return None
    if not math.isfinite(value) or value != int(value):
        raise UserError("%s line %d, column %s: %r is not a whole number" % (path, line, column, text[:40]))
    return int(value)


def _number_or_text(text, path, line, column):
    try:
        return _number(text, path, line, column)
    except UserError:
        return text


def _check_clock(row, columns, where):
    """Every row has a finite t_s and, when the log has the column, a t_us."""
    for name in CLOCK:
        if name in columns:
            value = row.get(name)
            if value is None or isinstance(value, bool) or not isinstance(value, (int, float)) \
                    or not math.isfinite(value):
                raise UserError("%s, column %s: %r is not a time (every row needs one)"
                                % (where, name, value))


def _read_mcap(path):
    from sbmb.logs.mcap_log import METADATA_NAME, TELEMETRY_TOPIC

    try:
        from mcap.exceptions import EndOfFile
        from mcap.records import Channel, Message, Metadata, Schema
        from mcap.stream_reader import StreamReader
    except ImportError:
        raise UserError("%s: reading MCAP needs the mcap package (pip install mcap)" % path) from None
    rows, metadata, columns, channel_id, cut = [], {}, [], None, ""
    with open(path, "rb") as f:
        try:
            for record in StreamReader(f).records:
                if isinstance(record, Message):
                    if record.channel_id == channel_id:
                        rows.append(_message(record.data, columns, path, len(rows) + 1))
                elif isinstance(record, Schema) and record.name == "sbmb.Telemetry":
                    columns = _schema_columns(record.data, path)
                elif isinstance(record, Channel) and record.topic == TELEMETRY_TOPIC:
                    channel_id = record.id
                elif isinstance(record, Metadata) and record.name == METADATA_NAME:
                    metadata = check_metadata(_json(record.metadata.get("json", "{}"), "%s: metadata" % path),
                                              "%s: metadata" % path)
        except (EndOfFile, struct.error) as exc:
            if not rows:
                raise UserError("%s: not a readable MCAP log (cut short before any telemetry: %s)"
                                % (path, exc or "end of file")) from None
            # killed while writing: keep what was complete
            cut = "cut short after telemetry message %d" % len(rows)
        except UserError:
            raise
        except Exception as exc:  # a damaged record: mcap's and its decompressors' errors are of many kinds
            raise UserError("%s: damaged MCAP log, not read (%s: %s)"
                            % (path, type(exc).__name__, str(exc)[:120])) \
                from None
    if channel_id is None:
        raise UserError("%s: an MCAP file without the %s channel: not an sbmb log" % (path, TELEMETRY_TOPIC))
    for row in rows:
        for name in columns:
            row.setdefault(name, None)
    return Log(path, "mcap", columns, rows, metadata, cut)


def _json(data, where):
    try:
        return json.loads(data)
    except RecursionError:
        raise UserError("%s: JSON nested too deeply" % where) from None
    except ValueError as exc:  # UnicodeDecodeError too
        raise UserError("%s: not valid JSON (%s)" % (where, str(exc)[:120])) from None


def _schema_columns(data, path):
    schema = _json(data, "%s: the telemetry schema" % path)
    properties = schema.get("properties") if isinstance(schema, dict) else None
    if not isinstance(properties, dict):
        raise UserError("%s: the telemetry schema has no \"properties\" object" % path)
    return list(properties)


def _message(data, columns, path, index):
    where = "%s: telemetry message %d" % (path, index)
    row = _json(data, where)
    if not isinstance(row, dict):
        raise UserError("%s is not a JSON object" % where)
    for name, value in row.items():
        if value is None:
            continue
        if name in TEXT_FIELDS:
            ok = isinstance(value, str)
        elif name in INTEGER_FIELDS:
            ok = isinstance(value, int) and not isinstance(value, bool)
        elif name in UNITS:
            ok = isinstance(value, (int, float)) and not isinstance(value, bool)
        else:
            ok = isinstance(value, (int, float, str))
        if not ok:
            raise UserError("%s, field %s: %r is not %s" % (where, name, value if not isinstance(value, str)
                                                             else value[:40], _kind(name)))
    _check_clock(row, set(columns) | set(row), where)
    return row


def _kind(name):
    if name in TEXT_FIELDS:
        return "text"
    if name in INTEGER_FIELDS:
        return "a whole number"
    return "a number" if name in UNITS else "a number or text"
