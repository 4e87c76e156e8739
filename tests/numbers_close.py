"""Comparing computed numbers in tests: every float within a relative tolerance, through nested lists,
tuples and dicts, or through printed text, so a test does not depend on the machine's last floating-point
digit."""

import math
import re

DECIMAL = re.compile(r"-?\d+\.\d*(?:[eE][-+]?\d+)?")


def mismatches(actual, expected, rel=1e-9, abs_tol=0.0, path="value"):
    """Where `actual` and `expected` differ: a list of "path: actual != expected" lines (empty: equal).
    Numbers (not bools) compare within rel/abs_tol; containers element by element; anything else with ==."""
    if isinstance(expected, dict):
        if not isinstance(actual, dict) or set(actual) != set(expected):
            return ["%s: keys %r != %r" % (path, sorted(actual) if isinstance(actual, dict) else actual,
                                          sorted(expected))]
        return [m for key in expected for m in mismatches(actual[key], expected[key], rel, abs_tol,
                                                           "%s[%r]" % (path, key))]
    if isinstance(expected, (list, tuple)):
        if not isinstance(actual, (list, tuple)) or len(actual) != len(expected):
            return ["%s: %r has not the shape of %r" % (path, actual, expected)]
        return [m for i, (a, e) in enumerate(zip(actual, expected))
                for m in mismatches(a, e, rel, abs_tol, "%s[%d]" % (path, i))]
    if _is_number(expected) and _is_number(actual):
        if (math.isclose(actual, expected, rel_tol=rel, abs_tol=abs_tol)
            or (math.isnan(actual) and math.isnan(expected))): return []
        return ["%s: %r != %r (rel %.1e)" % (path, actual, expected, rel)]
    if isinstance(actual, bool) != isinstance(expected, bool):
        return ["%s: %r != %r" % (path, actual, expected)]
    return [] if actual == expected else ["%s: %r != %r" % (path, actual, expected)]


def assert_close(actual, expected, rel=1e-9, abs_tol=0.0):
    """Fails naming every element of `actual` that differs from `expected` (see mismatches)."""
    found = mismatches(actual, expected, rel, abs_tol)
    assert not found, "\n".join(found[:20]) + ("\n... %d more" % (len(found) - 20) if len(found) > 20 else "")


def _is_number(x):
    return isinstance(x, (int, float)) and not isinstance(x, bool)


def text_mismatches(actual, expected, rel=1e-9):
    """Where two printed outputs differ: the text between decimal numbers exactly, each decimal number
    within rel or one unit of its last printed digit (the same value printed by another libm's last bit
    may round the other way). A list of "line N: ..." strings (empty: alike)."""
    found = []
    a_lines, e_lines = actual.splitlines(), expected.splitlines()
    if len(a_lines) != len(e_lines):
        return ["%d lines != %d lines" % (len(a_lines), len(e_lines))]
    for n, (a, e) in enumerate(zip(a_lines, e_lines), 1):
        a_nums, e_nums = DECIMAL.findall(a), DECIMAL.findall(e)
        if DECIMAL.split(a) != DECIMAL.split(e) or len(a_nums) != len(e_nums):
            found.append("line %d: %r != %r" % (n, a, e))
            continue
        for x, y in zip(a_nums, e_nums):
            if abs(float(x) - float(y)) > max(rel * abs(float(y)), 1.000001 * _last_digit(y)):
                found.append("line %d: %s != %s in %r" % (n, x, y, e))
    return found


def _last_digit(text):
    """One unit in the last printed digit of a decimal number: 0.01 for "1.25", 1e-4 for "1.5e-3"."""
    mantissa, _, exponent = text.lower().partition("e")
    return 10.0 ** (int(exponent or 0) - len(mantissa.split(".")[1]))


def assert_text_close(actual, expected, rel=1e-9):
    """Fails naming every line where two printed outputs differ (see text_mismatches)."""
    found = text_mismatches(actual, expected, rel)
    assert not found, "\n".join(found[:20])
