"""Reading a recorded IMU log (CSV, body frame): t [s], gyr_x..z [rad/s], acc_x..z [m/s^2], mag_x..z [uT].

Magnetometer cells may be empty (no new magnetometer sample); extra columns (speed, ...) are ignored.
"""

import csv
import math

from sbmb.core.messages import ImuSample
from sbmb.errors import UserError

REQUIRED = ("t", "gyr_x", "gyr_y", "gyr_z", "acc_x", "acc_y", "acc_z")
MAG = ("mag_x", "mag_y", "mag_z")


def _number(text, path, line, column):
    try:
        value = float(text)
    except ValueError:
        raise UserError("%s line %d, column %s: %r is not a number" % (path, line, column, text)) from None
    if not math.isfinite(value):
        raise UserError("%s line %d, column %s: %r is not a finite number" % (path, line, column, text))
    return value


def read_imu_log(path, need_mag=False):
    """The log's rows as a list of ImuSample; UserError naming the file, line and column on bad input."""
    try:
        f = open(path, newline="", encoding="utf-8")
    except OSError as exc:
        raise UserError("%s: cannot open the log (%s)" % (path, exc)) from None
    with f:
        reader = csv.reader(f)
        try:
            header = [name.strip() for name in next(reader)]
        except StopIteration:
            raise UserError("%s: the log is empty (expected a header: %s)" % (path, ", ".join(REQUIRED + MAG))) from None
        wanted = REQUIRED + MAG if need_mag else REQUIRED
        missing = [name for name in wanted if name not in header]
        if missing:
            raise UserError("%s: missing column(s) %s (a log has the columns %s)"
                            % (path, ", ".join(missing), ", ".join(REQUIRED + MAG)))
        index = {name: header.index(name) for name in REQUIRED + MAG if name in header}
        samples = []
        for line, row in enumerate(reader, start=2):
            if not row:
                continue
            if len(row) < len(header):
                raise UserError("%s line %d: %d cells, the header has %d" % (path, line, len(row), len(header)))
            v = {name: row[i].strip() for name, i in index.items()}
            t = _number(v["t"], path, line, "t")
            gyr = tuple(_number(v[n], path, line, n) for n in REQUIRED[1:4])
            acc = tuple(_number(v[n], path, line, n) for n in REQUIRED[4:7])
            mag = None
            if all(n in v for n in MAG) and any(v[n] for n in MAG):
                mag = tuple(_number(v[n], path, line, n) for n in MAG)
            samples.append(ImuSample(t, gyr, acc, mag))
    if not samples:
        raise UserError("%s: the log has a header but no samples" % path)
    return samples
