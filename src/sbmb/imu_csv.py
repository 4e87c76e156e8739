"""The recorded-IMU CSV format (DESIGN §4): one writer, one reader (pure Python, MicroPython-safe).

Columns: t [s], gyr_x gyr_y gyr_z [rad/s], acc_x acc_y acc_z [m/s^2], mag_x mag_y mag_z [uT],
speed [m/s]; body frame FRD. Empty mag cells: no magnetometer sample; empty speed: unknown.
Rules of the reader (the same for every command that reads a log):
- the header names the columns (any order, extra columns ignored); t, gyr_*, acc_* are required,
  mag_* (all three or none) and speed optional;
- every cell of a required column is a finite number; t increases strictly from row to row;
- mag cells are three finite numbers or all empty; speed a finite number or empty;
- a bad file, row or cell raises UserError naming the file, row (1 = header) and column.
"""

from sbmb import checks

from sbmb.errors import UserError

REQUIRED = ("t", "gyr_x", "gyr_y", "gyr_z", "acc_x", "acc_y", "acc_z")
MAG = ("mag_x", "mag_y", "mag_z")
SPEED = "speed"
COLUMNS = REQUIRED + MAG + (SPEED,)


def _cell(value):
    if value is None or value - value != 0.0:  # None, NaN or inf: no sample
        return ""
    return "%.9g" % value


class ImuCsvWriter:
    """Writes IMU samples as rows of the format above; flushed every `flush_every` rows (1: each)."""

    def __init__(self, path, flush_every=1):
        try:
            self._file = open(path, "w")
        except OSError as exc:
            raise UserError("%s: cannot write the IMU log (%s)" % (path, exc)) from None
        self.path = path
        self._flush_every = max(1, int(flush_every))
        self._pending = 0
        self._file.write(",".join(COLUMNS) + "\n")
        self._file.flush()

    def write(self, t, gyr, acc, mag, speed=None):
        """One row: t [s], gyr (3) [rad/s], acc (3) [m/s^2], mag (3) [uT] or None, speed [m/s] or None."""
        cells = ["%.6f" % t, "%.9g" % gyr[0], "%.9g" % gyr[1], "%.9g" % gyr[2],
                 "%.9g" % acc[0], "%.9g" % acc[1], "%.9g" % acc[2]]
        if mag is None or not (_cell(mag[0]) and _cell(mag[1]) and _cell(mag[2])):
            cells += ["", "", ""]
        else:
            cells += [_cell(mag[0]), _cell(mag[1]), _cell(mag[2])]
        cells.append(_cell(speed))
        self._file.write(",".join(cells) + "\n")
        self._pending += 1
        if self._pending >= self._flush_every:
            self.flush()

    def flush(self):
        self._file.flush()
        self._pending = 0

    def close(self):
        if self._file is not None:
            self._file.flush()
            self._file.close()
            self._file = None

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


def _number(text, path, row, column):
    return checks.parse_number(text, "%s: row %d, column %s" % (path, row, column))


def read_imu_csv(path, need_mag=False):
    """The log's samples as a list of (t, gyr, acc, mag or None, speed or None) tuples (rules above).

    need_mag: the mag columns must be there and at least one row must have a magnetometer sample.
    """
    try:
        f = open(path)
    except OSError as exc:
        raise UserError("%s: cannot open the IMU log (%s)" % (path, exc)) from None
    try:
        with f:
            return _read(f, path, need_mag)
    except UnicodeDecodeError as exc:
        raise UserError("%s: not a text (UTF-8) file: byte %d" % (path, exc.start)) from None


def _read(f, path, need_mag):
    """The samples of an open IMU log (rules above)."""
    header_line = f.readline()
    if not header_line.strip():
        raise UserError("%s: empty file (expected a header row: %s)" % (path, ",".join(COLUMNS)))
    header = [name.strip() for name in header_line.strip().split(",")]
    wanted = REQUIRED + MAG if need_mag else REQUIRED
    missing = [name for name in wanted if name not in header]
    present_mag = [name for name in MAG if name in header]
    if not missing and 0 < len(present_mag) < 3:
        missing = [name for name in MAG if name not in header]
    if missing:
        raise UserError("%s: missing column(s) %s (header has: %s; a log has %s)"
                        % (path, ", ".join(missing), ",".join(header), ",".join(COLUMNS)))
    index = {}
    for name in COLUMNS:
        if name in header:
            index[name] = header.index(name)
    samples = []
    last_t = None
    row = 1
    for line in f:
        row += 1
        line = line.strip()
        if not line:
            continue
        cells = [c.strip() for c in line.split(",")]
        if len(cells) < len(header):
            raise UserError("%s: row %d has %d cells, the header %d" % (path, row, len(cells), len(header)))
        t = _number(cells[index["t"]], path, row, "t")
        if last_t is not None and t <= last_t:
            raise UserError("%s: row %d, column t: %s does not increase (previous row %r)"
                            % (path, row, cells[index["t"]], last_t))
        last_t = t
        gyr = tuple([_number(cells[index[n]], path, row, n) for n in REQUIRED[1:4]])
        acc = tuple([_number(cells[index[n]], path, row, n) for n in REQUIRED[4:7]])
        mag = None
        if "mag_x" in index:
            texts = [cells[index[n]] for n in MAG]
            if texts[0] or texts[1] or texts[2]:
                mag = tuple([_number(texts[i], path, row, MAG[i]) for i in range(3)])
        speed = None
        if SPEED in index and cells[index[SPEED]]:
            speed = _number(cells[index[SPEED]], path, row, SPEED)
        samples.append((t, gyr, acc, mag, speed))
    if not samples:
        raise UserError("%s: the log has a header but no samples" % path)
    if need_mag and all(s[3] is None for s in samples):
        raise UserError("%s: no row has a magnetometer sample (mag_x, mag_y, mag_z all empty)" % path)
    return samples
