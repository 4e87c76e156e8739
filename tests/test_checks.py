"""sbmb.checks, the one value checker: every check refuses what it must with a message naming `where`
and the expectation, under CPython and under the real MicroPython (the runtime core imports it)."""

import pytest

from micropython_runner import run_micropython
from sbmb import checks
from sbmb.errors import ConfigError

# (call, argument tuple, expected words of the error)
REFUSED = [
    ("number", ("x", "f: k"), "f: k: expected a number, got 'x'"),
    ("number", (True, "f: k"), "f: k: expected a number, got True"),
    ("number", (float("nan"), "f: k"), "f: k: expected a finite number, got nan"),
    ("number", (float("-inf"), "f: k"), "f: k: expected a finite number, got -inf"),
    ("number", (1e308, "f: k"), "f: k = 1e+308 is out of range: expected a magnitude at most 1e+12"),
    ("number", (5.0, "f: k", 0.0, 2.0), "f: k = 5.0 is out of range: expected 0 ... 2"),
    ("number", (-1, "f: k", 0.0), "f: k = -1 is out of range: expected at least 0"),
    ("number", (3, "f: k", None, 2.0), "f: k = 3 is out of range: expected at most 2"),
    ("integer", (2.5, "f: k"), "f: k: expected an integer, got 2.5"),
    ("integer", (False, "f: k"), "f: k: expected an integer, got False"),
    ("integer", (10 ** 13, "f: k"),
     "f: k = 10000000000000 is out of range: expected a magnitude at most 1e+12"),
    ("integer", (-1, "f: k", 0), "f: k = -1 is out of range: expected at least 0"),
    ("string", (3, "f: k"), "f: k: expected a string, got 3"),
    ("parse_number", ("fast", "--set k"), "--set k: expected a number, got 'fast'"),
    ("parse_number", ("nan", "--set k"), "--set k: expected a finite number, got nan"),
    ("parse_number", ("1e308", "--set k"), "--set k = 1e+308 is out of range"),
    ("numbers", ([1, 2], 3, "f: v"), "f: v: expected a list of 3 numbers, got [1, 2]"),
    ("numbers", ([1, float("inf"), 2], 3, "f: v"), "f: v[1]: expected a finite number, got inf"),
    ("matrix", ([[1, 0], [0, 1]], 3, 3, "f: M"), "f: M: expected a 3x3 matrix"),
    ("matrix", ([[1, 0, 0], [0, 1e308, 0], [0, 0, 1]], 3, 3, "f: M"), "f: M[1][1] = 1e+308 is out of range"),
    ("typed_like", (1, True, "f: k"), "f: k = 1: expected true or false"),
    ("typed_like", (1.5, 2, "f: k"), "f: k: expected an integer, got 1.5"),
    ("typed_like", ("a", 2.0, "f: k"), "f: k: expected a number, got 'a'"),
    ("typed_like", (float("nan"), None, "f: k"), "f: k: expected a finite number, got nan"),
    ("typed_like", (["a", "b"], ("+x", "-y", "-z"), "f: k"), "f: k: expected a list of 3, got ['a', 'b']"),
]

ACCEPTED = [
    ("number", (3, "k"), 3.0), ("number", (-2.5, "k", -3.0, 0.0), -2.5), ("integer", (7, "k", 0, 7), 7),
    ("parse_number", (" 1e3 ", "k"), 1000.0), ("numbers", ([1, 2.5], 2, "v"), (1.0, 2.5)),
    ("matrix", ([[1, 2], [3, 4]], 2, 2, "M"), ((1.0, 2.0), (3.0, 4.0))), ("typed_like", (3, 1.0, "k"), 3.0),
    ("typed_like", (False, True, "k"), False), ("typed_like", ("s", "", "k"), "s"),
]


@pytest.mark.parametrize("name, args, words", REFUSED)
def test_a_bad_value_is_refused_naming_where_and_what_was_expected(name, args, words):
    with pytest.raises(ConfigError) as e:
        getattr(checks, name)(*args)
    assert words in str(e.value)


@pytest.mark.parametrize("name, args, value", ACCEPTED)
def test_a_good_value_comes_back_typed(name, args, value):
    got = getattr(checks, name)(*args)
    assert got == value and type(got) is type(value)


def test_micropython_refuses_and_accepts_the_same():
    script = "\n".join([
        "from sbmb import checks",
        "from sbmb.errors import ConfigError",
        "inf = float('inf')",
        "nan = float('nan')",
        "for name, args, words in %r:" % [(n, a, w) for n, a, w in REFUSED],
        "    try:",
        "        getattr(checks, name)(*args)",
        "        print('ACCEPTED', name, args)",
        "    except ConfigError as e:",
        "        print('ok' if words in str(e) else 'WRONG %s' % e)",
        "for name, args, value in %r:" % ACCEPTED,
        "    got = getattr(checks, name)(*args)",
        "    print('ok' if got == value and type(got) is type(value) else 'WRONG %r' % (got,))",
    ])
    out = run_micropython(script).split()
    assert out == ["ok"] * (len(REFUSED) + len(ACCEPTED)), out
