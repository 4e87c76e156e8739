"""Every bad file and value of the corpus (tests/bad_inputs.py) through the real CLI entry point:
exit 2 with one line naming the file and the key, never a traceback; a damage a file may survive is
read or refused in one line; what can still be read of a cut log is read."""

import pytest

from bad_inputs import CASES, run_case, verdict

IDS = [c[0] for c in CASES]


@pytest.mark.parametrize("name, argv, files, names, rule", CASES, ids=IDS)
def test_a_bad_input_gets_one_line_and_exit_2(tmp_path, name, argv, files, names, rule):
    code, err, escaped = run_case(argv, files, str(tmp_path))
    assert escaped is None, "traceback: %s: %s" % (type(escaped).__name__, escaped)
    assert verdict(code, err, escaped, names, rule) == "ok", (rule, code, err)


def test_the_corpus_covers_every_kind_of_input():
    kinds = {c[0].split()[0] for c in CASES}
    assert (kinds >= {"bike", "board", "gains", "calibration", "fuse", "sim", "run", "design", "log", "plot",
                      "replay"})
    assert len(CASES) >= 300
