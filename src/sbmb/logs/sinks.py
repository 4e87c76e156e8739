"""Opening the log sinks a command asks for (`--log PATH`, `--imu-log PATH`), each a `write(row)` sink
for `BalanceLoop.sinks`."""

import math
import os

from sbmb.core.telemetry import CsvLog
from sbmb.errors import UserError
from sbmb.logs import csv_text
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
    """CsvLog writing the same bytes, `flush_every` rows at a time (as CsvLog flushes them), formatted a
    batch at a time by sbmb.logs.csv_text; flush_every 1: CsvLog."""

    def __init__(self, path, columns=None, flush_every=1):
        self._text = None
        CsvLog.__init__(self, path, columns, flush_every)
        self._rows = []

    def _start(self, columns):
        CsvLog._start(self, columns)
        self._text = csv_text.Columns(self.columns, self._formats)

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
        self._file.write(csv_text.lines(self._text, rows))
        self._file.flush()

    def close(self):
        if self._file is not None:
            self._write_rows()
        CsvLog.close(self)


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
