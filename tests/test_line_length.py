"""Every Python line in the checkout is at most 110 characters (the project's line length)."""

import pathlib

import pytest

LIMIT = 110
ROOT = pathlib.Path(__file__).resolve().parent.parent
TREES = ("src", "tests", "benchmarks", "tools", "firmware")


def long_lines(text, limit=LIMIT):
    """(line number, length) of each line of `text` longer than `limit`."""
    return [(n, len(line)) for n, line in enumerate(text.splitlines(), 1) if len(line) > limit]


def python_files():
    for tree in TREES:
        for path in sorted((ROOT / tree).rglob("*.py")):
            if "node_modules" not in path.parts:
                yield path


def test_the_check_sees_a_line_one_character_too_long():
    assert long_lines("x = 1\n" + "y" * LIMIT + "\n" + "z" * (LIMIT + 1) + "\n") == [(3, LIMIT + 1)]


def test_no_python_line_is_longer_than_the_limit():
    files = list(python_files())
    assert len(files) > 300, "the walk found only %d files: are TREES right?" % len(files)
    over = ["%s:%d: %d characters" % (path.relative_to(ROOT), n, length)
            for path in files for n, length in long_lines(path.read_text(encoding="utf-8"))]
    if over:
        pytest.fail("%d lines over %d characters:\n%s" % (len(over), LIMIT, "\n".join(over[:50])))
