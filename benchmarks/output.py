"""A benchmark's output: its tables on stdout; with --json, its figures as one JSON document on stdout
and the tables on stderr (what tools/docs_figures.py records)."""

import contextlib
import json
import sys


def tables_or_json(args, make_figures, *more):
    """Runs make_figures(*more), which prints the tables and returns the figures; exit status 0."""
    as_json = getattr(args, "json", False)
    with contextlib.redirect_stdout(sys.stderr if as_json else sys.stdout):
        figures = make_figures(*more)
    if as_json:
        print(json.dumps(figures, indent=1))
    return 0
