"""Opening the log sinks a command asks for (`--log PATH`, `--imu-log PATH`), each a `write(row)` sink
for `BalanceLoop.sinks`."""

import itertools
import math
import operator
import os

from sbmb.core.telemetry import CsvLog, _exact, _short
from sbmb.errors import UserError
from sbmb.logs.meta import write_meta


def open_log(path, metadata, flush_every=1):
    """Telemetry sink for path: MCAP when it ends in .mcap, else CSV with its settings beside it."""
    _make_folder(path)
    try:
        if path.lower().endswith(".mcap"):
            from sbmb.logs.mcap_log import McapLog

            return McapLog(path, metadata)
        write_meta(path, metadata)
        return FastCsvLog(path, flush_every=flush_every)
    except OSError as exc:
        raise UserError("%s: cannot write the log (%s)" % (path, exc.strerror or exc)) from None


class FastCsvLog(CsvLog):
    """CsvLog writing the same bytes, `flush_every` rows at a time (as CsvLog flushes them), formatted
    column by column in CPython's C loops instead of one Python call per cell; flush_every 1: CsvLog."""

    def __init__(self, path, columns=None, flush_every=1):
        self._getter = None
        CsvLog.__init__(self, path, columns, flush_every)
        self._rows = []

    def _start(self, columns):
        CsvLog._start(self, columns)
        # one C call per row gathers its cells in column order (itemgetter of one name is no tuple)
        self._getter = operator.itemgetter(*self.columns) if len(self.columns) > 1 else None
        self._memos = [_Memo(repr if f is _exact else "%.6g".__mod__) for f in self._formats]

    def write(self, row):
        if self._flush_every <= 1:
            CsvLog.write(self, row)
            return
        if self._formats is None:
            self._start(row)
        self._rows.append(row)
        if len(self._rows) >= self._flush_every:
            self._write_rows()

    def _write_rows(self):
        rows, self._rows = self._rows, []
        if not rows or self._file is None:
            return
        columns = None
        if self._getter is not None:
            try:
                columns = list(zip(*map(self._getter, rows)))
            except KeyError:  # a row without some column: its cell stays empty
                columns = None
        if columns is None:
            n = len(rows)
            columns = [list(map(dict.get, rows, itertools.repeat(c, n))) for c in self.columns]
        cells = [_cells(values, f is _exact, memo)
                 for values, f, memo in zip(columns, self._formats, self._memos)]
        self._file.write("\n".join(map(",".join, zip(*cells))) + "\n")
        self._file.flush()

    def close(self):
        if self._file is not None:
            self._write_rows()
        CsvLog.close(self)


def _cells(values, exact, memo):
    """One column's cells as CsvLog.write writes them; memo: the column's _Memo."""
    kinds = set(map(type, values))
    if kinds == _FLOAT:
        return memo.cells(values)
    if kinds == _NONE:
        return [""] * len(values)
    if kinds == _INT:
        return list(map(str, values))
    text = "".join(values) if kinds == _STR else ","
    if "," not in text and '"' not in text and "\n" not in text:
        return values
    f = _exact if exact else _short
    return ["" if v is None else (repr(v) if exact else "%.6g" % v) if type(v) is float else f(v)
            for v in values]


_FLOAT, _NONE, _INT, _STR = {float}, {type(None)}, {int}, {str}
MEMO_MAX = 1024  # cells kept per column


class _Memo(dict):
    """A float column's cells by value, `fmt(value)` (repr or %.6g): the IMU's quantized readings and the
    PWM's voltages repeat, and a lookup in C costs a fraction of formatting a float again. Zeros are
    formatted every time (0.0 == -0.0, printed differently). A column whose batch was nearly all new
    values (a time, an estimate) is formatted directly for the next WAIT batches, then tried again."""

    WAIT = 16

    def __init__(self, fmt):
        dict.__init__(self)
        self.fmt = fmt
        self.misses = 0
        self.wait = 0

    def __missing__(self, value):
        self.misses += 1
        cell = self.fmt(value)
        if value and len(self) < MEMO_MAX:
            self[value] = cell
        return cell

    def cells(self, values):
        if self.wait:
            self.wait -= 1
            return list(map(self.fmt, values))
        self.misses = 0
        cells = list(map(self.__getitem__, values))
        if self.misses * 5 > 4 * len(values):
            self.wait = self.WAIT
        return cells


class ImuLog:
    """Sink writing the raw IMU of each row (as read, before calibration) in the IMU CSV format that
    `sbmb fuse` and `sbmb calibrate --from` read; t is the row's t_s. A sample with a non-finite gyro or
    accelerometer value is left out (the format has no place for it; the blackbox row keeps it)."""

    def __init__(self, path, flush_every=1):
        from sbmb.imu_csv import ImuCsvWriter

        _make_folder(path)
        self.path = path
        self._writer = ImuCsvWriter(path, flush_every=flush_every)

    def write(self, row):
        gx = row["gyr_raw_x_rad_s"]
        if gx is None:  # no sample this period (sensor fault)
            return
        gyr = (gx, row["gyr_raw_y_rad_s"], row["gyr_raw_z_rad_s"])
        acc = (row["acc_raw_x_m_s2"], row["acc_raw_y_m_s2"], row["acc_raw_z_m_s2"])
        if not all(math.isfinite(v) for v in gyr + acc):
            return
        mx = row["mag_raw_x_ut"]
        self._writer.write(row["t_s"], gyr, acc,
                           None if mx is None else (mx, row["mag_raw_y_ut"], row["mag_raw_z_ut"]),
                           row.get("speed_m_s"))

    def close(self):
        self._writer.close()


def close_all(sinks):
    for sink in sinks:
        close = getattr(sink, "close", None)
        if close is not None:
            close()


def _make_folder(path):
    folder = os.path.dirname(path)
    if folder:
        os.makedirs(folder, exist_ok=True)


class Recorder:
    """A telemetry sink keeping every row in memory."""

    def __init__(self):
        self.rows = []

    def write(self, row):
        self.rows.append(row)

    def column(self, name):
        return [r[name] for r in self.rows]
