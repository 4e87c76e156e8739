"""The CSV log's text a batch of rows at a time, the bytes CsvLog.write writes row by row (a missing or
None cell empty, a float `repr` in an exact column and `%.6g` in the others, anything else the
column's format of sbmb.core.telemetry), formatted column by column in CPython's C loops instead of one
Python call per cell. The compiled build (tools/build_fast.py) formats it in C++ instead
(tools/fast_pxd/cxx_csv_text.pxd), the same text."""

import itertools
import operator

from sbmb.core.telemetry import _exact, _short


class Columns:
    """A log's columns, their formats (telemetry's _exact or _short) and its float columns' memos."""

    def __init__(self, names, formats):
        self.names = tuple(names)
        self.formats = tuple(formats)
        self.exact = tuple(f is _exact for f in self.formats)
        # one C call per row gathers its cells in column order (itemgetter of one name is no tuple)
        self.getter = operator.itemgetter(*self.names) if len(self.names) > 1 else None
        self.memos = [_Memo(repr if e else "%.6g".__mod__) for e in self.exact]


def lines(columns, rows):
    """The text of rows (one or more dicts) in `columns` (a Columns), a line each."""
    if not columns.names:
        return "\n" * len(rows)
    values = None
    if columns.getter is not None:
        try:
            values = list(zip(*map(columns.getter, rows)))
        except KeyError:  # a row without some column: its cell stays empty
            values = None
    if values is None:
        n = len(rows)
        values = [list(map(dict.get, rows, itertools.repeat(c, n))) for c in columns.names]
    cells = [_cells(v, e, memo) for v, e, memo in zip(values, columns.exact, columns.memos)]
    return "\n".join(map(",".join, zip(*cells))) + "\n"


def _cells(values, exact, memo):
    """One column's cells; memo: the column's _Memo."""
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
