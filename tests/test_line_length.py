"""Every source line in the checkout is at most 110 characters (the project's line length)."""

import pathlib

import pytest

LIMIT = 110
ROOT = pathlib.Path(__file__).resolve().parent.parent
TREES = ("src", "tests", "benchmarks", "tools", "firmware")
TOP_LEVEL = ("pyproject.toml", "mkdocs.yml", ".ci/run")
# Hand-written source only: JSON, CSV, .bin, SVG and Markdown are data, generated, vendored or prose.
KINDS = {".py", ".pxd", ".js", ".html", ".css", ".c", ".cpp", ".h", ".ino", ".toml", ".sh", ".service",
         "Makefile"}
SKIPPED = {  # a path under one of these, or through a directory of that name: why it is not checked
    "node_modules": "npm's installed packages (vendored)",
}


def long_lines(text, limit=LIMIT):
    """(line number, length) of each line of `text` longer than `limit`."""
    return [(n, len(line)) for n, line in enumerate(text.splitlines(), 1) if len(line) > limit]


def kind(path):
    return path.suffix or path.name


def skipped(path):
    relative = path.relative_to(ROOT).as_posix()
    return any(relative.startswith(name) or name in path.parts for name in SKIPPED)


def source_files():
    """Every file of a checked kind under TREES, and TOP_LEVEL; the skipped ones too."""
    for tree in TREES:
        for path in sorted((ROOT / tree).rglob("*")):
            if kind(path) in KINDS and path.is_file():
                yield path
    yield from (ROOT / name for name in TOP_LEVEL)


def test_the_check_sees_a_line_one_character_too_long():
    assert long_lines("x = 1\n" + "y" * LIMIT + "\n" + "z" * (LIMIT + 1) + "\n") == [(3, LIMIT + 1)]


def test_no_source_line_is_longer_than_the_limit():
    files = list(source_files())
    assert len(files) > 300, "the walk found only %d files: are TREES right?" % len(files)
    assert KINDS <= {kind(path) for path in files}, "a kind of file the walk should find is missing"
    over = ["%s:%d: %d characters" % (path.relative_to(ROOT), n, length)
            for path in files if not skipped(path)
            for n, length in long_lines(path.read_text(encoding="utf-8"))]
    if over:
        pytest.fail("%d lines over %d characters:\n%s" % (len(over), LIMIT, "\n".join(over[:50])))
